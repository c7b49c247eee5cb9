#include "suspcal/correlation.h"

#include <algorithm>
#include <cassert>

#include "internal/parallel.h"
#include "suspcal/error.h"

namespace suspcal {

Eigen::MatrixXd Correlations::Sum(int lag) const {
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(channels, channels);
  for (const auto& block : block_sums) sum += block[lag];
  return sum;
}

Eigen::MatrixXd Correlations::Lag(int lag) const {
  return Sum(lag) / static_cast<double>(samples - lag);
}

Eigen::MatrixXd Correlations::BlockLag(int block, int lag) const {
  return block_sums[block][lag] / static_cast<double>(block_counts[block][lag]);
}

CorrelationAccumulator::CorrelationAccumulator(int channels, int max_lag,
                                               std::int64_t total_samples,
                                               int num_blocks) {
  if (channels < 1 || max_lag < 1 || num_blocks < 1 ||
      total_samples < static_cast<std::int64_t>(num_blocks) * (max_lag + 1)) {
    ThrowBadInput(
        "correlations need at least one channel, a lag >= 1 and more than "
        "max_lag samples in each block");
  }
  c_.channels = channels;
  c_.max_lag = max_lag;
  c_.samples = total_samples;
  c_.block_sums.assign(num_blocks,
                       std::vector<Eigen::MatrixXd>(
                           max_lag + 1, Eigen::MatrixXd::Zero(channels, channels)));
  c_.block_counts.assign(num_blocks, std::vector<std::int64_t>(max_lag + 1, 0));
  c_.head.setZero(channels, max_lag + 1);
  c_.tail.setZero(channels, max_lag + 1);
  history_.setZero(channels, max_lag);
}

void CorrelationAccumulator::Add(const Eigen::Ref<const Eigen::MatrixXd>& chunk) {
  assert(chunk.rows() == c_.channels);
  const int lag_max = c_.max_lag;
  const Eigen::Index m = chunk.cols();
  if (seen_ + m > c_.samples) ThrowBadInput("more samples than announced");
  // work = [history | chunk]: column lag_max + j is sample seen_ + j.
  work_.resize(c_.channels, lag_max + m);
  work_.leftCols(lag_max) = history_;
  work_.rightCols(m) = chunk;
  const int nb = c_.num_blocks();
  Eigen::Index j = 0;
  while (j < m) {
    // The run of this chunk's samples that fall in one block.
    const std::int64_t t = seen_ + j;
    const int block = static_cast<int>(t * nb / c_.samples);
    const std::int64_t block_end = ((block + 1) * c_.samples + nb - 1) / nb;
    const Eigen::Index run = std::min<Eigen::Index>(m - j, block_end - t);
    auto add_lag = [&](int k) {
      // Products y_{s} y_{s-k}' for s = t .. t + run - 1 with s - k >= 0.
      const Eigen::Index skip = std::clamp<std::int64_t>(k - t, 0, run);
      const Eigen::Index len = run - skip;
      if (len == 0) return;
      const Eigen::Index later = lag_max + j + skip;
      c_.block_sums[block][k].noalias() +=
          work_.middleCols(later, len) * work_.middleCols(later - k, len).transpose();
      c_.block_counts[block][k] += len;
    };
    // Each lag's sum is written by one thread, in the same order as serially, so the
    // result does not depend on the number of cores.
    constexpr Eigen::Index kParallelProducts = 1 << 16;
    if (run * (lag_max + 1) >= kParallelProducts) {
      internal::ParallelFor(lag_max + 1, add_lag);
    } else {
      for (int k = 0; k <= lag_max; ++k) add_lag(k);
    }
    j += run;
  }
  // Keep the first and last max_lag + 1 samples and the history for the next chunk.
  for (Eigen::Index col = 0; col < m && seen_ + col <= lag_max; ++col) {
    c_.head.col(seen_ + col) = chunk.col(col);
  }
  for (Eigen::Index col = std::max<Eigen::Index>(0, m - (lag_max + 1)); col < m; ++col) {
    const std::int64_t back = c_.samples - 1 - (seen_ + col);  // 0 = last sample
    if (back <= lag_max) c_.tail.col(lag_max - back) = chunk.col(col);
  }
  history_ = work_.rightCols(lag_max);
  seen_ += m;
}

Correlations CorrelationAccumulator::Finish(double sample_rate) {
  if (seen_ != c_.samples) ThrowBadInput("fewer samples than announced");
  c_.sample_rate = sample_rate;
  return c_;
}

Correlations ComputeCorrelations(const Eigen::Ref<const Eigen::MatrixXd>& data,
                                 double sample_rate, int max_lag, int num_blocks) {
  CorrelationAccumulator accumulator(static_cast<int>(data.rows()), max_lag, data.cols(),
                                     num_blocks);
  constexpr Eigen::Index kChunk = 8192;
  for (Eigen::Index at = 0; at < data.cols(); at += kChunk) {
    accumulator.Add(data.middleCols(at, std::min(kChunk, data.cols() - at)));
  }
  return accumulator.Finish(sample_rate);
}

}  // namespace suspcal
