// The fleet stage's files: manufacturing spreads, and the joint fleet fit's results.
#ifndef SUSPCAL_FLEET_FLEET_IO_H_
#define SUSPCAL_FLEET_FLEET_IO_H_

#include <string>
#include <vector>

#include "suspcal/fleet/fleet.h"
#include "suspcal/fleet/joint_calibration.h"

namespace suspcal {

// Reads {"spring": 0.05, "damper": 0.10, "mass": 0.03, "distribution":
// "uniform"|"normal"} (every field optional). Throws Error (bad input) naming the file
// and field.
ManufacturingSpread ReadSpread(const std::string& path);

// {"vehicle", "vehicles", "parameters", "residuals", "rounds", "iterations", "converged",
// "seconds", "linear_solver", "fleet": {"FL.spring_stiffness": {"nominal", "mean",
// "spread", "tied"}, ...}, "untied": [{"source", "part", "z"}]}, whole or not at all.
void WriteJointCalibration(const std::string& path,
                           const JointCalibrationSummary& summary);

// Writes DIR/NAME.joint.json for each vehicle (names[k] for summary.vehicles[k]; the
// format of calibrate's JSON, with its health against `nominal`'s values) and then
// DIR/joint.json (WriteJointCalibration); each file whole or not at all. Creates DIR.
// Throws Error (bad input) when it cannot be written.
void WriteJointFit(const std::string& dir, const std::vector<std::string>& names,
                   const Vehicle& nominal, const JointCalibrationSummary& summary);

}  // namespace suspcal

#endif  // SUSPCAL_FLEET_FLEET_IO_H_
