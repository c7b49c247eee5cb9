// Accelerometer recordings: the CSV format that `simulate` writes and `identify` and
// `calibrate` read. Format: docs/model.md §8.
#ifndef SUSPCAL_RECORDING_RECORDING_H_
#define SUSPCAL_RECORDING_RECORDING_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "suspcal/recording/transients.h"
#include "suspcal/vehicle/layout.h"

namespace suspcal {

// Receives the recording sample by sample.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  // `time` in s from the start of the recording; `accelerations` in m/s², one per sensor.
  virtual void Consume(double time,
                       const Eigen::Ref<const Eigen::VectorXd>& accelerations) = 0;
};

// Writes a recording: optional "# ..." comment lines, the header "<time>,<channels>",
// then one row per sample (time in the time column's unit, 15 significant digits; values
// as given, 9 significant digits). Nothing
// appears at `path` until Commit(); a writer destroyed without it leaves no file.
class CsvRecordingWriter : public SampleSink {
 public:
  // Throws Error (bad input) naming `path` when it cannot be created.
  CsvRecordingWriter(const std::string& path, const std::vector<std::string>& channels,
                     const std::vector<std::string>& comments,
                     const std::string& time_column = "time");
  ~CsvRecordingWriter() override;

  void Consume(double time,
               const Eigen::Ref<const Eigen::VectorXd>& accelerations) override;
  // Throws Error (computation) when the file cannot be completed.
  void Commit();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

// Writes a recording as a MATLAB file: one double column vector per channel and one
// for time (s), the variables named as the channels. Holds the record in memory until
// Commit(), which writes the file whole (through a temporary file beside it).
enum class MatVersion { kV5, kV73 };
class MatRecordingWriter : public SampleSink {
 public:
  MatRecordingWriter(std::string path, std::vector<std::string> channels,
                     MatVersion version = MatVersion::kV5,
                     std::string time_variable = "time");
  ~MatRecordingWriter() override;

  void Consume(double time,
               const Eigen::Ref<const Eigen::VectorXd>& accelerations) override;
  // Throws Error (bad input) when the file cannot be created, (computation) when it
  // cannot be completed.
  void Commit();

 private:
  std::string path_;
  std::vector<std::string> channels_;
  MatVersion version_;
  std::string time_variable_;
  std::vector<double> time_;
  std::vector<std::vector<double>> values_;
};

// What a channel measures: it sets the units the channel may be in and the levels a
// car's body or wheel can reach.
enum class Quantity { kAcceleration, kAngularRate, kWheelAcceleration };

// One channel to read: its column (CSV) or variable (MATLAB) name, and how its numbers
// become SI: value = sign x scale x (number in `unit`).
struct ChannelSpec {
  ChannelSpec() = default;
  ChannelSpec(std::string channel_name) : name(std::move(channel_name)) {}  // NOLINT
  ChannelSpec(const char* channel_name) : name(channel_name) {}             // NOLINT

  std::string name;
  Quantity quantity = Quantity::kAcceleration;
  // m/s2 (also m/s^2, m/s²), g or mg for an acceleration, rad/s or deg/s for an
  // angular rate; "" = the header's unit, else (accelerations) RecordingOptions::units,
  // else m/s2 or rad/s.
  std::string unit;
  double scale = 1;
  double sign = 1;
};

// The layout's sensors as channels to read, with their units, scales and signs.
std::vector<ChannelSpec> ChannelSpecs(const SensorLayout& layout);

// The unit of a time column: from the header (time_ms, Time [us], t(s)) or given.
enum class TimeUnit { kFromHeader, kSeconds, kMilliseconds, kMicroseconds };
const char* TimeUnitName(TimeUnit unit);  // "s", "ms", "us"; "" for kFromHeader
// "s", "ms", "us" (or "µs"); false for anything else.
bool ParseTimeUnit(const std::string& text, TimeUnit* unit);

// The levels a car's channel can have, SI units, RMS after the offset and trend are
// removed: above the maximum no car body (or wheel) moves so, below the minimum the
// channel is under any accelerometer's noise. Either is most often a unit mistake.
struct LevelLimits {
  double acceleration_min = 1e-3;  // m/s²
  double acceleration_max = 50;    // m/s²
  double wheel_acceleration_max = 500;  // m/s²: a wheel hub's on a rough road
  double angular_rate_min = 1e-4;  // rad/s: a MEMS gyro's noise over the ride band
  double angular_rate_max = 1;     // rad/s: 57 °/s RMS, no car body's pitch or roll
};

// How to read a recording.
struct RecordingOptions {
  // Sampling rate, Hz, for a file without a time column; 0 = take it from the time
  // column. With a time column it must agree with it (to `time_tolerance`) or be 0.
  double sample_rate_hz = 0;
  // The channels to use, in order. Empty = FL, FR, RL, RR. Other columns are ignored.
  std::vector<ChannelSpec> channels;
  // The unit of acceleration channels whose ChannelSpec names none: "" = the header's
  // or m/s2.
  std::string units;
  TimeUnit time_unit = TimeUnit::kFromHeader;  // kFromHeader: seconds unless it says
  // Steps within this fraction of the median step are a uniform clock, read as it is;
  // a clock with larger jitter is resampled onto a uniform grid (docs/model.md §8).
  double time_tolerance = 0.01;
  // A step longer than this, s, is a gap that is never bridged: the record is split
  // there. 0 = 2.5 median steps (one lost sample is bridged, two are not).
  double max_gap_s = 0;
  // Each piece between gaps must last this long, s; a shorter one is refused.
  double min_piece_s = 20;
  // A channel with at least this fraction of its samples at its maximum or minimum
  // value is clipped (a healthy sensor reaches its extremes once).
  double clip_fraction = 0.005;
  LevelLimits levels;
  // A speed column's rows below this, m/s, stand; a record whose speed stays within
  // `speed_tolerance` (a fraction) of its median is fitted at that speed.
  double standing_speed_m_s = 1.0;
  double speed_tolerance = 0.1;
  // A record whose speed varies is cut into stretches of steady speed; one shorter than
  // this, s, is left out (the car was changing speed).
  double min_stretch_s = 30;
  // Transients found on the first pass are left out of what the second pass streams
  // (set to zero there, and skipped by the spectrum estimator).
  TransientOptions transients;

  bool IsValid(std::string* error) const;
};

// A step of the time column longer than the largest bridged one: the record is split
// there, and the grid samples in between are left out.
struct ClockGap {
  long line = 0;          // of the row after the gap (its index in a MATLAB file)
  std::int64_t row = 0;   // 0-based index of that row
  double from_s = 0;      // time stamps either side, s from the first
  double to_s = 0;
  SampleRange samples;  // the grid samples left out
};

// The time column as read: its steps, and whether the record was resampled.
struct ClockReport {
  bool has_time = false;
  std::string time_unit;           // "s", "ms" or "us", as read
  std::int64_t stamps = 0;         // rows read
  double median_step_s = 0;
  double step_spread_s = 0;        // robust standard deviation of the steps
  double min_step_s = 0, max_step_s = 0;
  // True when the steps differ by more than the time tolerance or have gaps: the
  // record was interpolated onto a uniform grid at the median step (8-point Lagrange
  // over the stamps, docs/model.md §8).
  bool resampled = false;
  std::vector<ClockGap> gaps;
  double bridged_limit_s = 0;  // the longest step that is not a gap

  // A line on the clock when it was resampled or split, "" for a uniform one.
  std::string Report() const;
};

// A speed column (m/s, km/h or mph; from GPS or CAN, as loggers record it): the car's
// speed over the record.
// A stretch of a record at one speed: its grid samples and their median speed.
struct SpeedStretch {
  SampleRange samples;
  double speed_m_s = 0;  // 0 for a standing stretch
};

struct SpeedColumn {
  std::string name;  // "" when the file has none
  double median_m_s = 0, min_m_s = 0, max_m_s = 0;
  double standing_fraction = 0;  // of the rows below RecordingOptions::standing_speed_m_s
  bool steady = false;           // within the tolerance of the median throughout
  bool standing = false;         // every row below the standing speed
  // The record cut where the speed leaves the tolerance of the running stretch's mean
  // (or crosses the standing speed), in order; stretches shorter than
  // RecordingOptions::min_stretch_s are left out.
  std::vector<SpeedStretch> stretches;

  bool present() const { return !name.empty(); }
};

// What a first pass over a recording found. Means and trends are per channel, SI units.
struct RecordingInfo {
  std::string path;
  std::vector<std::string> channels;  // the channels used, in order
  std::vector<ChannelSpec> specs;     // each with the unit it was read in
  double sample_rate_hz = 0;          // Hz, of the (uniform or resampled) record
  std::int64_t samples = 0;           // on the uniform grid, gaps included
  Eigen::VectorXd mean;   // SI, per channel: the offset removed (gravity on a vertical axis)
  Eigen::VectorXd slope;  // SI per sample, least-squares linear trend per channel
  Eigen::VectorXd rms;    // SI, of the detrended channel
  ClockReport clock;
  SpeedColumn speed;
  std::vector<std::string> ignored_columns;  // in the file, not in the layout
  TransientScreen transients;  // the stretches StreamRecording leaves out

  // The grid samples the analysis leaves out: gaps and transients, sorted, disjoint.
  std::vector<SampleRange> excluded() const;
  std::int64_t used_samples() const;
  // What reading did to the record: clock, offsets, ignored columns, transients.
  std::string Report() const;
};

// First pass: checks the whole file and returns what the second pass needs. A file
// ending in .mat is read as MATLAB (v5 or v7.3), one numeric vector per channel and an
// optional time vector; any other as CSV. Throws Error (bad input) naming the file, the
// line (or variable), the column or the channel for: a missing file, no header,
// duplicate or missing channels, a ragged row, a non-numeric or non-finite cell, a
// non-increasing time column, a piece between gaps too short, fewer than two samples, a
// unit that is unknown or contradicts the header, a constant or clipped channel, a
// level no car body has.
RecordingInfo ScanRecording(const std::string& path, const RecordingOptions& options);

// Second pass: calls `consume` with consecutive chunks of at most `chunk_samples`
// samples (channels x m, SI) on the uniform grid, mean and linear trend removed, the
// samples of info.excluded() set to zero. Memory is bounded by the chunk size. `info` must come
// from ScanRecording of the same file.
void StreamRecording(
    const RecordingInfo& info, int chunk_samples,
    const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>& consume);

// The same for a record already in memory (channels x samples): `consume` gets
// consecutive column blocks of at most `chunk_samples`.
void StreamMatrix(
    const Eigen::Ref<const Eigen::MatrixXd>& data, int chunk_samples,
    const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>& consume);

// The speed to fit a record at from its speed column: 0 for a standing record, the
// median for a steady one. Throws Error (bad input) naming the file for a speed that
// varies beyond the tolerance (one speed per record: give it, or calibrate, which fits
// each steady stretch at its own), or when `given` (a speed the user gave, m/s) disagrees
// with the column by more than the tolerance. Without a column: `given`, else 0.
double RecordSpeed(const RecordingInfo& info, const RecordingOptions& options,
                   const double* given);

// Samples per chunk of the streaming readers of suspcal: small next to any record,
// large enough that the per-chunk work is amortised.
inline constexpr int kStreamChunkSamples = 8192;

// Both passes into memory: channels x samples, detrended.
Eigen::MatrixXd ReadRecording(const std::string& path, const RecordingOptions& options,
                              RecordingInfo* info);

// The layout's sensors in the recording's channel order, the order of the identified
// shapes' entries. Throws Error (bad input) for a channel the layout does not place.
SensorLayout LayoutInChannelOrder(const SensorLayout& layout,
                                  const RecordingInfo& recording);

}  // namespace suspcal

#endif  // SUSPCAL_RECORDING_RECORDING_H_
