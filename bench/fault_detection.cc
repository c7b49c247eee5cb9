// Fault detection over a fleet with manufacturing spread, by the two detectors: calibrate
// against a fleet baseline (and, for comparison, against the nominal values), and the
// model-free subspace test (monitor) with its sensitivity test for the corner, against
// one healthy car's reference recording (the fleet's) and against each car's own healthy
// recording. A baseline fleet of healthy vehicles (seed 1,
// white road, standing), then, with seed 2 and the test road, healthy vehicles (false
// alarms) and faulty ones (each corner's damper -25/-50/-80 %, each spring -20 %).
// Prints Markdown tables and the ROC of both detectors for 25 % damper losses, and
// writes the ROC as an SVG picture.
// Usage: fault_detection [VEHICLE=reference_sedan [TEST_ROAD=white [BASELINE_COUNT=200
//                         [PER_FAULT=10 [HEALTHY=100 [SVG=roc.svg [SETTING...]]]]]]]
// SETTING: free-masses fits each car's masses standing too (calibrate --free-masses),
// known-masses takes them as the file's at speed too (calibrate --known-masses); by
// default they are fitted at speed only, as calibrate does. ride-band runs the monitor
// over the ride band (monitor --band ride); two-orders there at orders 6 and 10, each
// with 100 blocks and the bootstrap covariance, joint (monitor --band ride --orders
// 6,10 --blocks 100 --covariance bootstrap; docs/monitor.md eq. 9.16), and orders=LIST
// after it (as orders=6,8,10) at those orders instead; first-order gives the monitor
// the first-order covariance of eq. 9.4 in either band (monitor --covariance first-order;
// by default the band's: the bootstrap of eq. 9.4b for the body band).
// TEST_ROAD: white (standing) or iso8608:A..H (at 15 m/s; the monitor's references stay
// standing, and the model's shift for the speed change is taken out, eq. 9.9: the
// nominal model's for the fleet reference, each car's calibration of its own reference
// record for its own).
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "internal/parallel.h"
#include "problems/calibrated_record.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/error.h"
#include "suspcal/fleet/fleet.h"
#include "suspcal/health/baseline.h"
#include "suspcal/health/health.h"
#include "suspcal/monitor/monitor.h"
#include "suspcal/simulation/road.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

struct Run {
  std::vector<Fault> faults;
  bool fitted = false;
  CalibrationSummary calibration;
  bool tested = false;         // by the monitor against the fleet's reference car
  JointMonitorResult monitor;  // at each of the monitor's orders, joint (eq. 9.16)
  bool self_tested = false;    // by the monitor against its own healthy reference record
  JointMonitorResult self_monitor;
};

struct Recording {
  Eigen::MatrixXd data;
  RecordingInfo info;
};

// Vehicle `index` of the fleet of `seed`, with `faults`, on `road`; `take` numbers the
// records of one car (its noise and road are drawn anew for each).
Recording Simulate(const Vehicle& nominal, std::uint64_t seed, int index,
                   const std::vector<Fault>& faults, const std::string& road,
                   int take = 0) {
  const Vehicle built = SampleVehicle(nominal, ManufacturingSpread(), seed, index);
  const SensorLayout layout = CornerLayout(nominal);
  SimulationOptions simulation;
  simulation.noise_snr_db = 30;
  simulation.faults = faults;
  simulation.seed = seed * 100003 + index + 7919 * take;
  simulation.road = ParseRoad(road, road == "white" ? 0.0 : 15.0);
  Recording r;
  r.data = SimulatedRecord(built, layout, simulation);
  r.info = SimulatedRecordInfo(layout, simulation, r.data, "simulated");
  return r;
}

// Which masses the spectral fit frees (calibrate --free-masses, --known-masses).
MassFit masses = MassFit::kFreeAtSpeed;
// The monitor's band, and the model side of its sensitivity test at the test road's
// speed (one for the fleet: every reference has the same geometry). The references are
// recorded standing; at speed the model's shift for the speed change is taken out of
// each residual (monitor --reference-speed 0 --speed 15, eq. 9.9).
// With several orders (the setting two-orders) each has its options, references,
// change model and shift, and the tests are joint (docs/monitor.md eq. 9.16).
MonitorOptions monitor_options;
std::vector<int> monitor_orders;            // empty: monitor_options' one order
std::vector<MonitorOptions> order_options;  // each order's, at the joint rate
std::vector<ChangeModel> change_models;
double test_speed = 0;                      // m/s
std::vector<Eigen::VectorXd> fleet_shifts;  // the fleet reference's, at speed
constexpr double kMonitorFalseAlarm = 0.01;

// The test of a record at the test speed against a standing reference at order t,
// whose shift for the speed change is `shift` when already known, else `model`'s.
MonitorResult TestAtSpeed(const MonitorReference& reference, const Recording& r,
                          const Vehicle& model, const Eigen::VectorXd* shift, int t) {
  const MonitorResult result = TestRecording(reference, r.data, r.info, order_options[t]);
  if (test_speed == 0) return result;
  if (shift != nullptr) return ShiftResidual(result, *shift);
  return ShiftResidual(result,
                       SpeedShift(reference, model, CornerLayout(model), 0, test_speed));
}

// The record's tests against references at each order, and their joint verdict.
JointMonitorResult TestAtOrders(const std::vector<MonitorReference>& references,
                                const Recording& r, const Vehicle& model,
                                const std::vector<Eigen::VectorXd>* shifts) {
  std::vector<int> orders;
  std::vector<MonitorResult> results;
  std::vector<ChangeLocation> locations;
  for (size_t t = 0; t < references.size(); ++t) {
    orders.push_back(order_options[t].order);
    results.push_back(TestAtSpeed(references[t], r, model,
                                  shifts != nullptr ? &(*shifts)[t] : nullptr, t));
    locations.push_back(LocateChange(references[t], results.back(), change_models[t]));
  }
  return CombineTests(orders, results, locations);
}

// The references of a recording at each order.
std::vector<MonitorReference> ReferencesOf(const Recording& r) {
  std::vector<MonitorReference> references;
  for (const MonitorOptions& o : order_options)
    references.push_back(BuildMonitorReference(r.data, r.info, o));
  return references;
}

// The test of the smallest p-value: its part explaining the residual best is where
// the joint test (eq. 9.5 at each order) points.
const ChangeLocation& BestLocation(const JointMonitorResult& j) {
  size_t best = 0;
  for (size_t t = 1; t < j.tests.size(); ++t) {
    if (j.tests[t].p_value < j.tests[best].p_value) best = t;
  }
  return j.locations[best];
}

double SmallestPValue(const JointMonitorResult& j) {
  double p = 1;
  for (const MonitorResult& t : j.tests) p = std::min(p, t.p_value);
  return p;
}

// calibrate's default, with the study's choice of masses.
CalibrationSummary CalibrateRecord(const Vehicle& nominal, const Recording& r,
                                   const std::string& road) {
  SpectralCalibrationOptions spectral;
  spectral.masses = masses;
  return problems::CalibrateRecord(nominal, CornerLayout(nominal), r.data, r.info,
                                   ParseRoad(road, road == "white" ? 0.0 : 15.0),
                                   spectral);
}

Run Detect(const Vehicle& nominal, const std::vector<MonitorReference>* reference,
           std::uint64_t seed, int index, const std::vector<Fault>& faults,
           const std::string& road) {
  Run run;
  run.faults = faults;
  const Recording r = Simulate(nominal, seed, index, faults, road);
  try {
    run.calibration = CalibrateRecord(nominal, r, road);
    run.fitted = true;
  } catch (const Error&) {
  }
  if (reference != nullptr) {
    try {
      run.monitor = TestAtOrders(*reference, r, nominal, &fleet_shifts);
      run.tested = true;
    } catch (const Error&) {
    }
    // The monitor's intended use: the same car's healthy record (standing, white road)
    // as its reference; at speed the shift is that of the car's calibration from this
    // record (calibrate --write-vehicle, then monitor --vehicle).
    try {
      const Recording own = Simulate(nominal, seed, index, {}, "white", 1);
      const std::vector<MonitorReference> self = ReferencesOf(own);
      const Vehicle model =
          test_speed > 0 ? CalibrateRecord(nominal, own, "white").fitted : nominal;
      run.self_monitor = TestAtOrders(self, r, model, nullptr);
      run.self_tested = true;
    } catch (const Error&) {
    }
  }
  return run;
}

std::vector<Run> DetectAll(const Vehicle& nominal,
                           const std::vector<MonitorReference>* reference,
                           std::uint64_t seed,
                           const std::vector<std::vector<Fault>>& faults,
                           const std::string& road) {
  std::vector<Run> runs(faults.size());
  internal::ParallelFor(static_cast<int>(faults.size()), [&](int k) {
    runs[k] = Detect(nominal, reference, seed, k + 1, faults[k], road);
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

bool IsQuarterDamperLoss(const std::vector<Fault>& f) {
  return !f.empty() && f[0].part == Part::kDamper && f[0].reduction == 0.25;
}

struct RocPoint {
  double threshold = 0;
  double false_alarm = 0, detection = 0;
};

// Baseline test with its z threshold swept: a detection is the right damper flagged, a
// false alarm any flag on a healthy vehicle.
std::vector<RocPoint> BaselineRoc(const std::vector<Run>& tests,
                                  const Baseline& baseline) {
  std::vector<RocPoint> roc;
  for (double z : {0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 8.0}) {
    Baseline swept = baseline;
    swept.z_threshold = z;
    HealthOptions options;
    options.min_loss = 0.01;
    int healthy = 0, alarms = 0, faulty = 0, detected = 0;
    for (const Run& t : tests) {
      if (!t.fitted) continue;
      const HealthAssessment h =
          AssessHealthAgainstBaseline(t.calibration, swept, options);
      if (t.faults.empty()) {
        ++healthy;
        alarms += h.AnyFlagged();
      } else if (IsQuarterDamperLoss(t.faults)) {
        ++faulty;
        detected += h.corner(t.faults[0].corner).damper.flagged;
      }
    }
    roc.push_back({z, static_cast<double>(alarms) / healthy,
                   static_cast<double>(detected) / faulty});
  }
  return roc;
}

// Monitor with its false-alarm rate swept: a detection is an alarm whose sensitivity
// test points to the faulty damper. With the fleet's
// reference car or each car's own.
std::vector<RocPoint> MonitorRoc(const std::vector<Run>& tests, bool own_reference) {
  std::vector<RocPoint> roc;
  for (double alpha :
       {0.999, 0.5, 0.2, 0.1, 0.05, 0.01, 1e-3, 1e-5, 1e-8, 1e-12, 1e-20}) {
    int healthy = 0, alarms = 0, faulty = 0, detected = 0;
    for (const Run& t : tests) {
      if (!(own_reference ? t.self_tested : t.tested)) continue;
      const JointMonitorResult& m = own_reference ? t.self_monitor : t.monitor;
      const ChangeLocation& l = BestLocation(m);
      const bool alarm =
          SmallestPValue(m) < JointFalseAlarm(alpha, static_cast<int>(m.tests.size()));
      if (t.faults.empty()) {
        ++healthy;
        alarms += alarm;
      } else if (IsQuarterDamperLoss(t.faults)) {
        ++faulty;
        detected += alarm && l.parts.front().part == ParameterName(t.faults[0]);
      }
    }
    roc.push_back({alpha, static_cast<double>(alarms) / healthy,
                   static_cast<double>(detected) / faulty});
  }
  return roc;
}

void PrintRoc(const std::string& title, const char* threshold,
              const std::vector<RocPoint>& roc) {
  std::printf("\n#### %s\n\n| %s | false-alarm rate | detection rate |\n|---|---|---|\n",
              title.c_str(), threshold);
  for (const RocPoint& p : roc) {
    std::printf("| %g | %.3f | %.3f |\n", p.threshold, p.false_alarm, p.detection);
  }
}

// Both ROC curves in the unit square, with the chance diagonal.
void WriteSvg(const std::string& path, const std::string& title,
              const std::vector<RocPoint>& baseline, const std::vector<RocPoint>& monitor,
              const std::vector<RocPoint>& own) {
  constexpr double kLeft = 60, kTop = 40, kSize = 320;
  auto x = [&](double v) { return kLeft + kSize * v; };
  auto y = [&](double v) { return kTop + kSize * (1 - v); };
  auto polyline = [&](const std::vector<RocPoint>& roc, const char* colour) {
    std::string points = fmt::format("{:.1f},{:.1f} ", x(0), y(0));
    for (auto it = roc.rbegin(); it != roc.rend(); ++it)
      points += fmt::format("{:.1f},{:.1f} ", x(it->false_alarm), y(it->detection));
    points += fmt::format("{:.1f},{:.1f}", x(1), y(1));
    return fmt::format(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"/>\n",
        points, colour);
  };
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n"
      "<rect x=\"0\" y=\"0\" width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      "<text x=\"{}\" y=\"20\">{}</text>\n"
      "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" "
      "stroke=\"black\"/>\n"
      "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"grey\" "
      "stroke-dasharray=\"4\"/>\n",
      kLeft + kSize + 200, kTop + kSize + 60, kLeft, title, kLeft, kTop, kSize, kSize,
      x(0), y(0), x(1), y(1));
  for (double t : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    svg +=
        fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>\n",
                    x(t), y(0) + 16, t);
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"end\">{}</text>\n",
                       x(0) - 6, y(t) + 4, t);
  }
  svg += fmt::format(
      "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">false-alarm rate "
      "(healthy cars)</text>\n"
      "<text x=\"16\" y=\"{:.1f}\" transform=\"rotate(-90 16 {:.1f})\" "
      "text-anchor=\"middle\">detection rate (right corner)</text>\n",
      x(0.5), y(0) + 36, y(0.5), y(0.5));
  svg += polyline(baseline, "#1f77b4") + polyline(monitor, "#d62728") +
         polyline(own, "#2ca02c");
  svg += fmt::format(
      "<text x=\"{0}\" y=\"{1}\" fill=\"#1f77b4\">calibrate + baseline</text>\n"
      "<text x=\"{0}\" y=\"{2}\" fill=\"#d62728\">monitor, fleet reference</text>\n"
      "<text x=\"{0}\" y=\"{3}\" fill=\"#2ca02c\">monitor, own reference</text>\n"
      "</svg>\n",
      kLeft + kSize + 15, kTop + 20, kTop + 40, kTop + 60);
  std::ofstream(path) << svg;
}

// The runs of each case, [first, last) in `cases` (the healthy ones, then each fault's).
std::vector<std::pair<size_t, size_t>> FaultGroups(
    const std::vector<std::vector<Fault>>& cases) {
  std::vector<std::pair<size_t, size_t>> groups;
  for (size_t first = 0; first < cases.size();) {
    size_t last = first;
    while (last < cases.size() && cases[last].size() == cases[first].size() &&
           (cases[first].empty() ||
            (cases[last][0].corner == cases[first][0].corner &&
             cases[last][0].part == cases[first][0].part &&
             cases[last][0].reduction == cases[first][0].reduction))) {
      ++last;
    }
    groups.emplace_back(first, last);
    first = last;
  }
  return groups;
}

// The directional alarm along the parts' curves for losses (docs/monitor.md eqs. 9.15,
// 9.15b) of each car's test against its own reference, located by the part that
// raised it.
void PrintDirectionalAlarms(const std::vector<Run>& tests,
                            const std::vector<std::vector<Fault>>& cases) {
  std::printf(
      "\nThe directional alarm for losses (docs/monitor.md eqs. 9.15, 9.15b), each car's "
      "own reference:\n\n"
      "| fault | vehicles tested | directional alarms | pointing to the right part |\n"
      "|---|---|---|---|\n");
  for (const auto& [first, last] : FaultGroups(cases)) {
    int tested = 0, alarms = 0, located = 0;
    for (size_t k = first; k < last; ++k) {
      const Run& t = tests[k];
      if (!t.self_tested) continue;
      ++tested;
      alarms += t.self_monitor.directional_alarm;
      located += t.self_monitor.directional_alarm && !t.faults.empty() &&
                 t.self_monitor.points_to == ParameterName(t.faults[0]);
    }
    const bool healthy = cases[first].empty();
    std::printf("| %s | %d | %d | %s |\n",
                healthy ? "healthy (no alarm)" : FaultToString(cases[first][0]).c_str(),
                tested, alarms, healthy ? "-" : std::to_string(located).c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string vehicle_name = argc > 1 ? argv[1] : "reference_sedan";
  const std::string test_road = argc > 2 ? argv[2] : "white";
  const int baseline_count = argc > 3 ? std::atoi(argv[3]) : 200;
  const int per_fault = argc > 4 ? std::atoi(argv[4]) : 10;
  const int healthy_count = argc > 5 ? std::atoi(argv[5]) : 100;
  const std::string svg = argc > 6 ? argv[6] : "roc.svg";
  bool first_order = false;
  for (int k = 7; k < argc; ++k) {
    const std::string setting = argv[k];
    if (setting == "free-masses") masses = MassFit::kFree;
    if (setting == "known-masses") masses = MassFit::kKnown;
    if (setting == "ride-band") monitor_options = RideBandMonitorOptions();
    if (setting == "two-orders") {
      monitor_options = RideBandMonitorOptions();
      monitor_options.blocks = 100;
      monitor_options.covariance = CovarianceMethod::kBootstrap;
      monitor_orders = {6, 10};
    }
    if (setting == "first-order") first_order = true;
    const bool orders = setting.rfind("orders=", 0) == 0;
    if (orders) {
      monitor_orders.clear();
      for (std::string list = setting.substr(7); !list.empty();) {
        const size_t comma = list.find(',');
        monitor_orders.push_back(std::atoi(list.substr(0, comma).c_str()));
        list = comma == std::string::npos ? "" : list.substr(comma + 1);
      }
    }
    if (setting != "free-masses" && setting != "known-masses" && setting != "ride-band" &&
        setting != "two-orders" && setting != "first-order" && !orders) {
      std::fprintf(stderr, "unknown setting %s\n", setting.c_str());
      return 2;
    }
  }
  if (first_order) monitor_options.covariance = CovarianceMethod::kFirstOrder;
  if (monitor_orders.empty()) monitor_orders = {monitor_options.order};
  for (int order : monitor_orders) {
    order_options.push_back(monitor_options);
    order_options.back().order = order;
    order_options.back().false_alarm =
        JointFalseAlarm(kMonitorFalseAlarm, static_cast<int>(monitor_orders.size()));
  }
  const Vehicle nominal = ReadVehicle(vehicle_name);

  // The baseline fleet (seed 1, white road standing), without the monitor.
  const std::vector<Run> fleet = DetectAll(
      nominal, nullptr, 1, std::vector<std::vector<Fault>>(baseline_count), "white");
  std::vector<CalibrationRecord> records;
  for (size_t k = 0; k < fleet.size(); ++k) {
    if (fleet[k].fitted)
      records.push_back(RecordOf(fleet[k].calibration, fmt::format("{}", k)));
  }
  const Baseline baseline = BuildBaseline(records, BaselineOptions());
  // The monitor's reference: the baseline fleet's first car.
  const Recording reference_record = Simulate(nominal, 1, 1, {}, "white");
  const std::vector<MonitorReference> reference = ReferencesOf(reference_record);
  test_speed = test_road == "white" ? 0.0 : 15.0;
  for (const MonitorReference& r : reference) {
    change_models.push_back(
        MakeChangeModel(r, nominal, CornerLayout(nominal), test_speed));
    fleet_shifts.push_back(SpeedShift(r, nominal, CornerLayout(nominal), 0, test_speed));
  }

  std::vector<std::vector<Fault>> cases(healthy_count);
  for (Corner c : kAllCorners) {
    for (double loss : {0.25, 0.5, 0.8}) {
      for (int k = 0; k < per_fault; ++k) cases.push_back({{c, Part::kDamper, loss}});
    }
    for (int k = 0; k < per_fault; ++k) cases.push_back({{c, Part::kSpring, 0.2}});
  }
  const std::vector<Run> tests = DetectAll(nominal, &reference, 2, cases, test_road);

  std::printf(
      "Baseline of %s: %d of %d vehicles used, %zu left out; z threshold %.2f. Test "
      "vehicles on the road %s.\n\n",
      vehicle_name.c_str(), baseline.vehicles, baseline_count, baseline.excluded.size(),
      baseline.z_threshold, test_road.c_str());
  std::printf(
      "| fault | vehicles | calibrate: correct with the baseline | correct against "
      "nominal values | monitor, fleet reference: alarms | pointing to the right part "
      "| monitor, own reference: alarms | pointing to the right part |\n"
      "|---|---|---|---|---|---|---|---|\n");
  for (const auto& [first, last] : FaultGroups(cases)) {
    int with_baseline = 0, with_nominal = 0, alarms = 0, located = 0, self_alarms = 0,
        self_located = 0;
    for (size_t k = first; k < last; ++k) {
      const Run& t = tests[k];
      if (t.fitted) {
        with_baseline +=
            Correct(AssessHealthAgainstBaseline(t.calibration, baseline, HealthOptions()),
                    t.faults);
        with_nominal +=
            Correct(AssessHealth(t.calibration, nominal, HealthOptions()), t.faults);
      }
      // The test's alarms (eq. 9.5), located by the part that explains the residual
      // best, as the ROC locates them.
      if (t.tested && t.monitor.alarm) {
        ++alarms;
        located += !t.faults.empty() && BestLocation(t.monitor).parts.front().part ==
                                            ParameterName(t.faults[0]);
      }
      if (t.self_tested && t.self_monitor.alarm) {
        ++self_alarms;
        self_located +=
            !t.faults.empty() &&
            BestLocation(t.self_monitor).parts.front().part == ParameterName(t.faults[0]);
      }
    }
    const bool healthy = cases[first].empty();
    std::printf(
        "| %s | %zu | %d | %d | %d | %s | %d | %s |\n",
        healthy ? "healthy (no flag, no alarm)" : FaultToString(cases[first][0]).c_str(),
        last - first, with_baseline, with_nominal, alarms,
        healthy ? "-" : std::to_string(located).c_str(), self_alarms,
        healthy ? "-" : std::to_string(self_located).c_str());
  }
  PrintDirectionalAlarms(tests, cases);
  int untested = 0;
  for (const Run& t : tests) untested += !t.self_tested;
  std::printf(
      "\nVehicles without an own-reference test (its record could not be %s): %d\n",
      test_speed > 0 ? "analysed or calibrated" : "analysed", untested);
  const std::vector<RocPoint> baseline_roc = BaselineRoc(tests, baseline);
  const std::vector<RocPoint> monitor_roc = MonitorRoc(tests, false);
  const std::vector<RocPoint> own_roc = MonitorRoc(tests, true);
  PrintRoc("ROC of calibrate + baseline (25 % damper losses against healthy vehicles)",
           "z threshold", baseline_roc);
  std::string monitor = monitor_options.band_high_hz > MonitorOptions().band_high_hz
                            ? "monitor + sensitivity, ride band"
                            : "monitor + sensitivity";
  if (monitor_orders.size() > 1) {
    monitor += ", orders";
    const size_t last = monitor_orders.size() - 1;
    for (size_t t = 0; t <= last; ++t)
      monitor += fmt::format("{}{}",
                             t == 0      ? " "
                             : t == last ? " and "
                                         : ", ",
                             monitor_orders[t]);
  }
  PrintRoc(fmt::format("ROC of {}, fleet reference (25 % damper losses against healthy "
                       "vehicles)",
                       monitor),
           "false-alarm rate asked", monitor_roc);
  PrintRoc(fmt::format("ROC of {}, each car's own reference (25 % damper losses "
                       "against healthy vehicles)",
                       monitor),
           "false-alarm rate asked", own_roc);
  WriteSvg(svg,
           fmt::format("{}, test road {}: 25 % damper losses", vehicle_name, test_road),
           baseline_roc, monitor_roc, own_roc);
  std::printf("\nwrote %s\n", svg.c_str());
  return 0;
}
