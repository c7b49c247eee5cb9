// Welch's estimate of the cross-spectral matrix of a multichannel record, accumulated
// chunk by chunk in bounded memory (docs/spectral_fit.md eq. 11.1).
#ifndef SUSPCAL_RECORDING_SPECTRUM_H_
#define SUSPCAL_RECORDING_SPECTRUM_H_

#include <Eigen/Core>
#include <array>
#include <complex>
#include <cstdint>
#include <vector>

#include "suspcal/recording/transients.h"

namespace suspcal {

// The two-sided cross-spectral matrix (channels x channels, unit² / Hz) at the
// consecutive bins of a band.
struct CrossSpectrum {
  std::vector<double> frequencies;         // Hz, bin k at k fs / segment
  std::vector<Eigen::MatrixXcd> matrices;  // one per frequency
  double sample_rate_hz = 0;                  // Hz
  int segment = 0;                         // samples per segment
  int segments = 0;                        // averaged, Hann windowed, 50 % overlap
  std::int64_t samples = 0;                // of the record
  double bin_width() const { return sample_rate_hz / segment; }  // Hz
  // The window's spectral kernel |W(nu)|² at nu = j bin_width / 2, j = -J .. J, summing
  // to 1: the expected estimate is the true spectrum smoothed by it (eq. 11.3).
  std::vector<double> kernel;
};

// Bins apart within which the estimate at two bins is correlated (eq. 11.9): the Hann
// window's correlation of white noise is -2/3 one bin apart, 1/6 two apart and zero
// beyond; of half-overlapping segments 1/6 at the same bin, 0.14, 0.08 and 0.03 one,
// two and three bins apart, and below 0.005 beyond.
inline constexpr int kCrossKernelBins = 3;

// The Hann window's cross kernels of `segment` samples (eq. 11.9): for segments
// lag = 0, 1 hops apart and bins = -3..3 bins apart, weights q_i on the half-bin grid,
// i = 2 min(0, bins) - 6 .. 2 max(0, bins) + 6, such that the windowed transforms X_s
// of the segments have
//   E[X_s(f_k) X_{s+lag}(f_k + bins Δ)ᴴ] / (fs Σw²)
//     = e^{-2πi k lag D / L} Σ_i q_i S(f_k + i Δ / 2),   Δ = fs / L, D = ⌊L / 2⌋ the hop,
// for a process of spectrum S. Indexed [lag][bins + kCrossKernelBins]; the one of
// lag = bins = 0 is CrossSpectrum's kernel.
using CrossKernels =
    std::array<std::array<std::vector<std::complex<double>>, 2 * kCrossKernelBins + 1>,
               2>;
CrossKernels HannCrossKernels(int segment);

// The number of samples nearest `seconds` x `sample_rate_hz` whose only prime factors
// are 2, 3 and 5 (the larger of two as near), at least 8: the segment the spectral
// estimators use, since an FFT of a length with a large prime factor costs up to its
// square (20.48 s at 128 Hz: 2621 samples, a prime, against 2592 = 2^5 3^4, 20.25 s).
int FastSegment(double seconds, double sample_rate_hz);

// Accumulates Hann-windowed, mean-removed segments of `segment` samples with 50 %
// overlap; keeps one segment of samples, whatever the record's length.
class CrossSpectrumEstimator {
 public:
  // `segment` >= 8 samples; the bins with frequency in [low, high] Hz are kept.
  CrossSpectrumEstimator(int channels, double sample_rate_hz, int segment, double low,
                         double high);

  // The samples of `ranges` (sorted, disjoint; counted from the first consumed) are left
  // out: no segment holds one, and the segments start again after each range.
  void Exclude(std::vector<SampleRange> ranges);

  // The next samples (channels x m).
  void Consume(const Eigen::Ref<const Eigen::MatrixXd>& chunk);

  int segments() const { return spectrum_.segments; }
  // The average so far (zeros before the first whole segment).
  CrossSpectrum Result() const;

 private:
  void AddSegment();

  CrossSpectrum spectrum_;  // sums, not yet averaged
  std::vector<int> bins_;
  std::vector<double> window_;
  double window_power_ = 0;
  Eigen::MatrixXd buffer_;  // channels x segment, the newest samples
  int filled_ = 0;
  std::vector<SampleRange> excluded_;
  size_t next_range_ = 0;       // the first range not yet behind the samples consumed
  bool new_piece_ = true;       // the next segment starts a piece of the record
  std::int64_t spanned_ = 0;    // samples the averaged segments cover
};

}  // namespace suspcal

#endif  // SUSPCAL_RECORDING_SPECTRUM_H_
