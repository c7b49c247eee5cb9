// Non-stationary stretches of a recording (a pothole, a kerb, a door slam): windows
// whose level lies far from the record's typical one, found so that they can be left
// out of the correlations and spectra that assume a stationary response
// (docs/verdict.md §5).
#ifndef SUSPCAL_RECORDING_TRANSIENTS_H_
#define SUSPCAL_RECORDING_TRANSIENTS_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace suspcal {

struct TransientOptions {
  bool enabled = true;
  // The record is judged in windows of this length, s.
  double window_s = 2.0;
  // A window is transient when, in some channel, the logarithm of its mean square lies
  // more than `threshold` robust standard deviations (1.4826 x the median absolute
  // deviation over the windows) above the windows' median.
  double threshold = 6.0;
  // Left out with it on each side, s: the car's response to a bump rings on.
  double guard_s = 2.0;
  // When more than this fraction of the record would go, the record is not stationary
  // with a few transients in it: nothing is left out, and the screen says so.
  double max_fraction = 0.25;

  bool IsValid(std::string* error) const;
};

// Samples [first, end) of a record.
struct SampleRange {
  std::int64_t first = 0;
  std::int64_t end = 0;
};

// Joins overlapping or touching ranges of a list sorted by start.
std::vector<SampleRange> MergeRanges(const std::vector<SampleRange>& sorted);

struct TransientScreen {
  std::vector<SampleRange> excluded;  // sorted, disjoint
  std::int64_t samples = 0;           // of the record
  double sample_rate_hz = 0;
  // Per excluded range: the channel whose level was furthest off, and that level's RMS
  // over the typical window's.
  std::vector<std::string> channels;
  std::vector<double> level_ratios;
  // Set when more than max_fraction was transient, so nothing was left out.
  bool non_stationary = false;
  double transient_fraction = 0;

  std::int64_t excluded_samples() const;
  bool Excludes(std::int64_t sample) const;
  // One line per range left out, or the non-stationary warning; "" when neither.
  std::string Report() const;
};

// Accumulates a record sample by sample in blocks of a fixed length, so that the window
// is set only when the rate is known; memory is 2 doubles per channel per 64 samples.
class TransientDetector {
 public:
  TransientDetector(int channels, const TransientOptions& options);

  void Add(const Eigen::Ref<const Eigen::VectorXd>& sample);
  // The screen of what was added, sampled at `sample_rate_hz`, naming `channels`.
  TransientScreen Finish(double sample_rate_hz,
                         const std::vector<std::string>& channels) const;

 private:
  TransientOptions options_;
  int channels_;
  std::int64_t samples_ = 0;
  // Per block of kBlock samples: per channel the sum and the sum of squares.
  std::vector<double> sums_, squares_;
};

// The screen of a record in memory (channels x samples).
TransientScreen ScreenTransients(const Eigen::Ref<const Eigen::MatrixXd>& data,
                                 double sample_rate_hz,
                                 const std::vector<std::string>& channels,
                                 const TransientOptions& options);

}  // namespace suspcal

#endif  // SUSPCAL_RECORDING_TRANSIENTS_H_
