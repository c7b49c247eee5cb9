// Which sensors a calibration needs (docs/results/sensor_sets.md): the default pipeline
// (SSI-data modes, the modal fit, the spectral fit) on simulated standing records of the
// shipped vehicles, 10 min at 100 Hz, white road, 30 dB, healthy and with a 25 % loss of
// the FL damper, seen by (a) one body IMU at a point off the centre of gravity (its
// vertical accelerometer and its pitch and roll gyros), (b) four body accelerometers
// above the wheels and (c) those and one on each wheel's hub, with the axles' tyre
// stiffnesses free. Per corner and part: the RMS error and the median sigma, in % of
// the true value, and the ratio of (a)'s median sigma to (b)'s; for (c) the tyres' too;
// and how many of the four wheel hops the calibration's modal table labels. Prints
// Markdown tables.
// Usage: sensor_sets [seeds=20]
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "internal/parallel.h"
#include "internal/statistics.h"
#include "problems/calibrated_record.h"
#include "suspcal/error.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

// An IMU mounted 0.6 m ahead of and 0.3 m right of the centre of gravity.
SensorLayout ImuLayout() {
  SensorLayout layout;
  layout.sensors = {Sensor("az", BodyPoint{0.6, -0.3}), Sensor("gy", SensorKind::kPitchRate),
                    Sensor("gx", SensorKind::kRollRate)};
  return layout;
}

struct Run {
  bool ok = false;
  // Per parameter (springs FL..RR, then dampers, then with free tyres the front and rear
  // axles'): error and sigma, % of the truth.
  std::vector<double> error, sigma;
  int hops = 0;  // hop modes labelled in the modal table
};

// The parameters a run reports, in Run's order.
std::vector<std::string> ParameterNames(bool tyres) {
  std::vector<std::string> names;
  for (Part part : {Part::kSpring, Part::kDamper})
    for (Corner corner : kAllCorners) names.push_back(ParameterName(corner, part));
  if (tyres) names.insert(names.end(), {"front.tyre_stiffness", "rear.tyre_stiffness"});
  return names;
}

double TrueValue(const Vehicle& truth, const std::string& name) {
  for (Corner corner : kAllCorners) {
    if (name == ParameterName(corner, Part::kSpring))
      return truth.corner(corner).spring_stiffness;
    if (name == ParameterName(corner, Part::kDamper))
      return truth.corner(corner).damper_coefficient;
  }
  return truth.corner(name[0] == 'f' ? Corner::kFL : Corner::kRL).tyre_stiffness;
}

Run CalibrateOnce(const Vehicle& vehicle, const SensorLayout& layout,
                  const std::vector<Fault>& faults, std::uint64_t seed) {
  SimulationOptions simulation;
  simulation.duration_s = 600;
  simulation.noise_snr_db = 30;
  simulation.seed = seed;
  simulation.faults = faults;
  const Eigen::MatrixXd y = SimulatedRecord(vehicle, layout, simulation);
  const RecordingInfo info = SimulatedRecordInfo(layout, simulation, y);
  Run run;
  SpectralCalibrationOptions spectral;
  spectral.free_tyres = layout.HasWheelSensor();
  try {
    const CalibrationSummary c =
        problems::CalibrateRecord(vehicle, layout, y, info, simulation.road, spectral);
    const Vehicle truth = ApplyFaults(vehicle, faults);
    for (const std::string& name : ParameterNames(spectral.free_tyres)) {
      const ParameterEstimate* p = c.Find(name);
      if (p == nullptr) return run;
      const double t = TrueValue(truth, name);
      run.error.push_back(100 * (p->value - t) / t);
      run.sigma.push_back(100 * p->std_dev / t);
    }
    for (const ModeFit& mode : c.modes) run.hops += mode.label.rfind("hop_", 0) == 0;
    run.ok = true;
  } catch (const Error&) {
  }
  return run;
}

struct Summary {
  int ok = 0;
  std::vector<double> rms_error, median_sigma;
  int hops = 0;  // summed over the runs
};

Summary Study(const Vehicle& vehicle, const SensorLayout& layout,
              const std::vector<Fault>& faults, int seeds) {
  std::vector<Run> runs(seeds);
  internal::ParallelFor(seeds, [&](int k) {
    runs[k] = CalibrateOnce(vehicle, layout, faults, 1000 + k);
  });
  Summary s;
  for (const Run& r : runs) s.hops += r.hops;
  const int parameters = static_cast<int>(ParameterNames(layout.HasWheelSensor()).size());
  for (int p = 0; p < parameters; ++p) {
    std::vector<double> sigmas;
    double squares = 0;
    for (const Run& r : runs) {
      if (!r.ok) continue;
      squares += r.error[p] * r.error[p];
      sigmas.push_back(r.sigma[p]);
    }
    s.ok = static_cast<int>(sigmas.size());
    s.rms_error.push_back(s.ok > 0 ? std::sqrt(squares / s.ok) : NAN);
    s.median_sigma.push_back(s.ok > 0 ? internal::Median(sigmas) : NAN);
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 20;
  for (const char* name : {"reference_sedan", "midsize_suv"}) {
    const Vehicle vehicle = ReadVehicle(name);
    for (const std::vector<Fault>& faults :
         {std::vector<Fault>{}, std::vector<Fault>{{Corner::kFL, Part::kDamper, 0.25}}}) {
      const Summary imu = Study(vehicle, ImuLayout(), faults, seeds);
      const Summary body = Study(vehicle, CornerLayout(vehicle), faults, seeds);
      const Summary wheels = Study(vehicle, CornerAndWheelLayout(vehicle), faults, seeds);
      fmt::print("\n### {}, {} ({}, {} and {} of {} records calibrated)\n\n", name,
                 faults.empty() ? "healthy" : FaultToString(faults[0]), imu.ok, body.ok,
                 wheels.ok, seeds);
      fmt::print("| part | (a) IMU: RMS error | median σ | (b) 4 body: RMS error | median σ "
                 "| σ (a) / (b) | (c) 4 body + 4 wheel: RMS error | median σ |\n"
                 "|---|---|---|---|---|---|---|---|\n");
      const std::vector<std::string> names = ParameterNames(true);
      for (size_t p = 0; p < names.size(); ++p) {
        if (p < 2 * kNumCorners) {
          fmt::print("| {} | {:.2f} % | {:.2f} % | {:.2f} % | {:.2f} % | {:.2f} ", names[p],
                     imu.rms_error[p], imu.median_sigma[p], body.rms_error[p],
                     body.median_sigma[p], imu.median_sigma[p] / body.median_sigma[p]);
        } else {
          fmt::print("| {} | - | - | - | - | - ", names[p]);
        }
        fmt::print("| {:.2f} % | {:.2f} % |\n", wheels.rms_error[p], wheels.median_sigma[p]);
      }
      fmt::print("\nWheel hops labelled in the modal table: (a) {}, (b) {}, (c) {} of {}.\n",
                 imu.hops, body.hops, wheels.hops, kNumCorners * seeds);
    }
  }
  return 0;
}
