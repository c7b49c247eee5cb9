// Fault flags from a calibration: each corner's damper and spring against a reference
// (the vehicle file's nominal values). docs/calibration.md §6.
#ifndef SUSPCAL_HEALTH_HEALTH_H_
#define SUSPCAL_HEALTH_HEALTH_H_

#include <array>
#include <string>

#include "suspcal/calibration/calibration.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

struct HealthOptions {
  // A part is flagged when its loss exceeds both `significance` standard deviations of
  // its change and `min_loss` (eq. 6.2), or when the fit put it on its lower bound with
  // a loss of at least `min_loss` there: the data want it lower still (eq. 6.3). A value
  // the data did not determine is never flagged.
  double significance = 3.0;
  double min_loss = 0.15;  // relative, in (0, 1)

  bool IsValid(std::string* error) const;
};

// The study's fault levels, as losses: the severity of a flagged part is the nearest.
inline constexpr std::array<double, 3> kSeverityLevels = {0.25, 0.50, 0.80};
// The level nearest to a relative loss, in percent (25, 50 or 80).
int NearestSeverityPercent(double loss);

struct PartHealth {
  double change = 0;            // estimate / reference - 1 (eq. 6.1)
  double change_std = 0;        // its standard deviation, sigma(estimate) / reference
  bool determined = true;       // false when the data did not determine the estimate
  bool at_lower_bound = false;  // the estimate sits on the fit's lower bound
  bool flagged = false;
  int severity_percent = 0;  // 25, 50 or 80 when flagged, else 0
};

struct CornerHealth {
  PartHealth damper;
  PartHealth spring;
};

struct HealthAssessment {
  std::array<CornerHealth, kNumCorners> corners;

  const CornerHealth& corner(Corner c) const { return corners[Index(c)]; }
  bool AnyFlagged() const;
  // The per-corner table: k +- sigma, c +- sigma, change and flag of each part.
  std::string Report(const CalibrationSummary& calibration) const;
};

// Compares `calibration`'s per-corner springs and dampers with `reference`'s. Throws
// Error (bad input) for invalid options or a calibration without those estimates.
HealthAssessment AssessHealth(const CalibrationSummary& calibration,
                              const Vehicle& reference, const HealthOptions& options);

}  // namespace suspcal

#endif  // SUSPCAL_HEALTH_HEALTH_H_
