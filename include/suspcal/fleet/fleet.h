// Fleet generation: many vehicles of one model with manufacturing spread (and optionally
// some faulty), each simulated, identified and calibrated, and their baseline.
// docs/fleet.md.
#ifndef SUSPCAL_FLEET_FLEET_H_
#define SUSPCAL_FLEET_FLEET_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "suspcal/calibration/calibration.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/fleet/joint_calibration.h"
#include "suspcal/health/baseline.h"
#include "suspcal/identification/identification.h"
#include "suspcal/simulation/simulation.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

enum class SpreadDistribution {
  kUniform,  // value x (1 + u), u uniform in [-s, s]
  kNormal,   // value x (1 + s z), z standard normal, truncated at 3
};

// Relative part-to-part spread of new vehicles of one model.
struct ManufacturingSpread {
  double spring = 0.05;  // each corner's spring stiffness
  double damper = 0.10;  // each corner's damper coefficient
  double mass = 0.03;    // sprung mass, pitch and roll inertia, each unsprung mass
  SpreadDistribution distribution = SpreadDistribution::kUniform;

  bool IsValid(std::string* error) const;  // each spread in [0, 0.3]
};

// Vehicle `index` of a fleet: `nominal` with every spread value drawn independently, a
// deterministic function of (seed, index).
Vehicle SampleVehicle(const Vehicle& nominal, const ManufacturingSpread& spread,
                      std::uint64_t seed, int index);

struct FleetOptions {
  int count = 100;  // vehicles
  ManufacturingSpread spread;
  // Fraction of the vehicles, drawn at random, that get one fault: a random corner's
  // damper 25, 50 or 80 % weaker, or its spring 20 % weaker. They stand for cars already
  // worn in a fleet that is believed healthy; the baseline should leave them out.
  double faulty_fraction = 0;
  // Duration, rate, road and noise of every vehicle's recording; its seed is replaced by
  // one drawn from (seed, index). Faults here are ignored.
  SimulationOptions simulation;
  std::uint64_t seed = 1;
  IdentificationOptions identification = CalibrationIdentificationOptions();
  CalibrationOptions calibration;
  // Refine each modal fit by the record's spectrum, as calibrate does by default
  // (spectral_calibration.h); false: the modal fit alone.
  bool spectral = true;
  SpectralCalibrationOptions spectral_fit;
  BaselineOptions baseline;
  // Also fit all the calibrated vehicles jointly (joint_calibration.h).
  bool joint = false;
  JointCalibrationOptions joint_fit;

  bool IsValid(std::string* error) const;
};

struct FleetVehicle {
  int index = 0;  // 1-based
  std::string calibration_path;
  std::vector<Fault> faults;  // the injected ones (empty for a healthy vehicle)
  bool reused = false;        // its calibration was already in the folder
  std::string error;          // why it could not be calibrated, "" if it was
  // Its calibration's verdict against the nominal values: "healthy", "faults" or
  // "no_verdict" (then left out of the baseline and the joint fit).
  std::string verdict;
};

struct FleetSummary {
  std::vector<FleetVehicle> vehicles;
  Baseline baseline;
  std::string baseline_path;
  bool joint = false;  // the joint fit was made
  JointCalibrationSummary joint_fit;
  std::string joint_path;
  double seconds = 0;  // wall time

  std::string Report() const;
};

// Simulates, identifies and calibrates `options.count` vehicles of `nominal`'s model on
// all cores, writing DIR/vehicle_NNNN.truth.json (the vehicle's true values and faults)
// and DIR/vehicle_NNNN.calibration.json for each, then DIR/baseline.json from all the
// calibrations. A vehicle whose calibration file is already there is not redone, so an
// interrupted run can be restarted. With options.joint, the calibrated vehicles are then
// fitted jointly: DIR/vehicle_NNNN.joint.json (calibrate's format, health against the
// nominal values) for each and DIR/joint.json for the fleet. `progress(done, total)` is
// called after each vehicle, from the worker threads one at a time. Throws Error (bad
// input) for invalid options or an unwritable folder, and when too few vehicles calibrate
// for the baseline.
FleetSummary GenerateFleet(const Vehicle& nominal, const FleetOptions& options,
                           const std::string& dir,
                           const std::function<void(int, int)>& progress = {});

}  // namespace suspcal

#endif  // SUSPCAL_FLEET_FLEET_H_
