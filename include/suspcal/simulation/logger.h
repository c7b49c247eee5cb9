// What a real data logger does to a record, to test the reader against: a clock that
// jitters and drops stretches, stamps in integer ms or µs, accelerations in g or mg,
// gravity on the vertical axes (docs/model.md §8).
#ifndef SUSPCAL_SIMULATION_LOGGER_H_
#define SUSPCAL_SIMULATION_LOGGER_H_

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "suspcal/recording/recording.h"
#include "suspcal/simulation/road.h"

namespace suspcal {

struct LoggerEffects {
  // Each stamp is the nominal k / fs plus a uniform jitter in [-clock_jitter_s,
  // clock_jitter_s], rounded to a grid of a tenth of the nominal step (or of the stamp
  // unit's resolution, 1 ms or 1 µs, when coarser); the sample is the response at the
  // stamp's time.
  double clock_jitter_s = 0;
  // Stretches of this many seconds lost at random times, none in the first or last
  // tenth and none closer than a tenth of the record to another.
  int gaps = 0;
  double gap_s = 0;
  std::string units = "m/s2";  // m/s2, g or mg
  TimeUnit time_unit = TimeUnit::kSeconds;
  bool gravity = false;        // add 1 g to every channel, as a vertical axis reads it
  // Write a `speed` column (m/s) after the channels, as GPS or CAN give it: the road's
  // speed plus a uniform reading error of up to speed_error_m_s.
  bool speed_column = false;
  double speed_error_m_s = 0.1;

  // True when the logger changes the clock (jitter or gaps): the run is then simulated
  // on a finer grid that the stamps pick from.
  bool changes_clock() const { return clock_jitter_s > 0 || gaps > 0; }
  // True when the logger writes anything other than the plain record.
  bool active() const {
    return changes_clock() || units != "m/s2" || time_unit != TimeUnit::kSeconds || gravity ||
           speed_column;
  }
  // "time", "time_ms" or "time_us": the time column's name.
  std::string time_column() const;
  // For the file's comments: what the logger did.
  std::string Describe() const;
  bool IsValid(double sample_rate_hz, double duration_s, std::string* error) const;
};

// The rate to simulate at so that every stamp is a sample of the finer grid.
double LoggerGridRate(const LoggerEffects& logger, double sample_rate_hz);

// Receives the run on the grid of LoggerGridRate and passes `sink` the samples at the
// logger's stamps, in the logger's units (time in its unit, from 0).
class LoggerSink : public SampleSink {
 public:
  // `accelerations` marks the channels the units and gravity apply to (rates stay in
  // rad/s); `road` gives the car's speed for the speed column (SpeedAt).
  LoggerSink(const LoggerEffects& logger, double sample_rate_hz, double duration_s,
             std::uint64_t seed, std::vector<bool> accelerations, RoadOptions road,
             SampleSink* sink);

  void Consume(double time,
               const Eigen::Ref<const Eigen::VectorXd>& accelerations) override;

 private:
  LoggerEffects logger_;
  SampleSink* sink_;
  Eigen::ArrayXd factors_, offsets_;  // per channel: to the logger's unit, its gravity
  double value_factor_;  // from m/s² to the logger's unit
  double offset_;        // gravity in the logger's unit
  double time_factor_;   // from s to the time unit
  double grid_step_;     // s
  std::vector<std::int64_t> stamps_;  // grid indices of the stamps, increasing
  RoadOptions road_;
  std::mt19937_64 speed_rng_;
  size_t next_ = 0;
  std::int64_t index_ = 0;
};

}  // namespace suspcal

#endif  // SUSPCAL_SIMULATION_LOGGER_H_
