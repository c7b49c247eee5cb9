#include "monitor/internal/hankel.h"

namespace suspcal::internal {

// H(r, c) = R_{r + c + 1}, r, c = 0 .. i-1 (eq. 9.1): lags 1 .. 2i - 1, lag 0 (which
// carries the sensor noise) left out.
Eigen::MatrixXd Hankel(const std::function<Eigen::MatrixXd(int)>& lag, int channels,
                       int block_rows, int first_lag) {
  const int l = channels;
  Eigen::MatrixXd h(block_rows * l, block_rows * l);
  for (int r = 0; r < block_rows; ++r) {
    for (int c = 0; c < block_rows; ++c)
      h.block(r * l, c * l, l, l) = lag(r + c + first_lag);
  }
  return h;
}

}  // namespace suspcal::internal
