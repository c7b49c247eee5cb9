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

// Writes a recording: optional "# ..." comment lines, the header "time,<channels>", then
// one row per sample (time in s, accelerations in m/s², 9 significant digits). Nothing
// appears at `path` until Commit(); a writer destroyed without it leaves no file.
class CsvRecordingWriter : public SampleSink {
 public:
  // Throws Error (bad input) naming `path` when it cannot be created.
  CsvRecordingWriter(const std::string& path, const std::vector<std::string>& channels,
                     const std::vector<std::string>& comments);
  ~CsvRecordingWriter() override;

  void Consume(double time,
               const Eigen::Ref<const Eigen::VectorXd>& accelerations) override;
  // Throws Error (computation) when the file cannot be completed.
  void Commit();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

// How to read a recording.
struct RecordingOptions {
  // Sampling rate, Hz, for a file without a time column; 0 = take it from the time
  // column. With a time column it must agree with it (to `time_tolerance`) or be 0.
  double sample_rate_hz = 0;
  // The channels to use, in order. Empty = FL, FR, RL, RR. Other columns are ignored.
  std::vector<std::string> channels;
  // Largest allowed deviation of a time step from the first step, as a fraction of it.
  double time_tolerance = 0.01;
  // A channel with at least this fraction of its samples at its maximum or minimum
  // value is clipped (a healthy sensor reaches its extremes once).
  double clip_fraction = 0.005;
  // Transients found on the first pass are left out of what the second pass streams
  // (set to zero there, and skipped by the spectrum estimator).
  TransientOptions transients;

  bool IsValid(std::string* error) const;
};

// What a first pass over a recording found. Means and trends are per channel.
struct RecordingInfo {
  std::string path;
  std::vector<std::string> channels;  // the channels used, in order
  double sample_rate_hz = 0;             // Hz
  std::int64_t samples = 0;
  Eigen::VectorXd mean;   // m/s², per channel
  Eigen::VectorXd slope;  // m/s² per sample, least-squares linear trend per channel
  Eigen::VectorXd rms;    // m/s², of the detrended channel
  TransientScreen transients;  // the stretches StreamRecording leaves out
};

// First pass: checks the whole file and returns what the second pass needs. Throws
// Error (bad input) naming the file, the line, the column or the channel for: a missing
// file, no header, duplicate or missing channels, a ragged row, a non-numeric or
// non-finite cell, a non-uniform or non-increasing time column, fewer than two samples,
// a constant or clipped channel.
RecordingInfo ScanRecording(const std::string& path, const RecordingOptions& options);

// Second pass: calls `consume` with consecutive chunks of at most `chunk_samples`
// samples (channels x m, m/s²), mean and linear trend removed, the samples of
// info.transients set to zero. Memory is bounded by the chunk size. `info` must come
// from ScanRecording of the same file.
void StreamRecording(
    const RecordingInfo& info, int chunk_samples,
    const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>& consume);

// The same for a record already in memory (channels x samples): `consume` gets
// consecutive column blocks of at most `chunk_samples`.
void StreamMatrix(
    const Eigen::Ref<const Eigen::MatrixXd>& data, int chunk_samples,
    const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>& consume);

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
