// The joint fleet fit against separate fits on a fleet folder written by
// `suspcal fleet`: per-part errors of both against each healthy vehicle's true values,
// then the joint fit's wall time for growing subsets of the fleet with both sparse
// linear solvers (median of REPEATS runs). Prints Markdown tables.
// Usage: joint_fleet DIR VEHICLE [REPEATS=3]
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "internal/json_io.h"
#include "internal/statistics.h"
#include "suspcal/fleet/joint_calibration.h"
#include "suspcal/health/baseline.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

struct FleetMember {
  CalibrationRecord record;
  Vehicle truth;
  bool healthy = true;
};

std::vector<FleetMember> ReadFleet(const std::string& dir) {
  std::vector<FleetMember> fleet;
  for (int index = 1;; ++index) {
    const std::string stem = fmt::format("{}/vehicle_{:04d}", dir, index);
    if (!std::filesystem::exists(stem + ".truth.json")) break;
    if (!std::filesystem::exists(stem + ".calibration.json")) continue;
    const nlohmann::json truth = internal::ParseJson(
        internal::ReadTextFile(stem + ".truth.json"), stem + ".truth.json");
    FleetMember m;
    m.truth = ParseVehicleJson(truth["vehicle"].dump(), stem + ".truth.json");
    m.healthy = truth["faults"].empty();
    m.record = ReadCalibration(stem + ".calibration.json");
    fleet.push_back(std::move(m));
  }
  return fleet;
}

double Seconds(const Vehicle& nominal, const std::vector<CalibrationRecord>& records,
               JointLinearSolver solver, int repeats) {
  std::vector<double> times;
  JointCalibrationOptions options;
  options.linear_solver = solver;
  for (int r = 0; r < repeats; ++r) {
    times.push_back(
        CalibrateJointly(nominal, records, CalibrationOptions(), options).seconds);
  }
  return internal::HighMedian(times);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: joint_fleet DIR VEHICLE [REPEATS=3]\n");
    return 2;
  }
  const Vehicle nominal = ReadVehicle(argv[2]);
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 3;
  const std::vector<FleetMember> fleet = ReadFleet(argv[1]);
  std::vector<CalibrationRecord> records;
  for (const FleetMember& m : fleet) records.push_back(m.record);
  const JointCalibrationSummary joint =
      CalibrateJointly(nominal, records, CalibrationOptions(), JointCalibrationOptions());
  std::printf("%s\n", joint.Report().c_str());

  std::printf(
      "| part | healthy vehicles | separate: median abs error %% | rms %% | joint: "
      "median abs error %% | rms %% | rms ratio joint / separate |\n"
      "|---|---|---|---|---|---|---|\n");
  for (size_t j = 0; j < joint.fleet.size(); ++j) {
    const bool damper = j >= kNumCorners;
    const int c = static_cast<int>(j % kNumCorners);
    std::vector<double> separate, together, abs_separate, abs_together;
    for (size_t k = 0; k < fleet.size(); ++k) {
      if (!fleet[k].healthy) continue;
      const CornerParameters& t = fleet[k].truth.corners[c];
      const double truth = damper ? t.damper_coefficient : t.spring_stiffness;
      const double own =
          damper ? records[k].damper_coefficient[c] : records[k].spring_stiffness[c];
      const double shared = joint.vehicles[k].parameters[j].value;
      separate.push_back(own / truth - 1);
      together.push_back(shared / truth - 1);
      abs_separate.push_back(std::abs(separate.back()));
      abs_together.push_back(std::abs(together.back()));
    }
    std::printf("| %s | %zu | %.2f | %.2f | %.2f | %.2f | %.2f |\n",
                joint.fleet[j].name.c_str(), separate.size(),
                100 * internal::HighMedian(abs_separate), 100 * internal::Rms(separate),
                100 * internal::HighMedian(abs_together), 100 * internal::Rms(together),
                internal::Rms(together) / internal::Rms(separate));
  }

  std::printf(
      "\n| vehicles | unknowns | SPARSE_NORMAL_CHOLESKY s | SPARSE_SCHUR s | ratio |\n"
      "|---|---|---|---|---|\n");
  for (size_t n : {100, 250, 500, 1000, 2000}) {
    if (n > records.size()) break;
    const std::vector<CalibrationRecord> subset(records.begin(), records.begin() + n);
    const double cholesky =
        Seconds(nominal, subset, JointLinearSolver::kSparseNormalCholesky, repeats);
    const double schur =
        Seconds(nominal, subset, JointLinearSolver::kSparseSchur, repeats);
    std::printf("| %zu | %zu | %.2f | %.2f | %.2f |\n", n, 8 * (n + 1), cholesky, schur,
                schur / cholesky);
  }
  return 0;
}
