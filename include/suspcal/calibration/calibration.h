// Model updating: each corner's spring stiffness and damper coefficient (and optionally
// the tyre stiffnesses and body inertias) fitted to identified modes, with global starts,
// a local least-squares fit and the covariance of the estimates. docs/calibration.md.
#ifndef SUSPCAL_CALIBRATION_CALIBRATION_H_
#define SUSPCAL_CALIBRATION_CALIBRATION_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "suspcal/calibration/adequacy.h"
#include "suspcal/identification/ssi.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

struct CalibrationOptions {
  // Bounds of every freed value, as factors of its nominal value (0 < lower < 1 < upper).
  double lower_factor = 0.2;
  double upper_factor = 5.0;
  // Also free the tyre stiffness of each axle (both tyres of an axle scale together).
  bool free_tyre_stiffness = false;
  // Also free the body's pitch and roll inertias.
  bool free_inertias = false;

  // Fit the wheel-hop modes too. With sensors on the body only they are identified far
  // less reliably than the body modes (docs/results/identification.md §7).
  bool use_hop_modes = false;

  // Uncertainty of one component of an identified mode's unit-norm shape at the
  // sensors (eq. 2.7). SSI gives none for shapes; this default is the scatter measured
  // over seeds on 10-minute records (docs/calibration.md §5).
  double shape_std = 0.05;
  // Use each mode's own shape sigma from the identification (its jackknife, eq. 6.11 of
  // docs/identification.md), times shape_std_scale, where it has one; shape_std where
  // not.
  bool identified_shape_std = false;
  double shape_std_scale = 1.0;
  // Floors on the identified sigma of f (relative) and zeta (absolute): a mode whose
  // first-order sigma is missing or implausibly small gets these.
  double min_relative_frequency_std = 0.002;
  double min_damping_std = 0.005;
  // Huber loss scale in units of sigma (eq. 3.1): a residual beyond it counts linearly,
  // so one wrongly identified mode cannot drag the fit. 0 = plain least squares.
  double robust_scale = 3.0;

  // Global stage (eq. 3.2): this many runs of a controlled random search (CRS2 with
  // local mutation, NLopt) over the bounded log box, each of `global_evaluations`
  // objective evaluations, seeded from `seed`. 0 runs = start from the nominal values
  // only.
  int global_runs = 3;
  // The first start of the local stage: every freed value at this factor times its
  // nominal value (within the bounds).
  double start_factor = 1.0;
  int global_evaluations = 1200;
  std::uint64_t seed = 1;
  // Local stage: Levenberg-Marquardt iterations of each refinement (Ceres).
  int max_iterations = 100;
  // Two distinct refined minima whose chi² (2 x cost) differ by less than this are an
  // ambiguity: the data do not choose between them (eq. 3.3).
  double ambiguity_chi2 = 4.0;
  // Minima closer than this in every ln(value) are the same.
  double distinct_log_distance = 0.05;
  // Pairing of identified and model modes is redone with the fitted model until it no
  // longer changes, at most this many times.
  int max_pairing_rounds = 4;
  // A freed value whose standard deviation of ln(value) exceeds this (a factor of 2 by
  // default), or that lies in the null space of the Jacobian, is reported as not
  // determined by the data, and is never flagged.
  double max_determined_log_std = 0.7;
  // The test of whether the fitted model explains the identified modes.
  AdequacyOptions adequacy;

  bool IsValid(std::string* error) const;
};

// One fitted value.
struct ParameterEstimate {
  std::string name;    // "FL.spring_stiffness", "front.tyre_stiffness", ...
  double nominal = 0;  // the vehicle file's value (SI)
  double value = 0;    // fitted (SI)
  double std_dev = 0;  // standard deviation, same unit (first order: value x sigma(ln))
  double log_std = 0;  // standard deviation of ln(value)
  bool determined = true;
  bool at_bound = false;        // at its lower or upper bound
  bool at_lower_bound = false;  // the data push it below the lower bound
};

// An identified mode and the fitted model's mode it was paired with.
struct ModeFit {
  std::string label;  // "" when no model mode pairs with it (then left out of the fit)
  IdentifiedMode identified;
  double model_frequency_hz = 0;
  double model_damping_ratio = 0;
  double mac = 0;  // between the identified shape and the paired model mode's
  bool used = false;
};

// The spectral fit of a record's stretches at one speed, when the record's speed varies
// (calibrate_recording.h): the summary's values combine these fits.
struct SpeedFit {
  double speed_m_s = 0;   // the stretches' median speeds, weighted by their length; 0 standing
  double duration_s = 0;  // of the stretches, s
  int stretches = 0;
  std::optional<ParameterEstimate> road_delay;  // fitted, at speed
  double mismatch = 1;                          // the fit's (Adequacy::mismatch)
  bool adequate = true;
};

// A second minimum the data cannot tell from the best one.
struct Ambiguity {
  double cost = 0;
  std::vector<double> values;  // in the order of CalibrationSummary::parameters
};

struct CalibrationSummary {
  // "modal": fitted to the identified modes (Calibrate); "spectral": to the record's
  // cross-spectra (spectral_calibration.h).
  std::string method = "modal";
  Vehicle fitted;       // the nominal vehicle with the fitted values
  SensorLayout layout;  // where the modes' shapes were identified
  std::vector<ParameterEstimate> parameters;
  Eigen::MatrixXd correlation;  // of the estimates (parameters x parameters)
  std::vector<ModeFit> modes;   // every identified mode, by frequency
  double cost = 0;              // 1/2 sum of squared weighted residuals at the solution
  int residuals = 0;
  // The covariance is (J'J)^-1 times this: max(1, chi² / (residuals - unknowns)), so that
  // a fit worse than its weights claim widens the sigmas (eq. 4.2).
  double covariance_scale = 1;
  int iterations = 0;       // Levenberg-Marquardt iterations of the winning refinement
  std::string termination;  // Ceres' termination type and message
  int global_starts = 0;    // distinct starts refined
  int pairing_rounds = 0;
  // The record's length, s, and the Welch segments averaged: the spectral fit's (0 when
  // not known, as from modes alone).
  double record_duration_s = 0;
  int spectrum_segments = 0;
  // The spectral fit modelled a force across each suspension beside the road's inputs
  // (eq. 12.7 of docs/verdict.md): the linear model alone missed the record.
  bool suspension_forces = false;
  // Reweightings of the spectral fit's least squares (eq. 11.4 of docs/spectral_fit.md).
  int reweightings = 0;
  std::vector<Ambiguity> ambiguities;
  // The rear wheels' delay, s, when the spectral fit estimated it ("road_delay"; its
  // nominal the fit's start).
  std::optional<ParameterEstimate> road_delay;
  // The delay's spread over the record, s (its standard deviation), when the spectral
  // fit modelled it ("road_delay_spread"; eq. 11.15 of docs/spectral_fit.md).
  std::optional<ParameterEstimate> road_delay_spread;
  // Whether the fitted model explains the data; when not, the values carry no verdict.
  Adequacy adequacy;
  // A record whose speed varies: the fit at each speed, in increasing speed; the values
  // above are their combination (docs/spectral_fit.md §4).
  std::vector<SpeedFit> speeds;

  const ParameterEstimate* Find(const std::string& name) const;
  // The per-corner table (k +- sigma, c +- sigma) and the mode fit.
  std::string Report() const;
};

// Fits `nominal`'s per-corner springs and dampers (and the options' further values) to
// `modes`, identified at `layout` (in the order of the shapes' entries). Throws Error
// (bad input) for invalid options, vehicle or layout, and Error (computation) when the
// fit cannot be made: no body mode pairs with the model, fewer residuals than unknowns,
// or no start converges.
CalibrationSummary Calibrate(const Vehicle& nominal, const SensorLayout& layout,
                             const std::vector<IdentifiedMode>& modes,
                             const CalibrationOptions& options);

}  // namespace suspcal

#endif  // SUSPCAL_CALIBRATION_CALIBRATION_H_
