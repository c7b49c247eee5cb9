// A simulated run as a recording: a CSV file (with its ground truth), or a matrix in
// memory for tests and studies.
#ifndef SUSPCAL_SIMULATION_SIMULATED_RECORD_H_
#define SUSPCAL_SIMULATION_SIMULATED_RECORD_H_

#include <Eigen/Core>
#include <string>

#include "suspcal/recording/recording.h"
#include "suspcal/simulation/simulation.h"

namespace suspcal {

// Simulates (see Simulate) into the recording `recording_path` (MATLAB v5 for a name
// ending in .mat, else CSV), through options.logger's effects, and, when `truth_path`
// is not empty, writes TruthJson there. Both files are written whole or not at all:
// the temporary files are created before the simulation starts (an unwritable CSV or
// truth path fails at once) and renamed into place only when both are complete. The
// CSV comments carry the vehicle, road, faults, noise, seed and logger.
SimulationSummary SimulateToFile(const Vehicle& vehicle, const SensorLayout& layout,
                                 const SimulationOptions& options,
                                 const std::string& recording_path,
                                 const std::string& truth_path);

// The accelerations (sensors x samples) of Simulate(vehicle, layout, options).
Eigen::MatrixXd SimulatedRecord(const Vehicle& vehicle, const SensorLayout& layout,
                                const SimulationOptions& options);

// What IdentifyData needs to know of such a record: its channels (the layout's names),
// rate and length; `name` stands for the file in messages.
RecordingInfo SimulatedRecordInfo(const SensorLayout& layout,
                                  const SimulationOptions& options,
                                  const Eigen::MatrixXd& record,
                                  const std::string& name = "simulated");

}  // namespace suspcal

#endif  // SUSPCAL_SIMULATION_SIMULATED_RECORD_H_
