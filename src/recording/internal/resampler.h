// Onto a uniform grid: the samples of a jittered clock interpolated at t0 + j h by an
// 8-point Lagrange polynomial through the nearest stamps of the same piece; the grid
// samples that fall in a gap between pieces are marked, never bridged (docs/model.md §8).
#ifndef SUSPCAL_RECORDING_INTERNAL_RESAMPLER_H_
#define SUSPCAL_RECORDING_INTERNAL_RESAMPLER_H_

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <functional>
#include <vector>

namespace suspcal::internal {

// The grid and the pieces of a record, from its first pass.
struct ClockPlan {
  bool resample = false;  // false: the rows are the grid
  double start_s = 0;     // first stamp
  double step_s = 0;      // grid step
  std::vector<std::int64_t> piece_starts;  // raw rows that follow a gap
};

class Resampler {
 public:
  // Gets each grid sample in order; `in_gap` marks one between pieces (`values` zero).
  using Emit = std::function<void(const Eigen::VectorXd& values, bool in_gap)>;

  Resampler(ClockPlan plan, int channels);

  // Raw row `row` (0-based, in order) at stamp `time_s`.
  void Add(std::int64_t row, double time_s, const Eigen::VectorXd& values,
           const Emit& emit);
  // After the last row.
  void Finish(const Emit& emit);

 private:
  static constexpr int kPoints = 8;
  double GridTime(std::int64_t j) const;
  // Emits the grid samples that the buffered rows determine; all of them at a piece end.
  void EmitReady(bool piece_end, const Emit& emit);
  Eigen::VectorXd Interpolate(double t) const;

  ClockPlan plan_;
  size_t next_piece_ = 0;
  std::int64_t next_grid_ = 0;
  std::deque<double> times_;
  std::deque<Eigen::VectorXd> values_;
  Eigen::VectorXd zero_;
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_RECORDING_INTERNAL_RESAMPLER_H_
