// suspcal identify: the modes of a recording by output-only SSI.
#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <map>
#include <memory>
#include <optional>

#include "apps/commands.h"
#include "suspcal/calibration/calibrate_recording.h"
#include "suspcal/error.h"
#include "suspcal/identification/identification.h"
#include "suspcal/identification/identification_io.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal::apps {
namespace {

struct IdentifyArgs {
  std::string recording;
  std::string vehicle;
  std::string layout;
  std::string method = "cov";
  std::string band = "0.5:20";
  std::string hop_band;  // "" = the default hop band
  IdentificationOptions options;
  std::optional<double> speed_m_s;
  std::string output;
  std::string stabilization;
};

void Run(IdentifyArgs& args) {
  CheckFiles({args.recording, args.vehicle, args.layout},
             {{"-o", args.output}, {"--stabilization", args.stabilization}});
  IdentificationOptions& options = args.options;
  if (!ParseSsiMethod(args.method, &options.ssi.method)) {
    ThrowBadInput(fmt::format("--method must be cov or data, got '{}'", args.method));
  }
  ParseBand(args.band, &options);
  if (!args.hop_band.empty()) {
    ParseRange(args.hop_band, "--hop-band", &options.hop_refinement.band_low_hz,
               &options.hop_refinement.band_high_hz);
    options.wheel_hop_band_high_hz = options.hop_refinement.band_high_hz;
  }
  SensorLayout layout;
  if (!args.layout.empty()) {
    layout = ReadLayout(args.layout);
    options.recording.channels = ChannelSpecs(layout);
  }
  // Load the vehicle before the long work so that a bad file fails at once.
  Vehicle vehicle;
  if (!args.vehicle.empty()) {
    vehicle = ReadVehicle(args.vehicle);
    if (args.layout.empty()) layout = CornerLayout(vehicle);
  }
  if (args.speed_m_s) {
    ApplySpeed(*args.speed_m_s, args.vehicle.empty() ? nullptr : &vehicle, &options);
  }
  // Without --input-delay, a speed column gives the speed or is checked against it;
  // without either, the delay is searched for in the record.
  std::optional<RoadDelay> searched;
  if (!args.vehicle.empty() && (args.speed_m_s || options.input_delay_s == 0)) {
    RecordingOptions reading = options.recording;
    reading.channels = ChannelSpecs(layout);
    const RecordingInfo scanned = ScanRecording(args.recording, reading);
    SpectralCalibrationOptions spectral;
    spectral.band_low_hz = options.band_low_hz;
    spectral.band_high_hz = options.band_high_hz;
    const RecordRoad road = FindRecordRoad(scanned, reading, vehicle, layout,
                                           args.speed_m_s, spectral, RoadDelayOptions());
    searched = road.search;
    if (searched) {
      std::cout << "No speed given: " << searched->Report(vehicle.wheelbase()) << "\n";
    }
    options.input_delay_s = 0;
    ApplySpeed(road.speed_m_s, &vehicle, &options);
  }
  if (!args.vehicle.empty())
    options.model = IdentificationOptions::Model{vehicle, layout};
  IdentificationResult result = IdentifyRecording(args.recording, options);
  if (searched && searched->found) result.input_delay_std_s = searched->std_s;
  if (!args.vehicle.empty()) LabelModes(vehicle, layout, &result);
  std::cout << result.recording.Report() << result.Report();
  if (!args.output.empty()) {
    WriteIdentification(args.output, result);
    std::cout << "wrote " << args.output << "\n";
  }
  if (!args.stabilization.empty()) {
    WriteStabilization(args.stabilization, result);
    std::cout << "wrote " << args.stabilization << "\n";
  }
}

}  // namespace

void AddInputDelayOptions(CLI::App* cmd, std::optional<double>* speed,
                          IdentificationOptions* options) {
  CLI::Option* by_speed = cmd->add_option(
      "--speed", *speed,
      "vehicle speed on the road, m/s: the rear wheels' input follows the front ones' "
      "by wheelbase / speed, and the SSI skips the lags that delay affects (needs the "
      "vehicle); 0 = standing; default: the recording's speed column when it has one "
      "(a steady speed), else the delay found in the record with the vehicle's model "
      "(standing when none is found)");
  cmd->add_option("--input-delay", options->input_delay_s,
                  "the same delay given directly, s; 0 = standing or independent wheel "
                  "inputs")
      ->excludes(by_speed);
}

void ApplySpeed(double speed, const Vehicle* vehicle, IdentificationOptions* options) {
  if (!(speed >= 0 && std::isfinite(speed)))
    ThrowBadInput(fmt::format("--speed must be a finite speed >= 0 m/s, got {}", speed));
  if (speed == 0) return;
  if (vehicle == nullptr) {
    ThrowBadInput("--speed needs --vehicle: its wheelbase gives the input delay");
  }
  options->input_delay_s = vehicle->wheelbase() / speed;
}

void ParsePair(const std::string& text, const std::string& flag, const std::string& form,
               double* first, double* second) {
  // The whole of each part as a number: "0.5x:20" is refused, not read as 0.5.
  auto whole_number = [](const std::string& part) {
    size_t used = 0;
    const double value = std::stod(part, &used);
    if (used != part.size()) throw std::invalid_argument(part);
    return value;
  };
  const auto colon = text.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument(text);
    *first = whole_number(text.substr(0, colon));
    *second = whole_number(text.substr(colon + 1));
  } catch (const std::exception&) {
    ThrowBadInput(fmt::format("{} must be {}, got '{}'", flag, form, text));
  }
}

const std::map<std::string, TimeUnit>& TimeUnitNames() {
  static const std::map<std::string, TimeUnit> names = {
      {"s", TimeUnit::kSeconds}, {"ms", TimeUnit::kMilliseconds},
      {"us", TimeUnit::kMicroseconds}};
  return names;
}

void AddRecordingOptions(CLI::App* cmd, RecordingOptions* options) {
  cmd->add_option("--fs", options->sample_rate_hz,
                  "sampling rate, Hz, for a recording without a time column");
  cmd->add_option("--units", options->units,
                  "unit of the acceleration channels that neither the layout nor the "
                  "header gives one: m/s2 (default), g or mg")
      ->check(CLI::IsMember({"m/s2", "m/s^2", "g", "mg"}));
  cmd->add_option("--time-unit", options->time_unit,
                  "unit of the time column: s, ms or us (default: the header's, as in "
                  "time_ms, else s)")
      ->transform(CLI::CheckedTransformer(TimeUnitNames()));
  cmd->add_option("--max-gap", options->max_gap_s,
                  "longest step of the time column that is bridged, s; a longer one "
                  "splits the record (default 2.5 sample steps)");
  cmd->add_flag("!--keep-transients", options->transients.enabled,
                "analyse the whole record: by default stretches far above the record's "
                "typical level (a pothole, a kerb, a door slam) are left out");
}

void ParseRange(const std::string& text, const std::string& flag, double* low,
                double* high) {
  ParsePair(text, flag, "LOW:HIGH in Hz, for example 0.5:20", low, high);
}

CLI::Validator SeedValidator() {
  return CLI::Validator(
      [](const std::string& text) -> std::string {
        std::uint64_t value = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
        if (text.empty() || ec != std::errc() || end != text.data() + text.size()) {
          return fmt::format("a seed is a whole number 0-18446744073709551615, got '{}'",
                             text.substr(0, 40));
        }
        return "";
      },
      "SEED");
}

void ParseBand(const std::string& text, IdentificationOptions* options) {
  ParseRange(text, "--band", &options->band_low_hz, &options->band_high_hz);
}

void AddIdentifyCommand(CLI::App& root) {
  auto args = std::make_shared<IdentifyArgs>();
  IdentificationOptions& o = args->options;
  CLI::App* cmd = root.add_subcommand(
      "identify",
      "Identify the modes of a recording by output-only stochastic subspace "
      "identification");
  cmd->add_option("recording", args->recording, "recording CSV (time,FL,FR,RL,RR; m/s^2)")
      ->required();
  cmd->add_option("--vehicle", args->vehicle,
                  "label the modes by pairing them with this vehicle model's modes: " +
                      VehicleOptionHelp());
  cmd->add_option("--layout", args->layout,
                  "sensor layout JSON naming each channel, its kind and place (body "
                  "accelerometers at x, y in m, gyros, wheel-hub accelerometers; "
                  "docs/model.md §8); default: channels FL, FR, RL, RR above the wheels");
  AddRecordingOptions(cmd, &o.recording);
  cmd->add_option("--method", args->method,
                  "cov (covariance-driven) or data (data-driven)")
      ->capture_default_str();
  cmd->add_option("--band", args->band, "analysis band LOW:HIGH, Hz")
      ->capture_default_str();
  cmd->add_option(
         "--split", o.split_hz,
         "analyse the band in two parts split here, Hz (body modes below, wheel hops "
         "above): faster, body modes biased by about 1 %; 0 = one band")
      ->capture_default_str();
  cmd->add_option(
         "--block-rows", o.block_rows,
         "block rows i of the Toeplitz matrix; 0 = per band max(fs/(2 f_low), 12)")
      ->capture_default_str();
  AddInputDelayOptions(cmd, &args->speed_m_s, &o);
  cmd->add_option("--decimate", o.decimation,
                  "decimation factor; 0 = per band the largest keeping fs >= 2.5 f_high")
      ->capture_default_str();
  cmd->add_option("--max-order", o.ssi.max_order,
                  "largest model order; 0 = min(120, (i - 1) x channels)")
      ->capture_default_str();
  cmd->add_option("--min-damping", o.ssi.min_damping,
                  "smallest damping ratio of a physical pole")
      ->capture_default_str();
  cmd->add_option("--max-damping", o.ssi.max_damping,
                  "largest damping ratio of a physical pole")
      ->capture_default_str();
  cmd->add_option("--uncertainty-blocks", o.uncertainty_blocks,
                  "data blocks for the uncertainty of f and zeta; 0 = none")
      ->capture_default_str();
  cmd->add_flag("--refine,!--no-refine", o.refine,
                "refine the modes below --refine-below by maximum likelihood on the "
                "record's cross-spectra (docs/identification.md 6b); on by default, "
                "takes seconds");
  cmd->add_option("--refine-below", o.refinement.band_high_hz,
                  "upper end of the refined band, Hz (cars' body modes)")
      ->capture_default_str();
  cmd->add_flag("--refine-hops,!--no-refine-hops", o.refine_hops,
                "with --refine, also refine the modes of --hop-band (the wheel hops) "
                "in a fit of their own; on by default, takes seconds");
  // A flag that sets one option of both refinements, the body band's and the hops'.
  auto both_refinements = [cmd, &o](const char* flag,
                                    bool ModalRefinementOptions::*option,
                                    const char* help) {
    cmd->add_flag_function(
        flag,
        [&o, option](std::int64_t) {
          o.refinement.*option = true;
          o.hop_refinement.*option = true;
        },
        help);
  };
  both_refinements(
      "--refine-projected", &ModalRefinementOptions::project_linear_unknowns,
      "solve the refinements' linear unknowns at every step (variable projection, "
      "docs/identification.md 6b): converges at speed where the default fit stops at "
      "its iteration limit, to a higher likelihood, but takes 1.3-3 times as long, "
      "and at speed its shapes and errors are worse");
  both_refinements(
      "--refine-two-tracks", &ModalRefinementOptions::two_track_inputs,
      "at speed, tie the refinements' delay terms to the inputs of two road tracks "
      "(docs/identification.md 6b, eq. 6.21): 2l + 8 unknowns a mode instead of 8l; "
      "needs --speed or --input-delay, not with --refine-projected");
  cmd->add_option_function<int>(
         "--refine-iterations",
         [&o](int n) {
           o.refinement.max_iterations = n;
           o.hop_refinement.max_iterations = n;
         },
         "Ceres iterations per reweighting of both refinements (default 50); more lets "
         "a fit at speed that stops at its limit go on towards convergence")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--hop-band", args->hop_band,
                  "the hop band's refined range LOW:HIGH, Hz, clipped to the band above "
                  "--refine-below (default 5:20); with wheel accelerometers up to its end "
                  "at most 0.3 fs, past the band (default 5:30)");
  cmd->add_flag("!--refine-all-channels", o.fit_by_sensor_kind,
                "fit every channel in both refinements, also on a standing record with "
                "wheel accelerometers beside other channels (by default the body band "
                "fits the others and the hop band the wheels', docs/identification.md "
                "6c)");
  cmd->add_option("-o,--output", args->output, "write the modes as JSON");
  cmd->add_option(
      "--stabilization", args->stabilization,
      "write every pole (band, order, f, zeta, MAC to previous, stable) as CSV");
  cmd->callback([args] { Run(*args); });
}

}  // namespace suspcal::apps
