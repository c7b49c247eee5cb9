// The baseline file: a fleet baseline as JSON, written and read back.
#ifndef SUSPCAL_HEALTH_BASELINE_IO_H_
#define SUSPCAL_HEALTH_BASELINE_IO_H_

#include <string>

#include "suspcal/health/baseline.h"

namespace suspcal {

// {"vehicle", "vehicles", "false_alarm", "part_false_alarm", "z_threshold", "corners":
// {"FL": {"damper": {"median", "observed_spread", "calibration_std", "part_spread"},
// "spring": {...}}, ...}, "sources": [...], "excluded": [{"source", "reason"}]}, whole or
// not at all.
void WriteBaseline(const std::string& path, const Baseline& baseline);

// Reads it back; throws Error (bad input) naming the file and field.
Baseline ReadBaseline(const std::string& path);

}  // namespace suspcal

#endif  // SUSPCAL_HEALTH_BASELINE_IO_H_
