// The block Hankel matrix of the subspace test (docs/monitor.md eq. 9.1), shared by the
// records' test and the model's side of it.
#ifndef SUSPCAL_MONITOR_INTERNAL_HANKEL_H_
#define SUSPCAL_MONITOR_INTERNAL_HANKEL_H_

#include <Eigen/Core>
#include <functional>

namespace suspcal::internal {

// Order of the anti-alias filter that conditions a record for the test's band.
inline constexpr int kFilterOrder = 8;

// H(r, c) = R_{r + c + first_lag}, r, c = 0 .. block_rows - 1, from the lag
// correlations `lag(k)` (channels x channels).
Eigen::MatrixXd Hankel(const std::function<Eigen::MatrixXd(int)>& lag, int channels,
                       int block_rows, int first_lag);

}  // namespace suspcal::internal

#endif  // SUSPCAL_MONITOR_INTERNAL_HANKEL_H_
