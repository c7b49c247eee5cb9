// Named calibration problem instances (problems/instances/*.json, compiled into the
// library): a vehicle, its excitation, record length, faults, seed and the true
// per-corner values, for the tests, the benchmarks and `suspcal simulate --problem`.
#ifndef SUSPCAL_PROBLEMS_PROBLEM_INSTANCE_H_
#define SUSPCAL_PROBLEMS_PROBLEM_INSTANCE_H_

#include <string>
#include <vector>

#include "suspcal/simulation/simulation.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal::problems {

struct ProblemInstance {
  std::string name;
  std::string description;
  Vehicle nominal;               // the vehicle file's values: what calibrate is given
  Vehicle truth;                 // nominal with the faults: what it should find
  SimulationOptions simulation;  // road, duration, rate, noise, faults, seed
};

// The instance called `name`. Throws Error (bad input) for an unknown name, and for a
// malformed file or one whose "truth" disagrees with its vehicle and faults.
ProblemInstance ReadProblemInstance(const std::string& name);

std::vector<std::string> ProblemInstanceNames();

}  // namespace suspcal::problems

#endif  // SUSPCAL_PROBLEMS_PROBLEM_INSTANCE_H_
