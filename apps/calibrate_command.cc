// suspcal calibrate: each corner's spring and damper from a recording, and fault flags.
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <optional>

#include "apps/commands.h"
#include "suspcal/calibration/calibrate_recording.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/error.h"
#include "suspcal/health/baseline.h"
#include "suspcal/health/baseline_io.h"
#include "suspcal/health/health.h"
#include "suspcal/identification/identification.h"
#include "suspcal/recording/recording.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal::apps {
namespace {

struct CalibrateArgs {
  std::string recording;
  std::string vehicle;
  std::string layout;
  std::string method = "data";
  std::string fit = "spectral";
  std::string band = "0.5:20";
  RecordingCalibrationOptions options;
  HealthOptions health;
  std::string output;
  std::string fitted_vehicle;
  std::string baseline;
  bool report = false;
};

std::string CorrelationText(const CalibrationSummary& s) {
  std::string out = "Correlation of the estimates:\n";
  for (size_t i = 0; i < s.parameters.size(); ++i) {
    out += fmt::format("  {:<22}", s.parameters[i].name);
    for (size_t j = 0; j < s.parameters.size(); ++j) {
      out += fmt::format(" {:>5.2f}", s.correlation(i, j));
    }
    out += "\n";
  }
  return out;
}

void Run(CalibrateArgs& args) {
  CheckFiles({args.recording, args.vehicle, args.layout, args.baseline},
             {{"-o", args.output}, {"--write-vehicle", args.fitted_vehicle}});
  RecordingCalibrationOptions& options = args.options;
  if (!ParseSsiMethod(args.method, &options.identification.ssi.method)) {
    ThrowBadInput(fmt::format("--method must be cov or data, got '{}'", args.method));
  }
  if (!ParseCalibrationFit(args.fit, &options.fit)) {
    ThrowBadInput(fmt::format("--fit must be spectral or modal, got '{}'", args.fit));
  }
  ParseBand(args.band, &options.identification);
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput(error);
  if (!args.health.IsValid(&error)) ThrowBadInput(error);
  const Vehicle vehicle = ReadVehicle(args.vehicle);
  // Read the baseline before the long work so that a bad file fails at once.
  std::optional<Baseline> baseline;
  if (!args.baseline.empty()) {
    baseline = ReadBaseline(args.baseline);
    if (baseline->vehicle != vehicle.name) {
      ThrowBadInput(fmt::format("{} is a baseline of {}, not of {}", args.baseline,
                                baseline->vehicle, vehicle.name));
    }
  }
  const SensorLayout layout = LayoutOrCorners(args.layout, vehicle);
  RecordingCalibration result =
      CalibrateRecording(args.recording, vehicle, layout, options);
  // Calibrate pairs the modes itself; the labels here are for the printed table only.
  if (args.report) {
    LabelModes(vehicle, layout, &result.identified);
    std::cout << result.identified.Report() << "\n";
  }
  if (!result.note.empty()) std::cout << result.note << "\n";
  std::cout << result.identified.recording.Report();
  if (!result.summary.speeds.empty()) {
    std::cout << fmt::format("Fitted at each of its {} speeds with its own delay, the "
                             "values combined.\n",
                             result.summary.speeds.size());
  } else if (result.identified.recording.speed.present() && !options.speed_m_s) {
    std::cout << fmt::format("Fitted at {:.3g} m/s, the speed column's.\n",
                             result.speed_m_s);
  }
  if (result.road_delay) {
    std::cout << "No speed given: " << result.road_delay->Report(vehicle.wheelbase())
              << "\n";
  }
  const CalibrationSummary& calibration = result.summary;
  const HealthAssessment health =
      baseline ? AssessHealthAgainstBaseline(calibration, *baseline, args.health)
               : AssessHealth(calibration, vehicle, args.health);
  std::cout << fmt::format(
      "Calibration of {} from {}; changes against {}\n", vehicle.name, args.recording,
      baseline ? fmt::format("the fleet baseline {} ({} vehicles, "
                             "threshold z = {:.2f})",
                             args.baseline, baseline->vehicles, baseline->z_threshold)
               : std::string("the vehicle file's nominal values"));
  std::cout << health.Report(calibration) << "\n" << calibration.Report();
  if (args.report) std::cout << "\n" << CorrelationText(calibration);
  std::cout << health.VerdictReport();
  if (!args.output.empty()) {
    WriteCalibration(args.output, args.recording, calibration, health,
                     &result.identified.recording,
                     result.road_delay ? &*result.road_delay : nullptr);
    std::cout << "wrote " << args.output << "\n";
  }
  if (!args.fitted_vehicle.empty()) {
    WriteVehicle(args.fitted_vehicle, calibration.fitted);
    std::cout << "wrote " << args.fitted_vehicle << "\n";
  }
  if (health.verdict == Verdict::kNoVerdict) SetExitStatus(kNoVerdictStatus);
}

}  // namespace

void AddMassFitOptions(CLI::App* cmd, MassFit* masses) {
  CLI::Option* free = cmd->add_flag_callback(
      "--free-masses", [masses] { *masses = MassFit::kFree; },
      "the spectral fit also fits the masses (body mass, pitch and roll inertia, "
      "unsprung masses) standing too; by default they are fitted at speed only, where "
      "a load a few percent off would bias the dampers");
  cmd->add_flag_callback(
         "--known-masses", [masses] { *masses = MassFit::kKnown; },
         "the spectral fit takes the vehicle file's masses as exact, at speed too")
      ->excludes(free);
}

void AddCalibrateCommand(CLI::App& root) {
  auto args = std::make_shared<CalibrateArgs>();
  CalibrationOptions& c = args->options.calibration;
  CLI::App* cmd = root.add_subcommand(
      "calibrate",
      "Estimate each corner's spring stiffness and damper coefficient from a recording "
      "of the body accelerations, and flag worn parts");
  cmd->add_option("recording", args->recording, "recording CSV (time,FL,FR,RL,RR; m/s^2)")
      ->required();
  cmd->add_option("--vehicle", args->vehicle,
                  "the vehicle's masses, geometry, tyres and nominal suspension: " +
                      VehicleOptionHelp())
      ->required();
  cmd->add_option("--layout", args->layout,
                  "sensor layout JSON naming each channel, its kind and place (body "
                  "accelerometers at x, y in m, gyros, wheel-hub accelerometers; "
                  "docs/model.md §8); default: channels FL, FR, RL, RR above the wheels");
  AddRecordingOptions(cmd, &args->options.identification.recording);
  cmd->add_option("--method", args->method,
                  "SSI method: data (data-driven) or cov (covariance-driven)")
      ->capture_default_str();
  cmd->add_option("--band", args->band, "analysis band LOW:HIGH, Hz")
      ->capture_default_str();
  cmd->add_option("--fit", args->fit,
                  "spectral: the modal fit refined by the record's cross-spectra "
                  "(Whittle likelihood, docs/spectral_fit.md §2); modal: the fit to the "
                  "identified modes alone")
      ->capture_default_str();
  cmd->add_option("--segment", args->options.spectral.segment_s,
                  "Welch segment of the spectral fit, s")
      ->capture_default_str();
  AddMassFitOptions(cmd, &args->options.spectral.masses);
  cmd->add_flag("!--anti-aliased", args->options.spectral.aliasing,
                "the record was low-pass filtered before sampling (a data logger's "
                "anti-alias filter): the spectral fit does not model content folded "
                "from above the Nyquist frequency, as it does by default for records "
                "sampled at instants, like the simulator's");
  AddInputDelayOptions(cmd, &args->options.speed_m_s, &args->options.identification);
  cmd->add_flag("--free-tyres", c.free_tyre_stiffness,
                "also fit the tyre stiffness of each axle");
  cmd->add_flag("--free-inertias", c.free_inertias,
                "also fit the pitch and roll inertias");
  cmd->add_option("--lower", c.lower_factor,
                  "lower bound, as a factor of each nominal value")
      ->capture_default_str();
  cmd->add_option("--upper", c.upper_factor,
                  "upper bound, as a factor of each nominal value")
      ->capture_default_str();
  cmd->add_option("--shape-std", c.shape_std,
                  "uncertainty of one component of a unit-norm identified mode shape")
      ->capture_default_str();
  cmd->add_option(
         "--shape-std-from-data", c.shape_std_scale,
         "weight each mode's shape by its own sigma from the identification's "
         "jackknife times this factor (0.6 measured best) instead of --shape-std")
      ->each([calibration = &c](const std::string&) {
        calibration->identified_shape_std = true;
      });
  cmd->add_option(
         "--global-runs", c.global_runs,
         "global search runs (NLopt CRS2) before the local fit; 0 = nominal start")
      ->capture_default_str();
  cmd->add_option("--seed", c.seed, "seed of the global search")
      ->check(SeedValidator())->capture_default_str();
  cmd->add_option("--significance", args->health.significance,
                  "flag a part when its loss exceeds this many standard deviations")
      ->capture_default_str();
  cmd->add_option("--min-loss", args->health.min_loss, "and exceeds this relative loss")
      ->capture_default_str();
  cmd->add_option(
      "--baseline", args->baseline,
      "compare with this fleet baseline (suspcal baseline/fleet) instead of the "
      "nominal values: change against its medians, flags at its thresholds");
  cmd->add_option("-o,--output", args->output, "write the calibration as JSON");
  cmd->add_option(
      "--write-vehicle", args->fitted_vehicle,
      "write the vehicle file with the fitted values (for monitor --vehicle)");
  cmd->add_flag("--report", args->report,
                "also print the identified modes and the correlation of the estimates");
  cmd->callback([args] { Run(*args); });
}

}  // namespace suspcal::apps
