// Lag correlations of a multichannel recording, accumulated chunk by chunk in bounded
// memory, whole-record and per block (for the uncertainty). docs/identification.md §2.
#ifndef SUSPCAL_RECORDING_CORRELATION_H_
#define SUSPCAL_RECORDING_CORRELATION_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

namespace suspcal {

// Sums of lagged products S_k = sum_t y_{t+k} y_t' (channels x channels, k = 0..max_lag),
// split by the block of t + k, with the first and last samples kept for the exact data
// Hankel Gram of SSI-data (eq. 2.4).
struct Correlations {
  int channels = 0;
  int max_lag = 0;
  std::int64_t samples = 0;
  double sample_rate_hz = 0;  // Hz
  // block_sums[b][k]: sum over the products whose later sample lies in block b.
  std::vector<std::vector<Eigen::MatrixXd>> block_sums;
  // block_counts[b][k]: the number of those products.
  std::vector<std::vector<std::int64_t>> block_counts;
  Eigen::MatrixXd head;  // channels x (max_lag + 1): the first samples
  Eigen::MatrixXd tail;  // channels x (max_lag + 1): the last samples

  int num_blocks() const { return static_cast<int>(block_sums.size()); }
  // Whole-record sum S_k over all blocks.
  Eigen::MatrixXd Sum(int lag) const;
  // R_k = S_k / (N - k), the unbiased lag correlation (eq. 2.1), m²/s⁴.
  Eigen::MatrixXd Lag(int lag) const;
  // R_k of block b alone.
  Eigen::MatrixXd BlockLag(int block, int lag) const;
  // The correlations of the channels each multiplied by its `weight`.
  Correlations Weighted(const Eigen::VectorXd& weight) const;
};

// How the lagged products of a run of samples are summed (docs/identification.md eq.
// 2.2): as matrix products (direct: l² (K + 1) multiply-adds a sample for l channels and
// largest lag K), or through FFTs of pieces of the run zero-padded to a power of two L
// and of their lagged windows (2l real transforms of L log2 L a piece of L - K samples,
// and l² inverse ones a run). kAuto takes, run by run, the one a cost model fitted to
// this code's benchmark predicts faster; the sums agree to rounding either way.
enum class CorrelationMethod { kAuto, kDirect, kFft };

// Accumulates Correlations from consecutive chunks of a record of known length.
class CorrelationAccumulator {
 public:
  // `total_samples` fixes the block boundaries; `num_blocks` >= 1.
  CorrelationAccumulator(int channels, int max_lag, std::int64_t total_samples,
                         int num_blocks,
                         CorrelationMethod method = CorrelationMethod::kAuto);
  CorrelationAccumulator(CorrelationAccumulator&&) noexcept;
  CorrelationAccumulator& operator=(CorrelationAccumulator&&) noexcept;
  ~CorrelationAccumulator();

  // Adds the next chunk (channels x m); the chunks together must make up the record.
  void Add(const Eigen::Ref<const Eigen::MatrixXd>& chunk);

  // The accumulated sums; every sample must have been added.
  Correlations Finish(double sample_rate_hz);

 private:
  struct FftWork;  // transforms and spectra, kept between chunks

  // Add to `block`'s sums the products whose later sample is one of the `run` samples
  // from column max_lag + j of work_ (record sample t on).
  void AddRunDirect(int block, std::int64_t t, Eigen::Index j, Eigen::Index run);
  void AddRunFft(int block, Eigen::Index j, Eigen::Index run);

  Correlations c_;
  CorrelationMethod method_;
  Eigen::MatrixXd history_;  // channels x max_lag: the samples before the chunk
  std::int64_t seen_ = 0;
  Eigen::MatrixXd work_;  // channels x (max_lag + chunk): history, then the chunk
  std::unique_ptr<FftWork> fft_;
};

// Convenience: the correlations of an in-memory record (channels x samples).
Correlations ComputeCorrelations(const Eigen::Ref<const Eigen::MatrixXd>& data,
                                 double sample_rate_hz, int max_lag, int num_blocks,
                                 CorrelationMethod method = CorrelationMethod::kAuto);

}  // namespace suspcal

#endif  // SUSPCAL_RECORDING_CORRELATION_H_
