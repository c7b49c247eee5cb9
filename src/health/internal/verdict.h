// A calibration's parts against per-part references, and the verdict on the car: shared
// by the assessment against nominal values and against a fleet baseline.
#ifndef SUSPCAL_HEALTH_INTERNAL_VERDICT_H_
#define SUSPCAL_HEALTH_INTERNAL_VERDICT_H_

#include <array>

#include "health/internal/parts.h"
#include "suspcal/calibration/calibration.h"
#include "suspcal/health/health.h"

namespace suspcal::internal {

// What one part is judged against.
struct PartReference {
  double value = 0;   // the reference value (SI)
  double spread = 0;  // relative spread of healthy parts about it (0 for nominal values)
  double z = 0;       // a loss is flagged beyond z standard deviations of its change
};

// Each part of `calibration` (in kNumParts order) against `references`, and the
// verdict (docs/verdict.md §2). Throws Error (bad input) for a calibration without a
// corner's spring or damper.
HealthAssessment AssessAgainst(const CalibrationSummary& calibration,
                               const std::array<PartReference, kNumParts>& references,
                               const HealthOptions& options);

}  // namespace suspcal::internal

#endif  // SUSPCAL_HEALTH_INTERNAL_VERDICT_H_
