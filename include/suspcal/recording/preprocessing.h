// Conditioning of a recording for one analysis band: Butterworth anti-alias low-pass
// and decimation, streamed chunk by chunk. docs/identification.md §1.
#ifndef SUSPCAL_RECORDING_PREPROCESSING_H_
#define SUSPCAL_RECORDING_PREPROCESSING_H_

#include <Eigen/Core>
#include <string>
#include <vector>

namespace suspcal {

// True when 0 < low < high (Hz); otherwise writes "band must be 0 < low < high Hz,
// got L:H" to `error` (when not null).
bool IsValidBand(double low_hz, double high_hz, std::string* error);

// The largest decimation factor q that keeps fs / q >= 2.5 f_high (at least 1), and the
// anti-alias cut-off for it: min(1.12 f_high, 0.45 fs / q), Hz.
int DecimationFactor(double sample_rate_hz, double band_high_hz);
double AntiAliasCutoff(double sample_rate_hz, double band_high_hz, int factor);

// A digital Butterworth low-pass (bilinear transform with pre-warping, eq. 1.1) of even
// order as a cascade of biquads, applied to every channel, followed by keeping every
// q-th sample. State is kept between chunks, so a chunked stream gives the same output
// as the whole record at once. With factor 1 and no cut-off it passes data through.
class Decimator {
 public:
  // `cutoff_hz` <= 0: no filter (factor must then be 1).
  Decimator(int channels, double sample_rate_hz, double cutoff_hz, int order, int factor);

  // Filters `in` (channels x m) and appends the kept samples to `out` (resized).
  void Process(const Eigen::Ref<const Eigen::MatrixXd>& in, Eigen::MatrixXd* out);

  double output_rate() const { return sample_rate_ / factor_; }

 private:
  struct Section {
    double b0, b1, b2, a1, a2;  // normalised, a0 = 1
  };
  std::vector<Section> sections_;
  Eigen::MatrixXd state1_, state2_;  // sections x channels (transposed direct form II)
  double sample_rate_;
  int factor_;
  long phase_ = 0;  // samples seen modulo factor
};

}  // namespace suspcal

#endif  // SUSPCAL_RECORDING_PREPROCESSING_H_
