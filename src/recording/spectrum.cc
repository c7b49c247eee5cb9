#include "suspcal/recording/spectrum.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <unsupported/Eigen/FFT>

namespace suspcal {
namespace {

constexpr double kPi = 3.14159265358979323846;
// The kernel's half width in half-bins: the Hann window's main lobe spans ±2 bins, and
// its power beyond ±3 bins is below 1e-4 of the whole.
constexpr int kKernelHalfWidth = 6;

std::vector<double> HannWindow(int segment) {
  std::vector<double> window(segment);
  for (int i = 0; i < segment; ++i)
    window[i] = 0.5 - 0.5 * std::cos(2 * kPi * i / segment);
  return window;
}

// The window's transform W(nu) = Σ_n w_n e^{-2πi nu n / fs} at nu = x / 2 bins.
std::complex<double> Transform(const std::vector<double>& window, int x) {
  const int n = static_cast<int>(window.size());
  std::complex<double> w = 0;
  for (int i = 0; i < n; ++i) w += window[i] * std::polar(1.0, -kPi * x * i / n);
  return w;
}

// Σ |W(j / 2 bins)|² over |j| <= kKernelHalfWidth: the kernels' normalisation.
double KernelNorm(const std::vector<double>& window) {
  double sum = 0;
  for (int j = -kKernelHalfWidth; j <= kKernelHalfWidth; ++j)
    sum += std::norm(Transform(window, j));
  return sum;
}

// |W(nu)|² of the window at nu = j / 2 bins, normalised to sum 1.
std::vector<double> WindowKernel(const std::vector<double>& window) {
  const double norm = KernelNorm(window);
  std::vector<double> kernel;
  for (int j = -kKernelHalfWidth; j <= kKernelHalfWidth; ++j)
    kernel.push_back(std::norm(Transform(window, j)) / norm);
  return kernel;
}

}  // namespace

int FastSegment(double seconds, double sample_rate_hz) {
  const auto smooth = [](long n) {
    for (long p : {2, 3, 5}) {
      while (n % p == 0) n /= p;
    }
    return n == 1;
  };
  const long target = std::max(8L, std::lround(seconds * sample_rate_hz));
  for (long d = 0;; ++d) {
    if (smooth(target + d)) return static_cast<int>(target + d);
    if (smooth(target - d)) return static_cast<int>(target - d);
  }
}

CrossKernels HannCrossKernels(int segment) {
  assert(segment >= 8);
  const std::vector<double> window = HannWindow(segment);
  const double norm = KernelNorm(window);
  // W at x half-bins, x = -reach .. reach.
  const int reach = 2 * kCrossKernelBins + kKernelHalfWidth;
  std::vector<std::complex<double>> transform;
  for (int x = -reach; x <= reach; ++x) transform.push_back(Transform(window, x));
  const auto w = [&](int x) { return transform[x + reach]; };
  const int hop = segment / 2;
  CrossKernels kernels;
  for (int lag : {0, 1}) {
    for (int bins = -kCrossKernelBins; bins <= kCrossKernelBins; ++bins) {
      std::vector<std::complex<double>>& kernel = kernels[lag][bins + kCrossKernelBins];
      for (int i = 2 * std::min(0, bins) - kKernelHalfWidth;
           i <= 2 * std::max(0, bins) + kKernelHalfWidth; ++i) {
        // W(-i/2 bins) W*(bins - i/2 bins) e^{-πi i lag D / L}.
        kernel.push_back(w(-i) * std::conj(w(2 * bins - i)) *
                         std::polar(1.0, -kPi * i * lag * hop / segment) / norm);
      }
    }
  }
  return kernels;
}

CrossSpectrumEstimator::CrossSpectrumEstimator(int channels, double sample_rate_hz,
                                               int segment, double low, double high) {
  assert(channels > 0 && sample_rate_hz > 0 && segment >= 8);
  spectrum_.sample_rate_hz = sample_rate_hz;
  spectrum_.segment = segment;
  for (int k = 1; k <= segment / 2; ++k) {
    const double f = k * sample_rate_hz / segment;
    if (f >= low && f <= high) {
      bins_.push_back(k);
      spectrum_.frequencies.push_back(f);
    }
  }
  spectrum_.matrices.assign(bins_.size(), Eigen::MatrixXcd::Zero(channels, channels));
  window_ = HannWindow(segment);
  for (double w : window_) window_power_ += w * w;
  spectrum_.kernel = WindowKernel(window_);
  buffer_.setZero(channels, segment);
}

void CrossSpectrumEstimator::Exclude(std::vector<SampleRange> ranges) {
  excluded_ = std::move(ranges);
}

void CrossSpectrumEstimator::Consume(const Eigen::Ref<const Eigen::MatrixXd>& chunk) {
  assert(chunk.rows() == buffer_.rows());
  const int segment = spectrum_.segment;
  for (Eigen::Index i = 0; i < chunk.cols(); ++i) {
    const std::int64_t at = spectrum_.samples + i;
    while (next_range_ < excluded_.size() && excluded_[next_range_].end <= at)
      ++next_range_;
    if (next_range_ < excluded_.size() && excluded_[next_range_].first <= at) {
      // Left out: the segments start again after the range.
      filled_ = 0;
      new_piece_ = true;
      continue;
    }
    buffer_.col(filled_++) = chunk.col(i);
    if (filled_ < segment) continue;
    AddSegment();
    spanned_ += new_piece_ ? segment : segment / 2;
    new_piece_ = false;
    // Keep the second half: the next segment overlaps it (the blocks overlap by a
    // column when the segment is odd, hence the copy).
    buffer_.leftCols(segment - segment / 2) =
        buffer_.rightCols(segment - segment / 2).eval();
    filled_ = segment - segment / 2;
  }
  spectrum_.samples += chunk.cols();
}

void CrossSpectrumEstimator::AddSegment() {
  const int channels = static_cast<int>(buffer_.rows());
  const int segment = spectrum_.segment;
  // Eigen's FFT keeps the twiddles of each size it has seen: one object per thread
  // computes them once, not for every segment.
  thread_local Eigen::FFT<double> fft;
  std::vector<double> windowed(segment);
  std::vector<std::complex<double>> transform;
  Eigen::MatrixXcd x(channels, bins_.size());
  for (int c = 0; c < channels; ++c) {
    const double mean = buffer_.row(c).mean();
    for (int i = 0; i < segment; ++i) windowed[i] = (buffer_(c, i) - mean) * window_[i];
    fft.fwd(transform, windowed);
    for (size_t b = 0; b < bins_.size(); ++b) x(c, b) = transform[bins_[b]];
  }
  for (size_t b = 0; b < bins_.size(); ++b) {
    spectrum_.matrices[b] += x.col(b) * x.col(b).adjoint();
  }
  ++spectrum_.segments;
}

CrossSpectrum CrossSpectrumEstimator::Result() const {
  CrossSpectrum out = spectrum_;
  if (out.segments == 0) return out;  // zeros: too short a record
  // With ranges left out, the samples the averaged segments span set each bin's worth
  // (eq. 11.2).
  if (!excluded_.empty()) out.samples = spanned_;
  // Two-sided density: |X|² / (fs sum w²), averaged over the segments.
  const double scale = 1.0 / (out.sample_rate_hz * window_power_ * out.segments);
  for (Eigen::MatrixXcd& m : out.matrices) m *= scale;
  return out;
}

}  // namespace suspcal
