// suspcal calibrate: each corner's spring and damper from a recording, and fault flags.
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <optional>

#include "apps/commands.h"
#include "suspcal/calibration/calibration.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/error.h"
#include "suspcal/health/baseline.h"
#include "suspcal/health/health.h"
#include "suspcal/identification/identification.h"
#include "suspcal/recording/recording.h"

namespace suspcal::apps {
namespace {

struct CalibrateArgs {
  std::string recording;
  std::string vehicle;
  std::string layout;
  std::string method = "data";
  std::string fit = "spectral";
  std::string band = "0.5:20";
  IdentificationOptions identification = CalibrationIdentificationOptions();
  double speed = 0;
  CalibrationOptions calibration;
  SpectralCalibrationOptions spectral;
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

// The record's cross-spectrum, streamed from the file in the channels' order of
// `channels`.
CrossSpectrum FileSpectrum(const CalibrateArgs& args,
                           const std::vector<std::string>& channels) {
  RecordingOptions reading = args.identification.recording;
  reading.channels = channels;
  const RecordingInfo info = ScanRecording(args.recording, reading);
  CrossSpectrumEstimator estimator = SpectrumEstimatorFor(
      static_cast<int>(info.channels.size()), info.sample_rate, args.spectral);
  StreamRecording(
      info, kStreamChunkSamples,
      [&](const Eigen::Ref<const Eigen::MatrixXd>& chunk) { estimator.Consume(chunk); });
  if (estimator.segments() < 2) {
    ThrowBadInput(fmt::format(
        "{}: {} samples are too few for the spectral fit, which needs two "
        "half-overlapping segments of {} s; use a longer recording, a shorter "
        "--segment or --fit modal",
        args.recording, info.samples, args.spectral.segment_duration));
  }
  return estimator.Result();
}

// The modal fit refined by the record's spectrum (or the spectral fit alone when the
// modal fit cannot be made).
CalibrationSummary SpectralFit(const CalibrateArgs& args, const Vehicle& vehicle,
                               const SensorLayout& layout,
                               const IdentificationResult& identified) {
  RoadOptions road;  // how the wheels are driven: independently standing
  road.speed = args.speed;
  if (road.speed == 0 && args.identification.input_delay_s > 0) {
    road.speed = vehicle.wheelbase() / args.identification.input_delay_s;
  }
  std::string note;
  CalibrationSummary summary = CalibrateModalThenSpectral(
      vehicle, LayoutInChannelOrder(layout, identified.recording), identified.modes,
      FileSpectrum(args, identified.recording.channels), road, args.calibration,
      args.spectral, &note);
  if (!note.empty()) std::cout << note << "\n";
  return summary;
}

void Run(CalibrateArgs& args) {
  if (!ParseSsiMethod(args.method, &args.identification.ssi.method)) {
    ThrowBadInput(fmt::format("--method must be cov or data, got '{}'", args.method));
  }
  if (args.fit != "spectral" && args.fit != "modal") {
    ThrowBadInput(fmt::format("--fit must be spectral or modal, got '{}'", args.fit));
  }
  ParseBand(args.band, &args.identification);
  args.spectral.band_low_hz = args.identification.band_low_hz;
  args.spectral.band_high_hz = args.identification.band_high_hz;
  args.spectral.lower_factor = args.calibration.lower_factor;
  args.spectral.upper_factor = args.calibration.upper_factor;
  std::string error;
  if (!args.calibration.IsValid(&error)) ThrowBadInput(error);
  if (!args.spectral.IsValid(&error)) ThrowBadInput(error);
  if (args.fit == "modal" && args.spectral.masses == MassFit::kFree) {
    ThrowBadInput("--free-masses needs --fit spectral");
  }
  if (args.fit == "spectral" &&
      (args.calibration.free_tyre_stiffness || args.calibration.free_inertias)) {
    ThrowBadInput(
        "--free-tyres and --free-inertias need --fit modal: the spectral fit frees the "
        "springs and dampers only");
  }
  if (!args.health.IsValid(&error)) ThrowBadInput(error);
  const Vehicle vehicle = LoadVehicle(args.vehicle);
  // Read the baseline before the long work so that a bad file fails at once.
  std::optional<Baseline> baseline;
  if (!args.baseline.empty()) {
    baseline = LoadBaseline(args.baseline);
    if (baseline->vehicle != vehicle.name) {
      ThrowBadInput(fmt::format("{} is a baseline of {}, not of {}", args.baseline,
                                baseline->vehicle, vehicle.name));
    }
  }
  ApplySpeed(args.speed, &vehicle, &args.identification);
  if (args.calibration.identified_shape_std) {
    args.identification.ssi.shape_jackknife_groups = SsiOptions().shape_jackknife_groups;
  }
  const SensorLayout layout = LayoutOrCorners(args.layout, vehicle);
  args.identification.recording.channels = layout.names();
  IdentificationResult identified =
      IdentifyRecording(args.recording, args.identification);
  // Calibrate pairs the modes itself; the labels here are for the printed table only.
  if (args.report) {
    LabelModes(vehicle, layout, &identified);
    std::cout << identified.Report() << "\n";
  }
  const CalibrationSummary calibration =
      args.fit == "spectral"
          ? SpectralFit(args, vehicle, layout, identified)
          : Calibrate(vehicle, LayoutInChannelOrder(layout, identified.recording),
                      identified.modes, args.calibration);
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
  std::cout << (health.AnyFlagged() ? "Fault flags raised (see the table above).\n"
                                    : "No fault flagged.\n");
  if (!args.output.empty()) {
    WriteCalibrationJson(args.output, args.recording, calibration, health);
    std::cout << "wrote " << args.output << "\n";
  }
  if (!args.fitted_vehicle.empty()) {
    SaveVehicle(args.fitted_vehicle, calibration.fitted);
    std::cout << "wrote " << args.fitted_vehicle << "\n";
  }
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
  CalibrationOptions& c = args->calibration;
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
                  "sensor layout JSON naming the channels and their body positions (m); "
                  "default: channels FL, FR, RL, RR above the wheels");
  cmd->add_option("--fs", args->identification.recording.sample_rate,
                  "sampling rate, Hz, for a recording without a time column");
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
  cmd->add_option("--segment", args->spectral.segment_duration,
                  "Welch segment of the spectral fit, s")
      ->capture_default_str();
  AddMassFitOptions(cmd, &args->spectral.masses);
  cmd->add_flag("!--anti-aliased", args->spectral.aliasing,
                "the record was low-pass filtered before sampling (a data logger's "
                "anti-alias filter): the spectral fit does not model content folded "
                "from above the Nyquist frequency, as it does by default for records "
                "sampled at instants, like the simulator's");
  AddInputDelayOptions(cmd, &args->speed, &args->identification);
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
  cmd->add_option("--seed", c.seed, "seed of the global search")->capture_default_str();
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
