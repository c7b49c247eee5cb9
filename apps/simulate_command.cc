// suspcal simulate: a ground-truth recording of the vehicle on a road, with faults.
#include <fmt/format.h>

#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <optional>

#include "apps/commands.h"
#include "problems/problem_instance.h"
#include "suspcal/error.h"
#include "suspcal/recording/recording.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/simulation/simulation.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal::apps {
namespace {

struct SimulateArgs {
  std::string vehicle = "reference";
  std::string layout;
  SimulationOptions options;
  std::string road = "white";
  std::optional<double> speed_m_s;
  std::vector<std::string> faults;
  std::string output;
  std::string truth;
  std::string problem;
  std::string damper_asymmetry, damper_knee, bump_stop;
  std::string gaps;
  std::string speed_profile, speed_ramp;
};

// --speed-profile FILE or --speed-ramp FROM:TO on an iso8608 road; its mean speed is
// the road's speed.
void ApplySpeedProfile(const SimulateArgs& args, SimulationOptions* options) {
  if (args.speed_profile.empty() && args.speed_ramp.empty()) return;
  if (options->road.type != RoadType::kIso8608) {
    ThrowBadInput("--speed-profile and --speed-ramp need --road iso8608:CLASS");
  }
  if (!args.speed_profile.empty()) {
    options->road.speed_profile = ReadSpeedProfile(args.speed_profile);
  } else {
    double from = 0, to = 0;
    ParsePair(args.speed_ramp, "--speed-ramp", "FROM:TO in m/s", &from, &to);
    options->road.speed_profile = SpeedRamp(from, to, options->duration_s);
  }
  std::string error;
  if (!options->road.speed_profile.IsValid(&error)) ThrowBadInput(error);
  options->road.speed_m_s = options->road.speed_profile.Mean(options->duration_s);
  if (!(options->road.speed_m_s > 0)) {
    ThrowBadInput("the speed profile's mean speed over the record must be > 0 m/s");
  }
}

// The model's modes of the nominal and of the simulated (faulty) vehicle side by side.
void PrintTrueModes(const Vehicle& nominal, const Vehicle& simulated,
                    const SensorLayout& layout) {
  const std::vector<Mode> before = ComputeModes(nominal, layout);
  const std::vector<Mode> after = ComputeModes(simulated, layout);
  std::cout << fmt::format(
      "True modes          nominal          simulated\n"
      "  {:<8} {:>8} {:>7}   {:>8} {:>7}\n",
      "mode", "f [Hz]", "zeta", "f [Hz]", "zeta");
  for (int k = 0; k < kNumModes; ++k) {
    std::cout << fmt::format("  {:<8} {:>8.3f} {:>7.3f}   {:>8.3f} {:>7.3f}\n",
                             ModeLabelName(after[k].label), before[k].frequency_hz,
                             before[k].damping_ratio, after[k].frequency_hz,
                             after[k].damping_ratio);
  }
}

void Run(SimulateArgs& args) {
  CheckFiles({args.vehicle, args.layout, args.speed_profile},
             {{"-o", args.output}, {"--truth", args.truth}});
  SimulationOptions& options = args.options;
  Vehicle vehicle;
  if (!args.problem.empty()) {
    const problems::ProblemInstance problem = problems::ReadProblemInstance(args.problem);
    vehicle = problem.nominal;
    options = problem.simulation;
  } else {
    vehicle = ReadVehicle(args.vehicle);
    const double psd = options.road.white_velocity_psd;  // --road-psd
    options.road = ParseRoad(args.road, args.speed_m_s);
    options.road.white_velocity_psd = psd;
    ApplySpeedProfile(args, &options);
    for (const std::string& text : args.faults)
      options.faults.push_back(ParseFault(text));
  }
  SuspensionNonlinearity& shape = options.nonlinearity;
  if (!args.damper_asymmetry.empty()) {
    ParsePair(args.damper_asymmetry, "--damper-asymmetry", "BOUND:REBOUND",
              &shape.bound_factor, &shape.rebound_factor);
  }
  if (!args.damper_knee.empty()) {
    ParsePair(args.damper_knee, "--damper-knee", "VELOCITY:SLOPE",
              &shape.knee_velocity_m_s, &shape.knee_slope);
  }
  if (!args.bump_stop.empty()) {
    ParsePair(args.bump_stop, "--bump-stop", "CLEARANCE:FACTOR", &shape.bump_clearance_m,
              &shape.bump_stop_factor);
  }
  if (!args.gaps.empty()) {
    double count = 0;
    ParsePair(args.gaps, "--gaps", "COUNT:SECONDS", &count, &options.logger.gap_s);
    if (count != std::floor(count) || count < 0 || count > 1000) {
      ThrowBadInput(fmt::format("--gaps COUNT must be a whole number in [0, 1000], got {}",
                                args.gaps));
    }
    options.logger.gaps = static_cast<int>(count);
  }
  const SensorLayout layout = LayoutOrCorners(args.layout, vehicle);
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput(error);
  const SimulationSummary summary =
      SimulateToFile(vehicle, layout, options, args.output, args.truth);
  std::cout << fmt::format("Simulated {} on {} road for {:g} s at {:g} Hz", vehicle.name,
                           DescribeRoad(options.road), options.duration_s,
                           options.sample_rate_hz);
  for (const Fault& fault : options.faults)
    std::cout << ", fault " << FaultToString(fault);
  std::cout << "\n" << summary.Report(layout);
  PrintTrueModes(vehicle, ApplyFaults(vehicle, options.faults), layout);
  std::cout << "wrote " << args.output << (args.truth.empty() ? "" : " and " + args.truth)
            << "\n";
}

std::string ProblemNames() {
  std::string names;
  for (const std::string& name : problems::ProblemInstanceNames()) {
    names += (names.empty() ? "" : ", ") + name;
  }
  return names;
}

}  // namespace

void AddSimulateCommand(CLI::App& root) {
  auto args = std::make_shared<SimulateArgs>();
  SimulationOptions& o = args->options;
  CLI::App* cmd = root.add_subcommand(
      "simulate", "Simulate body accelerations of the vehicle on a road, with faults");
  CLI::Option* problem = cmd->add_option("--problem", args->problem,
                                         "simulate a named calibration problem instance "
                                         "(vehicle, road, length, rate, noise, "
                                         "faults and seed from problems/instances): " +
                                             ProblemNames());
  cmd->add_option("--vehicle", args->vehicle, VehicleOptionHelp())
      ->capture_default_str()
      ->excludes(problem);
  cmd->add_option("--layout", args->layout,
                  "sensor layout JSON (see `suspcal modes --help`); default: one sensor "
                  "above each wheel, channels FL, FR, RL, RR");
  cmd->add_option("--duration", o.duration_s, "recording length, s")
      ->capture_default_str();
  cmd->add_option("--fs", o.sample_rate_hz, "sampling rate, Hz")->capture_default_str();
  cmd->add_option("--road", args->road,
                  "white (road velocity, each wheel independent at zero speed), "
                  "iso8608:A..H (random profile at speed, rear wheels delayed by "
                  "wheelbase/speed), or bump (50 mm x 0.5 m raised cosine)")
      ->capture_default_str();
  cmd->add_option(
      "--speed", args->speed_m_s,
      "vehicle speed, m/s (default: 0 for white, 15 for iso8608, 2.22 = 8 km/h "
      "for bump)");
  CLI::Option* profile = cmd->add_option(
      "--speed-profile", args->speed_profile,
      "CSV of time,speed rows (s, m/s): a speed that changes along the record, linear "
      "between rows (iso8608 roads; the rear wheels read the road wheelbase behind the "
      "front ones)");
  cmd->add_option("--speed-ramp", args->speed_ramp,
                  "FROM:TO, a speed that changes linearly over the record, m/s (iso8608 "
                  "roads)")
      ->excludes(profile);
  cmd->add_option(
         "--road-psd", o.road.white_velocity_psd,
         "one-sided PSD of the white road velocity, (m/s)^2/Hz (default = ISO 8608 "
         "class C at 15 m/s)")
      ->capture_default_str();
  cmd->add_option("--fault", args->faults,
                  "CORNER:damper|spring:REDUCTION, e.g. FL:damper:0.5 = FL damper 50 % "
                  "weaker; repeatable");
  cmd->add_option("--noise-snr", o.noise_snr_db,
                  "white sensor noise at this signal-to-noise ratio, dB (default: none)");
  cmd->add_option("--seed", o.seed, "seed of the road and noise generators")
      ->check(SeedValidator())
      ->capture_default_str();
  cmd->add_option("--settle", o.settle_time_s,
                  "time simulated and discarded before recording, s")
      ->capture_default_str();
  cmd->add_option("--damper-asymmetry", args->damper_asymmetry,
                  "BOUND:REBOUND, the dampers' slopes in bound and rebound as factors of "
                  "the vehicle file's coefficient (e.g. 0.6:1.4); default 1:1");
  cmd->add_option("--damper-knee", args->damper_knee,
                  "V:SLOPE, a digressive damper: beyond V m/s the slope falls to SLOPE "
                  "times (e.g. 0.15:0.4)");
  cmd->add_option("--spring-progression", o.nonlinearity.progression,
                  "P, progressive springs: k x (1 + P (x / 0.05 m)^2)");
  cmd->add_option("--bump-stop", args->bump_stop,
                  "CLEARANCE:FACTOR, a bump stop of FACTOR times the spring's stiffness "
                  "beyond CLEARANCE m of compression (e.g. 0.04:5)");
  cmd->add_option("--body-flex", o.flex.frequency_hz,
                  "HZ, a twist mode of the body at this frequency (damping ratio 0.05, "
                  "modal mass the sprung mass), which the rigid model lacks");
  cmd->add_flag("--anti-alias", o.anti_alias,
                "every channel through a logger's anti-alias filter (6th-order "
                "Butterworth at 0.4 x the sampling rate) before sampling; always on with "
                "a wheel accelerometer in the layout");
  cmd->add_option("--clock-jitter", o.logger.clock_jitter_s,
                  "S, a logger's clock: each time stamp off its nominal time by up to S "
                  "s, the sample taken at the stamp");
  cmd->add_option("--gaps", args->gaps,
                  "COUNT:SECONDS, stretches the logger lost, at random times");
  cmd->add_option("--units", o.logger.units, "write the accelerations in m/s2, g or mg")
      ->check(CLI::IsMember({"m/s2", "g", "mg"}))
      ->capture_default_str();
  cmd->add_option("--time-unit", o.logger.time_unit,
                  "write integer time stamps in ms or us (column time_ms, time_us), or "
                  "s (column time)")
      ->transform(CLI::CheckedTransformer(TimeUnitNames()));
  cmd->add_flag("--gravity", o.logger.gravity,
                "add the 1 g that a vertical accelerometer reads at rest");
  cmd->add_flag("--speed-column", o.logger.speed_column,
                "write the car's speed (m/s, within 0.1 m/s as GPS or CAN give it) as a "
                "column named speed");
  cmd->add_option("-o,--output", args->output,
                  "recording to write: CSV, or MATLAB v5 for a name ending in .mat")
      ->required();
  cmd->add_option("--truth", args->truth,
                  "write the true parameters, modes and ride summary as JSON");
  // An instance fixes everything but the layout, the settle time and the outputs.
  for (const char* name : {"--duration", "--fs", "--road", "--speed", "--speed-profile",
                           "--speed-ramp", "--road-psd", "--fault", "--noise-snr",
                           "--seed"}) {
    cmd->get_option(name)->excludes(problem);
  }
  cmd->callback([args] { Run(*args); });
}

}  // namespace suspcal::apps
