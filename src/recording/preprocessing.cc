#include "suspcal/recording/preprocessing.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "suspcal/error.h"

namespace suspcal {
namespace {
constexpr double kPi = 3.141592653589793;
}  // namespace

bool IsValidBand(double low_hz, double high_hz, std::string* error) {
  if (low_hz > 0 && high_hz > low_hz) return true;
  if (error != nullptr) {
    *error =
        fmt::format("band must be 0 < low < high Hz, got {:g}:{:g}", low_hz, high_hz);
  }
  return false;
}

int DecimationFactor(double sample_rate_hz, double band_high_hz) {
  return std::max(1, static_cast<int>(std::floor(sample_rate_hz / (2.5 * band_high_hz))));
}

double AntiAliasCutoff(double sample_rate_hz, double band_high_hz, int factor) {
  return std::min(1.12 * band_high_hz, 0.45 * sample_rate_hz / factor);
}

Decimator::Decimator(int channels, double sample_rate_hz, double cutoff_hz, int order,
                     int factor)
    : sample_rate_(sample_rate_hz), factor_(factor) {
  if (factor < 1 || (cutoff_hz <= 0 && factor != 1) || order % 2 != 0 ||
      cutoff_hz >= 0.5 * sample_rate_hz) {
    ThrowBadInput("decimator: need factor >= 1, an even order and 0 < cut-off < fs/2");
  }
  if (cutoff_hz > 0) {
    // Analog prototype pairs at angle theta_k, pre-warped cut-off, bilinear transform.
    const double k = 2.0 * sample_rate_hz;
    const double wa = k * std::tan(kPi * cutoff_hz / sample_rate_hz);
    for (int pair = 0; pair < order / 2; ++pair) {
      const double theta = kPi * (2.0 * pair + 1.0) / (2.0 * order);
      const double a = 2.0 * wa * std::sin(theta);  // -2 Re(p)
      const double b = wa * wa;                     // |p|²
      const double a0 = k * k + a * k + b;
      sections_.push_back({b / a0, 2 * b / a0, b / a0, (2 * b - 2 * k * k) / a0,
                           (k * k - a * k + b) / a0});
    }
  }
  state1_.setZero(sections_.size(), channels);
  state2_.setZero(sections_.size(), channels);
}

void Decimator::Process(const Eigen::Ref<const Eigen::MatrixXd>& in,
                        Eigen::MatrixXd* out) {
  const Eigen::Index m = in.cols();
  const Eigen::Index first = (factor_ - phase_) % factor_;  // first kept t of this chunk
  const Eigen::Index kept = first < m ? (m - 1 - first) / factor_ + 1 : 0;
  out->resize(in.rows(), kept);
  Eigen::Index next = 0;
  std::vector<double> x(in.rows());
  for (Eigen::Index t = 0; t < m; ++t) {
    for (Eigen::Index ch = 0; ch < in.rows(); ++ch) x[ch] = in(ch, t);
    for (size_t s = 0; s < sections_.size(); ++s) {
      const Section& c = sections_[s];
      for (Eigen::Index ch = 0; ch < in.rows(); ++ch) {
        const double y = c.b0 * x[ch] + state1_(s, ch);
        state1_(s, ch) = c.b1 * x[ch] - c.a1 * y + state2_(s, ch);
        state2_(s, ch) = c.b2 * x[ch] - c.a2 * y;
        x[ch] = y;
      }
    }
    if (phase_ == 0)
      out->col(next++) = Eigen::Map<const Eigen::VectorXd>(x.data(), in.rows());
    phase_ = (phase_ + 1) % factor_;
  }
}

}  // namespace suspcal
