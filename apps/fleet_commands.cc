// suspcal baseline, suspcal fleet and suspcal joint: thresholds and joint estimates
// from a fleet of vehicles of one model.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "apps/commands.h"
#include "suspcal/error.h"
#include "suspcal/fleet/fleet.h"
#include "suspcal/fleet/fleet_io.h"
#include "suspcal/fleet/joint_calibration.h"
#include "suspcal/health/baseline.h"
#include "suspcal/health/baseline_io.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal::apps {
namespace {

struct BaselineArgs {
  std::vector<std::string> calibrations;
  BaselineOptions options;
  std::string output;
};

void RunBaseline(const BaselineArgs& args) {
  CheckFiles(args.calibrations, {{"-o", args.output}});
  std::vector<CalibrationRecord> records;
  for (const std::string& path : args.calibrations)
    records.push_back(ReadCalibration(path));
  const Baseline baseline = BuildBaseline(records, args.options);
  std::cout << baseline.Report();
  WriteBaseline(args.output, baseline);
  std::cout << "wrote " << args.output << "\n";
}

struct JointArgs {
  std::string vehicle;
  std::vector<std::string> calibrations;
  bool schur = false;
  std::string output;
};

// vehicle_0001.calibration.json -> vehicle_0001; car7.json -> car7.
std::string Stem(const std::string& path) {
  std::string name = std::filesystem::path(path).filename().string();
  for (const std::string suffix : {".calibration.json", ".json"}) {
    if (name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      return name.substr(0, name.size() - suffix.size());
    }
  }
  return name;
}

void RunJoint(const JointArgs& args) {
  const Vehicle vehicle = ReadVehicle(args.vehicle);
  std::vector<CalibrationRecord> records;
  std::vector<std::string> names, paths;
  for (const std::string& path : args.calibrations) {
    CalibrationRecord record = ReadCalibration(path);
    if (record.verdict == "no_verdict") {
      std::cout << "left out " << path << ": its calibration reached no verdict\n";
      continue;
    }
    records.push_back(std::move(record));
    paths.push_back(path);
    names.push_back(Stem(path));
    for (size_t k = 0; k + 1 < names.size(); ++k) {
      if (names[k] == names.back()) {
        throw Error(ErrorKind::kBadInput,
                    fmt::format("{} and {} would both write {}.joint.json",
                                paths[k], path, names.back()));
      }
    }
  }
  JointCalibrationOptions options;
  if (args.schur) options.linear_solver = JointLinearSolver::kSparseSchur;
  const JointCalibrationSummary summary =
      CalibrateJointly(vehicle, records, CalibrationOptions(), options);
  std::cout << summary.Report();
  WriteJointFit(args.output, names, vehicle, summary);
  std::cout << "wrote " << names.size() << " NAME.joint.json and joint.json to "
            << args.output << "\n";
}

struct FleetArgs {
  std::string vehicle;
  std::string spread;
  std::string road = "white";
  FleetOptions options;
  std::string output;
};

// A one-line progress bar on a terminal (no Debian package offers one for C++); nothing
// when stderr is not a terminal.
class ProgressBar {
 public:
  ProgressBar() : enabled_(isatty(fileno(stderr)) != 0), start_(Clock::now()) {}
  void Show(int done, int total) const {
    if (!enabled_) return;
    constexpr int kWidth = 40;
    const int filled = kWidth * done / total;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    std::cerr << fmt::format("\r[{}{}] {}/{} vehicles, {:.0f} s",
                             std::string(filled, '#'), std::string(kWidth - filled, ' '),
                             done, total, elapsed)
              << (done == total ? "\n" : "") << std::flush;
  }

 private:
  using Clock = std::chrono::steady_clock;
  bool enabled_;
  Clock::time_point start_;
};

void RunFleet(FleetArgs& args) {
  const Vehicle vehicle = ReadVehicle(args.vehicle);
  if (!args.spread.empty()) args.options.spread = ReadSpread(args.spread);
  args.options.simulation.road = ParseRoad(args.road, std::nullopt);
  const ProgressBar bar;
  const FleetSummary summary =
      GenerateFleet(vehicle, args.options, args.output,
                    [&bar](int done, int total) { bar.Show(done, total); });
  std::cout << summary.Report();
}

}  // namespace

void AddBaselineCommand(CLI::App& root) {
  auto args = std::make_shared<BaselineArgs>();
  CLI::App* cmd = root.add_subcommand("baseline",
                                      "Build a fleet baseline (robust per-part "
                                      "statistics and thresholds) from calibrations "
                                      "of healthy vehicles of one model");
  cmd->add_option("calibrations", args->calibrations,
                  "calibration JSON files (calibrate -o)")
      ->required();
  cmd->add_option("--false-alarm", args->options.false_alarm,
                  "probability that a healthy vehicle gets at least one flag")
      ->capture_default_str();
  cmd->add_flag("!--normal-threshold", args->options.fleet_quantile,
                "set the z threshold from the normal distribution (Šidák over the 8 "
                "parts) instead of the fleet's own quantile of its largest loss z");
  cmd->add_option(
         "--outlier-z", args->options.outlier_z,
         "leave out a vehicle with a part this many robust sigmas from the median")
      ->capture_default_str();
  cmd->add_option("-o,--output", args->output, "baseline JSON to write")->required();
  cmd->callback([args] { RunBaseline(*args); });
}

void AddFleetCommand(CLI::App& root) {
  auto args = std::make_shared<FleetArgs>();
  FleetOptions& o = args->options;
  CLI::App* cmd = root.add_subcommand("fleet",
                                      "Simulate and calibrate a fleet of one vehicle "
                                      "model with manufacturing spread, on all "
                                      "cores, and build its baseline");
  cmd->add_option("--vehicle", args->vehicle, VehicleOptionHelp())->required();
  cmd->add_option("--count", o.count, "number of vehicles")->capture_default_str();
  cmd->add_option("--spread", args->spread,
                  "spread JSON {\"spring\": 0.05, \"damper\": 0.10, \"mass\": 0.03, "
                  "\"distribution\": \"uniform\"|\"normal\"} (these are the defaults)");
  cmd->add_option("--duration", o.simulation.duration_s,
                  "recording length per vehicle, s")
      ->capture_default_str();
  cmd->add_option("--road", args->road, "white or iso8608:A..H (15 m/s)")
      ->capture_default_str();
  cmd->add_option("--noise-snr", o.simulation.noise_snr_db,
                  "white sensor noise at this signal-to-noise ratio, dB (default: none)");
  cmd->add_option("--seed", o.seed, "seed of the spread, faults and roads")
      ->check(SeedValidator())
      ->capture_default_str();
  cmd->add_option("--faulty", o.faulty_fraction,
                  "fraction of vehicles given a random fault (the baseline should leave "
                  "them out)")
      ->capture_default_str();
  cmd->add_option("--false-alarm", o.baseline.false_alarm,
                  "baseline false-alarm rate per vehicle")
      ->capture_default_str();
  cmd->add_flag("!--normal-threshold", o.baseline.fleet_quantile,
                "set the baseline's z threshold from the normal distribution instead of "
                "the fleet's own quantile");
  cmd->add_flag("!--modal-only", o.spectral,
                "calibrate each vehicle by the modal fit alone, without the spectral "
                "refinement of calibrate's default --fit spectral");
  AddMassFitOptions(cmd, &o.spectral_fit.masses);
  cmd->add_flag("--joint", o.joint,
                "also fit all vehicles jointly, tied to fleet means by a random-effects "
                "term (vehicle_NNNN.joint.json and joint.json)");
  cmd->add_option("-o,--output", args->output,
                  "folder for vehicle_NNNN.{truth,calibration}.json and baseline.json; "
                  "vehicles already calibrated there are kept")
      ->required();
  cmd->callback([args] { RunFleet(*args); });
}

void AddJointCommand(CLI::App& root) {
  auto args = std::make_shared<JointArgs>();
  CLI::App* cmd = root.add_subcommand(
      "joint",
      "Fit the calibrations of many vehicles of one model jointly: each vehicle's "
      "springs and dampers tied to fleet means by a random-effects term whose spread "
      "is estimated too");
  cmd->add_option("--vehicle", args->vehicle, VehicleOptionHelp())->required();
  cmd->add_option("calibrations", args->calibrations,
                  "calibration JSON files (calibrate -o), at least 3")
      ->required();
  cmd->add_flag("--schur", args->schur,
                "solve with the Schur complement of the fleet means (SPARSE_SCHUR) "
                "instead of the sparse Cholesky of the whole normal matrix");
  cmd->add_option("-o,--output", args->output,
                  "folder for NAME.joint.json per input (NAME: the input's name without "
                  ".calibration.json) and joint.json")
      ->required();
  cmd->callback([args] { RunJoint(*args); });
}

}  // namespace suspcal::apps
