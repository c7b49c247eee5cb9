// Helpers shared by the tests: seeded modal signals and their spectra.
#ifndef SUSPCAL_TESTS_TEST_UTIL_H_
#define SUSPCAL_TESTS_TEST_UTIL_H_

#include <Eigen/Core>
#include <cmath>
#include <complex>
#include <random>
#include <unsupported/Eigen/FFT>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

namespace suspcal::testing {

struct TrueMode {
  double f, zeta;  // Hz, 1
  std::vector<double> shape;
};

// Outputs (channels x n) of a modal system, each mode driven by its own white noise:
// each mode a 2-state block with poles -zeta w +- j w sqrt(1 - zeta²), exactly
// discretised at `fs` (Hz), seen through `shape` as accelerations (shape w² times its
// displacement); plus white sensor noise of RMS `noise`.
inline Eigen::MatrixXd ModalProcess(const std::vector<TrueMode>& modes, double fs, int n,
                                    unsigned seed, double noise) {
  const double two_pi = 6.283185307179586;
  const int m = static_cast<int>(modes.size());
  const int l = static_cast<int>(modes[0].shape.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(2 * m, 2 * m),
                  c = Eigen::MatrixXd::Zero(l, 2 * m);
  for (int k = 0; k < m; ++k) {
    const double w = two_pi * modes[k].f;
    a(2 * k, 2 * k + 1) = 1;
    a(2 * k + 1, 2 * k) = -w * w;
    a(2 * k + 1, 2 * k + 1) = -2 * modes[k].zeta * w;
    for (int s = 0; s < l; ++s) c(s, 2 * k) = modes[k].shape[s] * w * w;
  }
  const Eigen::MatrixXd ad = (a / fs).exp();
  std::mt19937_64 random(seed);
  std::normal_distribution<double> normal;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2 * m);
  Eigen::MatrixXd y(l, n);
  for (int t = -2000; t < n; ++t) {
    if (t >= 0) {
      y.col(t) = c * x;
      for (int s = 0; s < l; ++s) y(s, t) += noise * normal(random);
    }
    x = ad * x;
    for (int k = 0; k < m; ++k) x(2 * k + 1) += normal(random) / std::sqrt(fs);
  }
  return y;
}

// One-sided Welch PSD (Hann window, 50 % overlap, segment mean removed) of `x` sampled
// at `fs`; bin k is at k fs / segment. Units: x² / Hz.
inline std::vector<double> WelchPsd(const std::vector<double>& x, double fs,
                                    int segment) {
  const double pi = 3.141592653589793;
  std::vector<double> window(segment);
  double window_power = 0;
  for (int i = 0; i < segment; ++i) {
    window[i] = 0.5 - 0.5 * std::cos(2 * pi * i / segment);
    window_power += window[i] * window[i];
  }
  std::vector<double> psd(segment / 2 + 1, 0.0);
  Eigen::FFT<double> fft;
  std::vector<double> chunk(segment);
  std::vector<std::complex<double>> spectrum;
  int count = 0;
  for (size_t start = 0; start + segment <= x.size(); start += segment / 2, ++count) {
    double mean = 0;
    for (int i = 0; i < segment; ++i) mean += x[start + i] / segment;
    for (int i = 0; i < segment; ++i) chunk[i] = (x[start + i] - mean) * window[i];
    fft.fwd(spectrum, chunk);
    for (int k = 0; k <= segment / 2; ++k) psd[k] += std::norm(spectrum[k]);
  }
  for (int k = 0; k <= segment / 2; ++k) {
    const double one_sided = (k == 0 || k == segment / 2) ? 1.0 : 2.0;
    psd[k] *= one_sided / (fs * window_power * count);
  }
  return psd;
}

// Mean of the PSD over bins whose frequency lies in [f_low, f_high).
inline double BandMean(const std::vector<double>& psd, double fs, int segment,
                       double f_low, double f_high) {
  double sum = 0;
  int n = 0;
  for (size_t k = 0; k < psd.size(); ++k) {
    const double f = k * fs / segment;
    if (f >= f_low && f < f_high) {
      sum += psd[k];
      ++n;
    }
  }
  return sum / n;
}

}  // namespace suspcal::testing

#endif  // SUSPCAL_TESTS_TEST_UTIL_H_
