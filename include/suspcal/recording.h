// Accelerometer recordings: the CSV format that `simulate` writes and `identify` and
// `calibrate` read. Format: docs/model.md §8.
#ifndef SUSPCAL_RECORDING_H_
#define SUSPCAL_RECORDING_H_

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "suspcal/simulation.h"

namespace suspcal {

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

// Simulates (see Simulate) into the CSV recording `csv_path` and, when `truth_path` is
// not empty, writes TruthJson there. Both files are written whole or not at all: both
// temporary files are created before the simulation starts (an unwritable path fails
// at once) and renamed into place only when both are complete. The CSV comments carry
// the vehicle, road, faults, noise and seed.
SimulationSummary SimulateToCsv(const Vehicle& vehicle, const SensorLayout& layout,
                                const SimulationOptions& options,
                                const std::string& csv_path,
                                const std::string& truth_path);

}  // namespace suspcal

#endif  // SUSPCAL_RECORDING_H_
