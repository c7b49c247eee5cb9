// The simulator: the 7-DOF model driven by a road, sampled exactly, with sensor noise,
// streamed to a sink in bounded memory. Method: docs/model.md §3, §6, §7.
#ifndef SUSPCAL_SIMULATION_SIMULATION_H_
#define SUSPCAL_SIMULATION_SIMULATION_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "suspcal/recording/recording.h"
#include "suspcal/simulation/logger.h"
#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// How a simulated car departs from the linear model of its vehicle file, which keeps
// the nominal linear values (docs/model.md §10). Faults scale the whole force curve.
struct SuspensionNonlinearity {
  // Each damper's force against its extension velocity v, for the file's coefficient c:
  // slope c rebound_factor in rebound (v > 0), c bound_factor in bound (v < 0); beyond
  // |v| = knee_velocity_m_s (0: no knee) the slope falls to knee_slope times that
  // (a digressive damper).
  double rebound_factor = 1;
  double bound_factor = 1;
  double knee_velocity_m_s = 0;
  double knee_slope = 1;
  // Each spring's force k x (1 + progression (x / 0.05 m)²), x its extension from the
  // static position (progressive), plus a bump stop of stiffness bump_stop_factor k
  // beyond bump_clearance_m of compression (0: none).
  double progression = 0;
  double bump_clearance_m = 0;
  double bump_stop_factor = 0;

  bool IsLinear() const;
  bool IsValid(std::string* error) const;
  // The forces resisting an extension x (m) at velocity v (m/s) of a corner whose file
  // gives spring k and damper c.
  double SpringForce(double k, double x) const;
  double DamperForce(double c, double v) const;
};

// A twist mode of the body above the ride band, which the rigid 7-DOF model lacks
// (docs/model.md §10): its shape at a body point (x, y) is x y / mean |x_i y_i| over the
// wheels, it is driven by the suspension forces' twist and seen by every sensor, and it
// does not act back on the suspensions (one-way, stated).
struct BodyFlex {
  double frequency_hz = 0;  // 0: a rigid body
  double damping_ratio = 0.05;
  double mass_fraction = 1.0;  // its modal mass over the sprung mass

  bool IsValid(std::string* error) const;
};

struct SimulationOptions {
  // Length of the recording, s (> 0).
  double duration_s = 600;
  // Sampling rate of the recording, Hz (> 0, at most 10 kHz).
  double sample_rate_hz = 100;
  RoadOptions road;
  // Faults applied to the vehicle before simulation.
  std::vector<Fault> faults;
  // Signal-to-noise ratio of the white sensor noise, dB, per channel: noise RMS =
  // signal RMS / 10^(snr/20). No noise when empty.
  std::optional<double> noise_snr_db;
  // Seed of the road and noise generators: a run is a deterministic function of it.
  std::uint64_t seed = 1;
  // The road velocity is held over steps of at most 1 / min_input_rate s (the output
  // sample is split into equal sub-steps): keeps bumps and wheelbase delays sharp.
  double min_input_rate_hz = 1000;  // Hz
  // Time simulated and discarded before the recording starts so that a random road's
  // response is stationary; s, >= 0. Not used for a bump (the car starts at rest).
  double settle_time_s = 20;
  // Linear by default: the exact discretisation. Otherwise the forces are integrated by
  // fourth-order Runge-Kutta over the input sub-steps.
  SuspensionNonlinearity nonlinearity;
  BodyFlex flex;
  // Every channel through the logger's anti-alias filter before sampling (docs/model.md
  // eq. 3.4). Always on with a wheel accelerometer, whose reading has power far above
  // the Nyquist frequency (the tyre's damping passes the road's velocity on).
  bool anti_alias = false;
  // What the file's logger does to the record (SimulateToFile only).
  LoggerEffects logger;

  bool IsValid(std::string* error) const;
};

// The study's ride figures (its figs. 7-8) for one run, from the noise-free response.
struct CornerRide {
  double body_acceleration_rms = 0;   // m/s², body above the wheel
  double peak_wheel_deflection = 0;   // m, max |zu - zr| (tyre deflection, road holding)
  double peak_suspension_travel = 0;  // m, max |zs_i - zu| (rattle space)
};

struct RideSummary {
  double cg_acceleration_rms = 0;           // m/s², body at the CG, unweighted
  double cg_weighted_acceleration_rms = 0;  // m/s², ISO 2631-1 Wk weighted
  std::string comfort_band;                 // of the weighted value (ComfortBand)
  std::array<CornerRide, kNumCorners> corners;
};

struct SimulationSummary {
  std::int64_t samples = 0;
  double sample_rate_hz = 0;          // Hz
  std::vector<double> signal_rms;  // m/s² per sensor, noise-free
  std::vector<double> noise_rms;   // m/s² per sensor (0 without noise)
  RideSummary ride;
  // Per corner, the linear values equivalent to the simulated forces over the recorded
  // samples (docs/model.md eq. 10.2): the damper's E[F v] / E[v²], which dissipates the
  // same power at the recorded velocities, and the spring's E[F x] / E[x²]. The file's
  // values (after faults) for a linear car.
  std::array<double, kNumCorners> equivalent_spring_stiffness{};
  std::array<double, kNumCorners> equivalent_damper_coefficient{};
  // A readable multi-line report of the ride figures against the study's limits.
  std::string Report(const SensorLayout& layout) const;
};

// Simulates `vehicle` (faults of `options` applied) with accelerometers at `layout` and
// streams the noisy accelerations to `sink` (may be null: summary only). Memory does not
// grow with the duration. With noise, the response is computed twice (first for the
// signal RMS that sets the noise level); both passes are the same deterministic run.
// Throws Error (bad input) on invalid vehicle, layout or options.
SimulationSummary Simulate(const Vehicle& vehicle, const SensorLayout& layout,
                           const SimulationOptions& options, SampleSink* sink);

// The ground truth of a run as JSON text:
// {"vehicle" (the faulty vehicle simulated, in vehicle-file form), "nominal_vehicle",
//  "faults", "simulation" (settings), "modes" (the true modes of the faulty vehicle at
//  the layout), "ride" (the summary)}.
std::string TruthJson(const Vehicle& nominal, const SensorLayout& layout,
                      const SimulationOptions& options, const SimulationSummary& summary);

}  // namespace suspcal

#endif  // SUSPCAL_SIMULATION_SIMULATION_H_
