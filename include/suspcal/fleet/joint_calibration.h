// Joint fleet calibration: every vehicle's corner springs and dampers in one sparse
// least-squares problem, tied to the fleet's means by a hierarchical (random-effects)
// term whose spread is estimated too. docs/fleet.md §5.
#ifndef SUSPCAL_FLEET_JOINT_CALIBRATION_H_
#define SUSPCAL_FLEET_JOINT_CALIBRATION_H_

#include <string>
#include <vector>

#include "suspcal/calibration/calibration.h"
#include "suspcal/health/baseline.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// How Ceres solves the linear system of each Levenberg-Marquardt step (SuiteSparse).
enum class JointLinearSolver {
  kSparseNormalCholesky,  // Cholesky of the whole sparse normal matrix
  kSparseSchur,           // the vehicles eliminated, the fleet means' Schur complement
};

struct JointCalibrationOptions {
  // Rounds of the spreads' estimation (eq. 8.9), each a Ceres solve warm-started from
  // the previous one, until no spread changes by more than `spread_tolerance` (in ln
  // value: 2e-4 is 0.02 percentage points) or `max_rounds` is reached.
  int max_rounds = 60;
  double spread_tolerance = 2e-4;
  // Floor of every spread (standard deviation of ln value over the fleet): the EM
  // estimate may shrink a spread the data cannot resolve towards 0.
  double min_spread = 0.005;
  // A part whose separate estimate is determined and whose robust z-score over the
  // fleet (eq. 8.2) exceeds this is left untied (an outlier: a worn part, a bad fit): it
  // keeps its own data's estimate and does not enter the fleet's mean and spread.
  double outlier_z = 5.0;
  JointLinearSolver linear_solver = JointLinearSolver::kSparseNormalCholesky;
  int max_iterations = 50;  // Levenberg-Marquardt iterations of each round's solve
  // Ceres threads (0 = all hardware threads). More than one lets the order of the
  // floating-point sums, and so the last digits of the result, depend on the thread
  // scheduling; and on the 2-core machine they made the fit no faster (docs/fleet.md §5).
  int num_threads = 1;

  bool IsValid(std::string* error) const;
};

// The fleet's estimate of one part.
struct FleetPartEstimate {
  std::string name;  // "FL.spring_stiffness", ...
  double nominal = 0;
  double mean = 0;    // nominal x exp(mu): the fleet's typical value (SI)
  double spread = 0;  // tau: standard deviation of ln value over the fleet's parts
  int tied = 0;       // vehicles whose part is tied to the fleet
};

struct JointCalibrationSummary {
  std::string vehicle;  // the model
  std::vector<FleetPartEstimate> fleet;
  // Per input calibration, in its order: the vehicle's values from the joint fit with
  // their posterior covariance (eq. 8.10); its modes paired as in its separate fit.
  std::vector<CalibrationSummary> vehicles;
  std::vector<std::string> sources, recordings;
  struct Untied {
    std::string source;
    std::string part;
    double z = 0;
  };
  std::vector<Untied> untied;
  int parameters = 0;  // unknowns of the Ceres problem
  int residuals = 0;
  int rounds = 0;
  int iterations = 0;      // Levenberg-Marquardt iterations over all rounds
  bool converged = false;  // the spreads settled within max_rounds
  double seconds = 0;      // wall time of the fit
  std::string linear_solver;

  // The fleet's means and spreads, the untied parts and the solver's figures.
  std::string Report() const;
};

// Fits the corner springs and dampers of every vehicle of `separate` (calibrations of
// vehicles of `nominal`'s model, each with its identified modes, their labels and
// sensors, as written by WriteCalibration) jointly, starting from the separate
// estimates. `calibration` gives the bounds, sigma floors, shape sigma and loss, as for
// one vehicle; it must free no more than the corner springs and dampers. Throws Error
// (bad input) for invalid options, calibrations of another model or without their
// modes, or fewer than 3 vehicles; Error (computation) when the solve fails.
JointCalibrationSummary CalibrateJointly(const Vehicle& nominal,
                                         const std::vector<CalibrationRecord>& separate,
                                         const CalibrationOptions& calibration,
                                         const JointCalibrationOptions& options);

}  // namespace suspcal

#endif  // SUSPCAL_FLEET_JOINT_CALIBRATION_H_
