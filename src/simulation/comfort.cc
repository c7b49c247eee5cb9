#include "suspcal/simulation/comfort.h"

#include <cmath>
#include <vector>

namespace suspcal {
namespace {

constexpr double kTwoPi = 6.283185307179586;

// A biquad section N(s) / (s² + a1 s + a0) with N(s) = b2 s² + b1 s + b0.
struct Biquad {
  double b2, b1, b0, a1, a0;

  std::complex<double> Response(std::complex<double> s) const {
    return (b2 * s * s + b1 * s + b0) / (s * s + a1 * s + a0);
  }
};

// The four sections of Wk (ISO 2631-1 Annex A, eq. 7.1), angular frequencies in rad/s.
std::vector<Biquad> WkSections() {
  const double q1 = 1.0 / std::sqrt(2.0);
  const double w1 = kTwoPi * 0.4, w2 = kTwoPi * 100.0;
  const double w3 = kTwoPi * 12.5, w4 = kTwoPi * 12.5, q4 = 0.63;
  const double w5 = kTwoPi * 2.37, q5 = 0.91, w6 = kTwoPi * 3.35, q6 = 0.91;
  return {
      {1.0, 0.0, 0.0, w1 / q1, w1 * w1},               // Hh: high pass
      {0.0, 0.0, w2 * w2, w2 / q1, w2 * w2},           // Hl: low pass
      {0.0, w4 * w4 / w3, w4 * w4, w4 / q4, w4 * w4},  // Ht: a-v transition
      {1.0, w5 / q5, w5 * w5, w6 / q6, w6 * w6},       // Hs: upward step
  };
}

}  // namespace

std::complex<double> WkWeighting(double f_hz) {
  const std::complex<double> s(0.0, kTwoPi * f_hz);
  std::complex<double> h = 1.0;
  for (const Biquad& section : WkSections()) h *= section.Response(s);
  return h;
}

WeightingFilter WkWeightingFilter() {
  // Cascade of controllable-canonical biquads: section k has states (z1, z2),
  // z1' = z2, z2' = -a0 z1 - a1 z2 + v, y = (b0 - b2 a0) z1 + (b1 - b2 a1) z2 + b2 v,
  // where v is the previous section's output.
  const std::vector<Biquad> sections = WkSections();
  const int n = 2 * static_cast<int>(sections.size());
  WeightingFilter f;
  f.a.setZero(n, n);
  f.b.setZero(n);
  // The running output of the cascade as a row over states plus feed-through.
  Eigen::RowVectorXd out_c = Eigen::RowVectorXd::Zero(n);
  double out_d = 1.0;
  for (size_t k = 0; k < sections.size(); ++k) {
    const Biquad& s = sections[k];
    const int i = 2 * static_cast<int>(k);
    f.a(i, i + 1) = 1.0;
    f.a(i + 1, i) = -s.a0;
    f.a(i + 1, i + 1) = -s.a1;
    // The section's input v = out_c x + out_d a drives state z2.
    f.a.row(i + 1) += out_c;
    f.b(i + 1) += out_d;
    Eigen::RowVectorXd section_c = Eigen::RowVectorXd::Zero(n);
    section_c(i) = s.b0 - s.b2 * s.a0;
    section_c(i + 1) = s.b1 - s.b2 * s.a1;
    out_c = section_c + s.b2 * out_c;
    out_d *= s.b2;
  }
  f.c = out_c;
  f.d = out_d;
  return f;
}

std::string ComfortBand(double weighted_rms) {
  struct Band {
    double low, high;
    const char* name;
  };
  static constexpr Band kBands[] = {
      {0.0, 0.315, "not uncomfortable"},  {0.315, 0.63, "a little uncomfortable"},
      {0.5, 1.0, "fairly uncomfortable"}, {0.8, 1.6, "uncomfortable"},
      {1.25, 2.5, "very uncomfortable"},  {2.0, INFINITY, "extremely uncomfortable"},
  };
  std::string band;
  for (const Band& b : kBands) {
    if (weighted_rms >= b.low && weighted_rms < b.high) {
      band += band.empty() ? b.name : std::string(" to ") + b.name;
    }
  }
  return band;
}

}  // namespace suspcal
