// The road's delay found from the record (docs/results/road_delay.md): FindRoadDelay on
// simulated 10-min records of the shipped vehicles at 100 Hz, 30 dB, on ISO 8608 roads
// of classes B-D at 5, 10, 15 and 25 m/s and standing on a white road, healthy and with a
// 25 % loss of the RL damper. Per case: delays found, the RMS of the error in % of the
// true delay and over its sigma, the median deviance gain and search time. On the first
// `flag_seeds` seeds of each case at speed, calibrate's default pipeline at the true
// speed and at the found delay (free in the spectral fit), and how often the two give
// the same verdict and flags against the nominal car. Last, a speed ramping from 14 to
// 16 m/s over the record (its delay spread over the record by 3.9 %), against its mean
// delay.
// Usage: road_delay [seeds=20] [flag_seeds=5] [duration_s=600] [classes=BCD]
// (a linear car's records on two classes differ by a factor only, noise included, so
// the classes give the same figures)
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "internal/statistics.h"
#include "suspcal/calibration/road_delay.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "problems/calibrated_record.h"
#include "suspcal/error.h"
#include "suspcal/health/health.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

struct Case {
  RoadOptions road;
  std::vector<Fault> faults;
};

struct Outcome {
  int runs = 0, found = 0;
  int compared = 0, same_flags = 0;
  std::vector<double> error_percent, error_over_sigma, seconds, gain;
};

// The verdict and the flagged parts of the default pipeline's fit on `road`.
std::string Flags(const Vehicle& vehicle, const SensorLayout& layout, const Eigen::MatrixXd& y,
                  const RecordingInfo& info, const RoadOptions& road,
                  const SpectralCalibrationOptions& spectral) {
  try {
    const CalibrationSummary s = problems::CalibrateRecord(vehicle, layout, y, info, road, spectral);
    const HealthAssessment h = AssessHealth(s, vehicle, HealthOptions());
    std::string flags = VerdictName(h.verdict);
    for (Corner c : kAllCorners) {
      if (h.corner(c).damper.flagged) flags += fmt::format(" {}.damper", CornerName(c));
      if (h.corner(c).spring.flagged) flags += fmt::format(" {}.spring", CornerName(c));
    }
    return flags;
  } catch (const Error& e) {
    return std::string("error: ") + e.what();
  }
}

Outcome Run(const Vehicle& vehicle, const Case& c, int seeds, int flag_seeds,
            double duration) {
  Outcome out;
  const SensorLayout layout = CornerLayout(vehicle);
  // The delay's mean over the record.
  double truth = InputDelay(c.road, vehicle.wheelbase());
  if (!c.road.speed_profile.empty()) {
    constexpr int kPoints = 10000;
    truth = 0;
    for (int k = 0; k < kPoints; ++k) {
      truth += vehicle.wheelbase() /
               c.road.speed_profile.At((k + 0.5) * duration / kPoints) / kPoints;
    }
  }
  for (int seed = 1; seed <= seeds; ++seed) {
    SimulationOptions simulation;
    simulation.duration_s = duration;
    simulation.noise_snr_db = 30;
    simulation.seed = static_cast<std::uint64_t>(seed);
    simulation.road = c.road;
    simulation.faults = c.faults;
    const Eigen::MatrixXd y = SimulatedRecord(vehicle, layout, simulation);
    const CrossSpectrum spectrum =
        RecordSpectrum(y, simulation.sample_rate_hz, SpectralCalibrationOptions());
    const auto start = std::chrono::steady_clock::now();
    const RoadDelay delay = FindRoadDelay(vehicle, layout, spectrum);
    out.seconds.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    ++out.runs;
    out.gain.push_back(delay.deviance_gain);
    if (!delay.found) continue;
    ++out.found;
    if (truth > 0) {
      out.error_percent.push_back(100 * (delay.delay_s - truth) / truth);
      out.error_over_sigma.push_back((delay.delay_s - truth) / delay.std_s);
    }
    if (truth == 0 || seed > flag_seeds) continue;
    const RecordingInfo info = SimulatedRecordInfo(layout, simulation, y);
    RoadOptions found;
    found.speed_m_s = vehicle.wheelbase() / delay.delay_s;
    SpectralCalibrationOptions free_delay;
    free_delay.free_delay = true;
    ++out.compared;
    // Both as calibrate fits at speed: the delay refined from its start.
    out.same_flags += Flags(vehicle, layout, y, info, c.road, free_delay) ==
                      Flags(vehicle, layout, y, info, found, free_delay);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 20;
  const int flag_seeds = argc > 2 ? std::atoi(argv[2]) : 5;
  const double duration = argc > 3 ? std::atof(argv[3]) : 600;
  const std::string classes = argc > 4 ? argv[4] : "BCD";
  std::vector<Case> cases;
  for (std::vector<Fault> faults :
       {std::vector<Fault>{}, std::vector<Fault>{{Corner::kRL, Part::kDamper, 0.25}}}) {
    Case standing;
    standing.faults = faults;
    cases.push_back(standing);
    for (char iso : classes) {
      for (double speed : {5.0, 10.0, 15.0, 25.0}) {
        Case c;
        c.road.type = RoadType::kIso8608;
        c.road.iso_class = iso;
        c.road.speed_m_s = speed;
        c.faults = faults;
        cases.push_back(c);
      }
    }
    // A speed not quite steady: a ramp over the record.
    Case ramp;
    ramp.road.type = RoadType::kIso8608;
    ramp.road.speed_profile = SpeedRamp(14, 16, duration);
    ramp.road.speed_m_s = ramp.road.speed_profile.Mean(duration);
    ramp.faults = faults;
    cases.push_back(ramp);
  }
  for (const char* name : {"reference_sedan", "midsize_suv"}) {
    const Vehicle vehicle = ReadVehicle(name);
    fmt::print("\n### {} ({} seeds, {:g} s)\n\n", name, seeds, duration);
    fmt::print("| road | fault | found | τ error RMS [%] | error/σ RMS | median gain | median time [s] | same flags |\n");
    fmt::print("|---|---|---|---|---|---|---|---|\n");
    for (const Case& c : cases) {
      const Outcome o = Run(vehicle, c, seeds, flag_seeds, duration);
      fmt::print("| {} | {} | {}/{} | {} | {} | {:.0f} | {:.2f} | {} |\n",
                 DescribeRoad(c.road), c.faults.empty() ? "none" : "RL damper -25 %",
                 o.found, o.runs,
                 o.error_percent.empty() ? "-" : fmt::format("{:.4f}", internal::Rms(o.error_percent)),
                 o.error_over_sigma.empty() ? "-" : fmt::format("{:.2f}", internal::Rms(o.error_over_sigma)),
                 internal::Median(o.gain), internal::Median(o.seconds),
                 o.compared == 0 ? "-" : fmt::format("{}/{}", o.same_flags, o.compared));
      std::fflush(stdout);
    }
  }
  return 0;
}
