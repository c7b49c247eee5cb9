// Helpers shared by the tests: spectra of seeded signals.
#ifndef SUSPCAL_TESTS_TEST_UTIL_H_
#define SUSPCAL_TESTS_TEST_UTIL_H_

#include <Eigen/Core>
#include <cmath>
#include <complex>
#include <unsupported/Eigen/FFT>
#include <vector>

namespace suspcal::testing {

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
