#include "suspcal/fleet/fleet.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <random>

#include "internal/json_io.h"
#include "internal/parallel.h"
#include "suspcal/error.h"
#include "suspcal/fleet/fleet_io.h"
#include "suspcal/health/baseline_io.h"
#include "suspcal/health/health.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

// SplitMix64 (Steele, Lea & Flood, OOPSLA 2014): independent seeds from (seed, index,
// stream), so that each vehicle's draws do not depend on the others or on the order in
// which threads reach them.
std::uint64_t Mix(std::uint64_t seed, std::uint64_t index, std::uint64_t stream) {
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ull + index * 0xBF58476D1CE4E5B9ull + stream;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

enum Stream : std::uint64_t { kSpreadStream = 1, kFaultStream = 2, kRoadStream = 3 };

class Draw {
 public:
  Draw(SpreadDistribution distribution, std::uint64_t seed)
      : distribution_(distribution), engine_(seed) {}
  // A factor 1 + s u (uniform) or 1 + s z (normal, truncated at 3).
  double Factor(double s) {
    if (distribution_ == SpreadDistribution::kUniform) {
      return 1 + s * std::uniform_real_distribution<double>(-1, 1)(engine_);
    }
    const double z = std::normal_distribution<double>()(engine_);
    return 1 + s * std::clamp(z, -3.0, 3.0);
  }

 private:
  SpreadDistribution distribution_;
  std::mt19937_64 engine_;
};

std::vector<Fault> DrawFaults(double fraction, std::uint64_t seed, int index) {
  std::mt19937_64 engine(Mix(seed, index, kFaultStream));
  std::uniform_real_distribution<double> unit(0, 1);
  if (unit(engine) >= fraction) return {};
  const Corner corner = kAllCorners[std::uniform_int_distribution<int>(0, 3)(engine)];
  // Four kinds equally likely: damper -25, -50, -80 %, spring -20 %.
  switch (std::uniform_int_distribution<int>(0, 3)(engine)) {
    case 0:
      return {{corner, Part::kDamper, 0.25}};
    case 1:
      return {{corner, Part::kDamper, 0.5}};
    case 2:
      return {{corner, Part::kDamper, 0.8}};
    default:
      return {{corner, Part::kSpring, 0.2}};
  }
}

// vehicle_NNNN: the stem of every file of vehicle `index`.
std::string VehicleStem(int index) { return fmt::format("vehicle_{:04d}", index); }

std::string VehiclePath(const std::string& dir, int index, const char* kind) {
  return fmt::format("{}/{}.{}.json", dir, VehicleStem(index), kind);
}

void WriteTruth(const std::string& path, const Vehicle& truth,
                const std::vector<Fault>& faults) {
  nlohmann::ordered_json doc;
  doc["vehicle"] = nlohmann::ordered_json::parse(VehicleToJson(truth));
  doc["faults"] = nlohmann::ordered_json::array();
  for (const Fault& f : faults) doc["faults"].push_back(FaultToString(f));
  internal::WriteJsonAtomically(path, doc, 2);
}

// Simulates, identifies and calibrates one vehicle and writes its two files. A
// computation that fails is recorded as the vehicle's error; a file that cannot be
// written throws, which stops the fleet (a full disk would fail every vehicle after it).
void CalibrateVehicle(const Vehicle& nominal, const FleetOptions& options,
                      const std::string& dir, FleetVehicle* v) {
  v->faults = DrawFaults(options.faulty_fraction, options.seed, v->index);
  const Vehicle built = SampleVehicle(nominal, options.spread, options.seed, v->index);
  const SensorLayout layout = CornerLayout(nominal);
  SimulationOptions simulation = options.simulation;
  simulation.faults = v->faults;
  simulation.seed = Mix(options.seed, v->index, kRoadStream);
  WriteTruth(VehiclePath(dir, v->index, "truth"), ApplyFaults(built, v->faults),
             v->faults);
  std::string source;
  CalibrationSummary calibration;
  try {
    const Eigen::MatrixXd y = SimulatedRecord(built, layout, simulation);
    const RecordingInfo info =
        SimulatedRecordInfo(layout, simulation, y, fmt::format("vehicle {}", v->index));
    source = info.path;
    const IdentificationResult id = IdentifyData(y, info, options.identification);
    calibration =
        options.spectral
            ? CalibrateModalThenSpectral(
                  nominal, layout, id.modes,
                  RecordSpectrum(y, simulation.sample_rate_hz, options.spectral_fit),
                  simulation.road, options.calibration, options.spectral_fit)
            : Calibrate(nominal, layout, id.modes, options.calibration);
  } catch (const Error& e) {
    if (e.kind() == ErrorKind::kBadInput) throw;
    v->error = e.what();
    return;
  }
  const HealthAssessment health = AssessHealth(calibration, nominal, HealthOptions());
  WriteCalibration(v->calibration_path, source, calibration, health);
}

bool AlreadyCalibrated(const std::string& path) {
  if (!std::filesystem::exists(path)) return false;
  try {
    ReadCalibration(path);
    return true;
  } catch (const Error&) {
    return false;  // a damaged file is redone
  }
}

// The joint fit of the calibrated vehicles and its files.
void FitJointly(const Vehicle& nominal, const FleetOptions& options,
                const std::string& dir, const std::vector<CalibrationRecord>& records,
                FleetSummary* summary) {
  summary->joint_fit =
      CalibrateJointly(nominal, records, options.calibration, options.joint_fit);
  summary->joint = true;
  std::vector<std::string> names;
  for (const FleetVehicle& v : summary->vehicles) {
    if (v.error.empty() && v.verdict != "no_verdict") names.push_back(VehicleStem(v.index));
  }
  WriteJointFit(dir, names, nominal, summary->joint_fit);
  summary->joint_path = dir + "/joint.json";
}

}  // namespace

bool ManufacturingSpread::IsValid(std::string* error) const {
  for (double s : {spring, damper, mass}) {
    if (!(s >= 0 && s <= 0.3)) {
      if (error != nullptr) {
        *error = fmt::format(
            "spreads must be in [0, 0.3], got spring {:g}, damper {:g}, mass {:g}",
            spring, damper, mass);
      }
      return false;
    }
  }
  return true;
}

Vehicle SampleVehicle(const Vehicle& nominal, const ManufacturingSpread& spread,
                      std::uint64_t seed, int index) {
  Draw draw(spread.distribution, Mix(seed, index, kSpreadStream));
  Vehicle v = nominal;
  v.sprung_mass *= draw.Factor(spread.mass);
  v.pitch_inertia *= draw.Factor(spread.mass);
  v.roll_inertia *= draw.Factor(spread.mass);
  for (CornerParameters& c : v.corners) {
    c.unsprung_mass *= draw.Factor(spread.mass);
    c.spring_stiffness *= draw.Factor(spread.spring);
    c.damper_coefficient *= draw.Factor(spread.damper);
  }
  return v;
}

bool FleetOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (!(faulty_fraction >= 0 && faulty_fraction <= 1)) {
    return fail(
        fmt::format("faulty fraction must be in [0, 1], got {:g}", faulty_fraction));
  }
  if (spectral && simulation.duration_s < 1.5 * spectral_fit.segment_s) {
    return fail(
        fmt::format("duration {:g} s is too short for the spectral fit: it needs two "
                    "half-overlapping "
                    "segments of {:g} s",
                    simulation.duration_s, spectral_fit.segment_s));
  }
  std::string reason;
  if (!spread.IsValid(&reason) || !simulation.IsValid(&reason) ||
      !identification.IsValid(&reason) || !calibration.IsValid(&reason) ||
      !spectral_fit.IsValid(&reason) || !baseline.IsValid(&reason) ||
      !joint_fit.IsValid(&reason)) {
    return fail(reason);
  }
  if (count < baseline.MinimumVehicles()) {
    return fail(fmt::format(
        "count {} is too small for the baseline: a false-alarm rate of {:g} needs at least "
        "{} healthy vehicles",
        count, baseline.false_alarm, baseline.MinimumVehicles()));
  }
  return true;
}

FleetSummary GenerateFleet(const Vehicle& nominal, const FleetOptions& options,
                           const std::string& dir,
                           const std::function<void(int, int)>& progress) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("invalid fleet options: " + error);
  if (!nominal.IsValid(&error)) ThrowBadInput("invalid vehicle: " + error);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec)
    ThrowBadInput(fmt::format("cannot create the folder {}: {}", dir, ec.message()));
  const auto start = std::chrono::steady_clock::now();
  FleetSummary summary;
  summary.vehicles.resize(options.count);
  std::mutex progress_mutex;
  int done = 0;
  internal::ParallelFor(options.count, [&](int k) {
    FleetVehicle& v = summary.vehicles[k];
    v.index = k + 1;
    v.calibration_path = VehiclePath(dir, v.index, "calibration");
    v.reused = AlreadyCalibrated(v.calibration_path);
    if (v.reused) {
      v.faults = DrawFaults(options.faulty_fraction, options.seed, v.index);
    } else {
      CalibrateVehicle(nominal, options, dir, &v);
    }
    std::lock_guard<std::mutex> lock(progress_mutex);
    ++done;
    if (progress) progress(done, options.count);
  });
  std::vector<CalibrationRecord> records;
  for (FleetVehicle& v : summary.vehicles) {
    if (!v.error.empty()) continue;
    records.push_back(ReadCalibration(v.calibration_path));
    v.verdict = records.back().verdict;
  }
  if (records.empty()) {
    ThrowComputation("no vehicle of the fleet could be calibrated; vehicle 1: " +
                     summary.vehicles.front().error);
  }
  try {
    summary.baseline = BuildBaseline(records, options.baseline);
  } catch (const Error& e) {
    ThrowBadInput(
        fmt::format("{}. The calibrations in {} are kept: rerun with a larger count "
                    "(only the new vehicles are simulated) or a larger false-alarm "
                    "rate",
                    e.what(), dir));
  }
  summary.baseline_path = dir + "/baseline.json";
  WriteBaseline(summary.baseline_path, summary.baseline);
  if (options.joint) {
    std::vector<CalibrationRecord> judged;
    for (CalibrationRecord& r : records) {
      if (r.verdict != "no_verdict") judged.push_back(std::move(r));
    }
    FitJointly(nominal, options, dir, judged, &summary);
  }
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

std::string FleetSummary::Report() const {
  int reused = 0, failed = 0, faulty = 0, healthy = 0, faults = 0, open = 0;
  for (const FleetVehicle& v : vehicles) {
    reused += v.reused;
    failed += !v.error.empty();
    faulty += !v.faults.empty();
    healthy += v.verdict == "healthy";
    faults += v.verdict == "faults";
    open += v.verdict == "no_verdict";
  }
  std::string out = fmt::format(
      "Fleet of {} vehicles ({} with an injected fault) in {:.1f} s: {} calibrated now, "
      "{} "
      "already done, {} could not be calibrated\n",
      vehicles.size(), faulty, seconds, vehicles.size() - reused - failed, reused,
      failed);
  out += fmt::format(
      "Verdicts against the nominal values: {} healthy, {} with faults, {} without a "
      "verdict (left out of the baseline{})\n",
      healthy, faults, open, joint ? " and the joint fit" : "");
  for (const FleetVehicle& v : vehicles) {
    if (!v.error.empty()) out += fmt::format("  vehicle {}: {}\n", v.index, v.error);
    if (v.verdict == "no_verdict")
      out += fmt::format("  vehicle {}: no verdict\n", v.index);
  }
  out += baseline.Report() + "wrote " + baseline_path + "\n";
  if (joint) out += joint_fit.Report() + "wrote " + joint_path + "\n";
  return out;
}

}  // namespace suspcal
