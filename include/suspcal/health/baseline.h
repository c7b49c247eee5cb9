// Fleet baselines: robust per-corner statistics of the calibrations of healthy vehicles
// of one model, with thresholds set for a false-alarm rate, and the health assessment of
// a new calibration against them. docs/fleet.md.
#ifndef SUSPCAL_HEALTH_BASELINE_H_
#define SUSPCAL_HEALTH_BASELINE_H_

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "suspcal/calibration/calibration.h"
#include "suspcal/health/calibration_io.h"
#include "suspcal/health/health.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

struct BaselineOptions {
  // Probability that a healthy vehicle gets at least one flag (eq. 8.4): each of its
  // eight parts is tested at 1 - (1 - false_alarm)^(1/8).
  double false_alarm = 0.01;
  // A vehicle with a part whose robust z-score (eq. 8.2) exceeds this in magnitude is an
  // outlier of the fleet (already faulty, or a bad calibration) and is left out.
  double outlier_z = 5.0;
  // At least max(min_vehicles, ceil(1 / false_alarm)) vehicles must remain.
  int min_vehicles = 10;
  // How the z threshold is set (eq. 8.4): from the fleet itself, the (1 - false_alarm)
  // quantile of its healthy vehicles' largest loss z over their parts; or from the
  // normal distribution with a Šidák split over the 8 parts (false: normal).
  bool fleet_quantile = true;

  bool IsValid(std::string* error) const;
  // max(min_vehicles, ceil(1 / false_alarm)): the fewest vehicles a baseline is built on.
  int MinimumVehicles() const;
};

// The fleet statistics of one part.
struct PartBaseline {
  double median = 0;  // of the estimates (SI)
  // The root mean square of estimate / median - 1 over the vehicles kept (eq. 8.1b).
  double observed_spread = 0;
  double calibration_std = 0;  // median relative sigma of the fleet's calibrations
  // The spread of the parts themselves: sqrt(max(0, observed² - calibration²)) (eq. 8.3).
  double part_spread = 0;
};

struct Baseline {
  std::string vehicle;
  int vehicles = 0;  // used
  double false_alarm = 0;
  double part_false_alarm = 0;  // per part (eq. 8.4)
  // The threshold used: the fleet's quantile (eq. 8.4b) or the normal one.
  double z_threshold = 0;
  double normal_z_threshold = 0;  // one-sided normal quantile of part_false_alarm
  std::string threshold_rule;     // "fleet quantile" or "normal"
  std::array<PartBaseline, kNumCorners> dampers, springs;
  std::vector<std::string> sources;  // the calibrations used
  struct Excluded {
    std::string source;
    std::string reason;
  };
  std::vector<Excluded> excluded;

  // A readable summary: per-part medians and spreads, the threshold, the outliers.
  std::string Report() const;
};

// Builds the baseline from calibrations of healthy vehicles of one model. Throws Error
// (bad input) when they name different vehicle models, or when too few vehicles remain
// for the asked false-alarm rate.
Baseline BuildBaseline(const std::vector<CalibrationRecord>& calibrations,
                       const BaselineOptions& options);

// Health against a baseline (eq. 8.5): change = estimate / median - 1 and
// z = change / sqrt(part_spread² + (sigma / median)²); a part is flagged when
// z < -z_threshold and its loss is at least options.min_loss (options.significance is
// not used: the baseline's threshold replaces it), or when it sits on the fit's lower
// bound with such a loss. Throws Error (bad input) when the baseline is of another
// vehicle model than the calibration.
HealthAssessment AssessHealthAgainstBaseline(const CalibrationSummary& calibration,
                                             const Baseline& baseline,
                                             const HealthOptions& options);

}  // namespace suspcal

#endif  // SUSPCAL_HEALTH_BASELINE_H_
