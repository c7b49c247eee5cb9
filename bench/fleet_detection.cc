// Detection performance of calibrate + fleet baseline against calibrate + nominal values:
// a baseline fleet of healthy vehicles with manufacturing spread, then, with other seeds,
// healthy vehicles (false alarms) and faulty ones (each corner's damper -25/-50/-80 %,
// each spring -20 %). Prints Markdown tables and the ROC of the baseline test for 25 %
// damper losses.
// Usage: fleet_detection [VEHICLE=reference_sedan [BASELINE_COUNT=200 [PER_FAULT=10
//                         [HEALTHY=100]]]]
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "internal/parallel.h"
#include "problems/simulated_record.h"
#include "suspcal/baseline.h"
#include "suspcal/error.h"
#include "suspcal/fleet.h"
#include "suspcal/health.h"

namespace {

using namespace suspcal;

struct Run {
  std::vector<Fault> faults;
  bool fitted = false;
  CalibrationSummary calibration;
};

Run Calibrated(const Vehicle& nominal, std::uint64_t seed, int index,
               const std::vector<Fault>& faults) {
  Run run;
  run.faults = faults;
  const Vehicle built = SampleVehicle(nominal, ManufacturingSpread(), seed, index);
  const SensorLayout layout = CornerLayout(nominal);
  SimulationOptions simulation;
  simulation.noise_snr_db = 30;
  simulation.faults = faults;
  simulation.seed = seed * 100003 + index;
  const Eigen::MatrixXd y = problems::SimulatedRecord(built, layout, simulation);
  const RecordingInfo info =
      problems::SimulatedRecordInfo(layout, simulation, y, "simulated");
  try {
    const IdentificationResult id =
        IdentifyData(y, info, CalibrationIdentificationOptions());
    run.calibration = Calibrate(nominal, layout, id.modes, CalibrationOptions());
    run.fitted = true;
  } catch (const Error&) {
  }
  return run;
}

std::vector<Run> CalibrateAll(const Vehicle& nominal, std::uint64_t seed,
                              const std::vector<std::vector<Fault>>& faults) {
  std::vector<Run> runs(faults.size());
  internal::ParallelFor(static_cast<int>(faults.size()), [&](int k) {
    runs[k] = Calibrated(nominal, seed, k + 1, faults[k]);
  });
  return runs;
}

// Right part flagged and no other (healthy: no flag at all).
bool Correct(const HealthAssessment& h, const std::vector<Fault>& faults) {
  for (Corner c : kAllCorners) {
    for (Part part : {Part::kDamper, Part::kSpring}) {
      const bool flagged =
          part == Part::kDamper ? h.corner(c).damper.flagged : h.corner(c).spring.flagged;
      const bool faulty =
          !faults.empty() && faults[0].corner == c && faults[0].part == part;
      if (flagged != faulty) return false;
    }
  }
  return true;
}

bool AnyFlag(const HealthAssessment& h) { return h.AnyFlagged(); }

}  // namespace

int main(int argc, char** argv) {
  const std::string vehicle_name = argc > 1 ? argv[1] : "reference_sedan";
  const int baseline_count = argc > 2 ? std::atoi(argv[2]) : 200;
  const int per_fault = argc > 3 ? std::atoi(argv[3]) : 10;
  const int healthy_count = argc > 4 ? std::atoi(argv[4]) : 100;
  const Vehicle nominal = LoadVehicle(vehicle_name);

  // The baseline fleet (seed 1) and the test vehicles (seed 2).
  const std::vector<Run> fleet =
      CalibrateAll(nominal, 1, std::vector<std::vector<Fault>>(baseline_count));
  std::vector<CalibrationRecord> records;
  for (size_t k = 0; k < fleet.size(); ++k) {
    if (fleet[k].fitted)
      records.push_back(RecordOf(fleet[k].calibration, fmt::format("{}", k)));
  }
  const Baseline baseline = BuildBaseline(records, BaselineOptions());

  std::vector<std::vector<Fault>> cases(healthy_count);
  for (Corner c : kAllCorners) {
    for (double loss : {0.25, 0.5, 0.8}) {
      for (int k = 0; k < per_fault; ++k) cases.push_back({{c, Part::kDamper, loss}});
    }
    for (int k = 0; k < per_fault; ++k) cases.push_back({{c, Part::kSpring, 0.2}});
  }
  const std::vector<Run> tests = CalibrateAll(nominal, 2, cases);

  std::printf(
      "Baseline of %s: %d of %d vehicles used, %zu left out; z threshold %.2f\n\n",
      vehicle_name.c_str(), baseline.vehicles, baseline_count, baseline.excluded.size(),
      baseline.z_threshold);
  std::printf(
      "| fault | vehicles | correct with the baseline | correct against nominal values "
      "|\n"
      "|---|---|---|---|\n");
  for (size_t first = 0; first < tests.size();) {
    size_t last = first;
    while (last < tests.size() && cases[last].size() == cases[first].size() &&
           (cases[first].empty() ||
            (cases[last][0].corner == cases[first][0].corner &&
             cases[last][0].part == cases[first][0].part &&
             cases[last][0].reduction == cases[first][0].reduction))) {
      ++last;
    }
    int with_baseline = 0, with_nominal = 0;
    for (size_t k = first; k < last; ++k) {
      if (!tests[k].fitted) continue;
      with_baseline += Correct(
          AssessHealthAgainstBaseline(tests[k].calibration, baseline, HealthOptions()),
          tests[k].faults);
      with_nominal += Correct(
          AssessHealth(tests[k].calibration, nominal, HealthOptions()), tests[k].faults);
    }
    std::printf("| %s | %zu | %d | %d |\n",
                cases[first].empty() ? "healthy (no flag)"
                                     : FaultToString(cases[first][0]).c_str(),
                last - first, with_baseline, with_nominal);
    first = last;
  }

  // ROC of the baseline test: threshold z swept; true positives = 25 % damper losses
  // flagged at the right part, false positives = healthy vehicles with any flag.
  std::printf(
      "\n#### ROC of the baseline test (25 %% damper losses against healthy vehicles)\n\n"
      "| z threshold | false-alarm rate | detection rate |\n|---|---|---|\n");
  for (double z : {0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0}) {
    Baseline swept = baseline;
    swept.z_threshold = z;
    HealthOptions options;
    options.min_loss = 0.01;
    int healthy = 0, alarms = 0, faulty = 0, detected = 0;
    for (size_t k = 0; k < tests.size(); ++k) {
      if (!tests[k].fitted) continue;
      const HealthAssessment h =
          AssessHealthAgainstBaseline(tests[k].calibration, swept, options);
      if (cases[k].empty()) {
        ++healthy;
        alarms += AnyFlag(h);
      } else if (cases[k][0].part == Part::kDamper && cases[k][0].reduction == 0.25) {
        ++faulty;
        detected += h.corner(cases[k][0].corner).damper.flagged;
      }
    }
    std::printf("| %.1f | %.3f | %.3f |\n", z, static_cast<double>(alarms) / healthy,
                static_cast<double>(detected) / faulty);
  }
  return 0;
}
