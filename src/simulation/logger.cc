#include "suspcal/simulation/logger.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "recording/internal/columns.h"

namespace suspcal {
namespace {

constexpr double kStandardGravity = 9.80665;

double MetresPerSecondSquaredPer(const std::string& unit) {
  double factor = 1;
  internal::UnitFactor(Quantity::kAcceleration, unit, &factor);
  return factor;
}

// The grid step: a tenth of the nominal step, or the stamps' resolution (1 ms, 1 µs)
// when that is coarser.
double GridStep(const LoggerEffects& logger, double sample_rate_hz) {
  const double tenth = 0.1 / sample_rate_hz;
  if (logger.time_unit == TimeUnit::kSeconds) return tenth;
  return std::max(internal::SecondsPer(logger.time_unit), tenth);
}

}  // namespace

bool LoggerEffects::IsValid(double sample_rate_hz, double duration_s,
                            std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  const double step = 1.0 / sample_rate_hz;
  if (!(clock_jitter_s >= 0 && clock_jitter_s < 0.5 * step)) {
    return fail(fmt::format("--clock-jitter must be in [0, half a step = {:g} s), got {}",
                            0.5 * step, clock_jitter_s));
  }
  if (gaps < 0 || (gaps > 0 && !(gap_s > 0 && gaps * gap_s < 0.05 * duration_s))) {
    return fail(fmt::format("--gaps COUNT:SECONDS must be >= 0 gaps of > 0 s, together "
                            "under 5 % of the record; got {}:{}",
                            gaps, gap_s));
  }
  if (units != "m/s2" && units != "g" && units != "mg") {
    return fail(fmt::format("logger units must be m/s2, g or mg, got {}", units));
  }
  if (changes_clock() && std::fmod(step / GridStep(*this, sample_rate_hz) + 1e-9, 1.0) > 2e-9) {
    return fail(fmt::format("the sampling step {:g} s must be a multiple of the stamps' "
                            "resolution {:g} s",
                            step, GridStep(*this, sample_rate_hz)));
  }
  return true;
}

std::string LoggerEffects::time_column() const {
  if (time_unit == TimeUnit::kMilliseconds) return "time_ms";
  if (time_unit == TimeUnit::kMicroseconds) return "time_us";
  return "time";
}

std::string LoggerEffects::Describe() const {
  std::string out = fmt::format("accelerations in {}, time in {}", units,
                                TimeUnitName(time_unit));
  if (clock_jitter_s > 0) out += fmt::format(", clock jitter +-{:g} s", clock_jitter_s);
  if (gaps > 0) out += fmt::format(", {} gaps of {:g} s", gaps, gap_s);
  if (gravity) out += ", 1 g offset";
  if (speed_column) out += ", speed column in m/s";
  return out;
}

double LoggerGridRate(const LoggerEffects& logger, double sample_rate_hz) {
  return logger.changes_clock() ? 1.0 / GridStep(logger, sample_rate_hz) : sample_rate_hz;
}

LoggerSink::LoggerSink(const LoggerEffects& logger, double sample_rate_hz,
                       double duration_s, std::uint64_t seed,
                       std::vector<bool> accelerations, RoadOptions road,
                       SampleSink* sink)
    : logger_(logger),
      sink_(sink),
      factors_(Eigen::ArrayXd::Ones(static_cast<Eigen::Index>(accelerations.size()))),
      offsets_(Eigen::ArrayXd::Zero(static_cast<Eigen::Index>(accelerations.size()))),
      value_factor_(1.0 / MetresPerSecondSquaredPer(logger.units)),
      offset_(logger.gravity ? kStandardGravity / MetresPerSecondSquaredPer(logger.units)
                             : 0.0),
      time_factor_(1.0 / internal::SecondsPer(logger.time_unit)),
      grid_step_(1.0 / LoggerGridRate(logger, sample_rate_hz)),
      road_(std::move(road)),
      speed_rng_(seed ^ 0x5851f42d4c957f2dULL) {
  for (size_t c = 0; c < accelerations.size(); ++c) {
    if (!accelerations[c]) continue;
    factors_(static_cast<Eigen::Index>(c)) = value_factor_;
    offsets_(static_cast<Eigen::Index>(c)) = offset_;
  }
  if (!logger.changes_clock()) return;
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> jitter(-logger.clock_jitter_s,
                                                logger.clock_jitter_s);
  // Gap starts: spread over the middle of the record, at least a tenth apart.
  std::vector<double> gap_starts;
  std::uniform_real_distribution<double> where(0.1 * duration_s, 0.9 * duration_s);
  while (static_cast<int>(gap_starts.size()) < logger.gaps) {
    const double t = where(rng);
    if (std::all_of(gap_starts.begin(), gap_starts.end(),
                    [&](double s) { return std::abs(s - t) > 0.1 * duration_s; })) {
      gap_starts.push_back(t);
    }
  }
  const std::int64_t samples = std::llround(duration_s * sample_rate_hz);
  const std::int64_t grid_end = std::llround(duration_s / grid_step_);
  for (std::int64_t k = 0; k < samples; ++k) {
    const double nominal = k / sample_rate_hz;
    if (std::any_of(gap_starts.begin(), gap_starts.end(), [&](double s) {
          return nominal >= s && nominal < s + logger.gap_s;
        })) {
      continue;
    }
    const double t = k == 0 ? 0.0 : nominal + jitter(rng);
    std::int64_t index = std::llround(t / grid_step_);
    if (!stamps_.empty()) index = std::max(index, stamps_.back() + 1);
    if (index >= grid_end) break;
    stamps_.push_back(std::max<std::int64_t>(index, 0));
  }
}

void LoggerSink::Consume(double time, const Eigen::Ref<const Eigen::VectorXd>& accelerations) {
  const std::int64_t index = index_++;
  if (logger_.changes_clock()) {
    if (next_ >= stamps_.size() || stamps_[next_] != index) return;
    ++next_;
    time = static_cast<double>(index) * grid_step_;
  }
  Eigen::VectorXd values(accelerations.size() + (logger_.speed_column ? 1 : 0));
  values.head(accelerations.size()) = accelerations.array() * factors_ + offsets_;
  if (logger_.speed_column) {
    std::uniform_real_distribution<double> error(-logger_.speed_error_m_s,
                                                 logger_.speed_error_m_s);
    values(values.size() - 1) = std::max(0.0, SpeedAt(road_, time) + error(speed_rng_));
  }
  // Stamps in ms or µs are integers, as loggers write them.
  const double stamp = time * time_factor_;
  sink_->Consume(logger_.time_unit == TimeUnit::kSeconds ? stamp : std::round(stamp), values);
}

}  // namespace suspcal
