#include "recording/internal/resampler.h"

#include <algorithm>
#include <cassert>

namespace suspcal::internal {

Resampler::Resampler(ClockPlan plan, int channels)
    : plan_(std::move(plan)), zero_(Eigen::VectorXd::Zero(channels)) {}

double Resampler::GridTime(std::int64_t j) const {
  return plan_.start_s + static_cast<double>(j) * plan_.step_s;
}

void Resampler::Add(std::int64_t row, double time_s, const Eigen::VectorXd& values,
                    const Emit& emit) {
  if (!plan_.resample) {
    emit(values, false);
    return;
  }
  if (next_piece_ < plan_.piece_starts.size() && row == plan_.piece_starts[next_piece_]) {
    ++next_piece_;
    EmitReady(true, emit);
    // A grid sample within a millionth of a step of the next stamp belongs to it.
    while (GridTime(next_grid_) < time_s - 1e-6 * plan_.step_s) {
      emit(zero_, true);
      ++next_grid_;
    }
    times_.clear();
    values_.clear();
  }
  times_.push_back(time_s);
  values_.push_back(values);
  EmitReady(false, emit);
}

void Resampler::Finish(const Emit& emit) {
  if (plan_.resample) EmitReady(true, emit);
}

void Resampler::EmitReady(bool piece_end, const Emit& emit) {
  constexpr int kAhead = kPoints / 2;
  const size_t n = times_.size();
  if (n == 0) return;
  while (true) {
    const double t = GridTime(next_grid_);
    const bool ready = piece_end ? t <= times_.back() + 1e-6 * plan_.step_s
                                 : n > kAhead && times_[n - kAhead] > t;
    if (!ready) break;
    emit(Interpolate(t), false);
    ++next_grid_;
  }
  // Keep the rows the next grid sample's stencil may use, and a full stencil for the
  // piece's end.
  const double next = GridTime(next_grid_);
  while (times_.size() > kPoints && times_[kAhead] <= next) {
    times_.pop_front();
    values_.pop_front();
  }
}

Eigen::VectorXd Resampler::Interpolate(double t) const {
  const int n = static_cast<int>(times_.size());
  // The last stamp at or before t, and a stencil of kPoints around it inside the piece.
  int at = static_cast<int>(std::upper_bound(times_.begin(), times_.end(), t) -
                            times_.begin()) - 1;
  at = std::max(at, 0);
  const int points = std::min(n, kPoints);
  const int first = std::clamp(at - (kPoints / 2 - 1), 0, n - points);
  Eigen::VectorXd out = Eigen::VectorXd::Zero(zero_.size());
  for (int k = first; k < first + points; ++k) {
    double weight = 1;
    for (int m = first; m < first + points; ++m) {
      if (m != k) weight *= (t - times_[m]) / (times_[k] - times_[m]);
    }
    out += weight * values_[k];
  }
  return out;
}

}  // namespace suspcal::internal
