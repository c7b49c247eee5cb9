// Fault flags from a calibration: each corner's damper and spring against a reference
// (the vehicle file's nominal values), and the verdict on the car: healthy, faults, or
// none when the fit cannot carry one. docs/calibration.md §6, docs/verdict.md.
#ifndef SUSPCAL_HEALTH_HEALTH_H_
#define SUSPCAL_HEALTH_HEALTH_H_

#include <array>
#include <string>
#include <vector>

#include "suspcal/calibration/adequacy.h"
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
  double change = 0;      // estimate / reference - 1 (eq. 6.1)
  double change_std = 0;  // its standard deviation (with a baseline, the fleet's spread's too)
  // The estimate's own standard deviation, sigma(estimate) / reference: whether the
  // record resolves a loss of min_loss (eq. 12.5).
  double estimate_std = 0;
  bool determined = true;       // false when the data did not determine the estimate
  bool at_lower_bound = false;  // the estimate sits on the fit's lower bound
  bool at_upper_bound = false;  // ... on its upper bound
  // Determined and free of its upper bound, but too uncertain to tell a loss of
  // min_loss from none.
  bool unresolved = false;
  // Significantly above its reference by at least min_loss: parts do not gain with
  // wear, so the reference is not this car's (eq. 12.6).
  bool above_reference = false;
  bool flagged = false;
  int severity_percent = 0;  // 25, 50 or 80 when flagged, else 0

  // Whether this part's state is known: determined, off its upper bound, resolved.
  bool judged() const {
    return determined && !at_upper_bound && !unresolved && !above_reference;
  }
};

// What the calibration says of the car.
enum class Verdict {
  kHealthy,    // every part judged, none flagged
  kFaults,     // at least one part flagged (others may be unjudged: see the reasons)
  kNoVerdict,  // the fit cannot carry a verdict, or no part is flagged but some unjudged
};
// "healthy", "faults", "no_verdict".
const char* VerdictName(Verdict verdict);

struct CornerHealth {
  PartHealth damper;
  PartHealth spring;
};

struct HealthAssessment {
  std::array<CornerHealth, kNumCorners> corners;
  Verdict verdict = Verdict::kHealthy;
  // Why there is no verdict, or which parts a "faults" verdict leaves unjudged: the
  // fit's adequacy findings, and "undetermined", "unresolved", "above_reference" or
  // "ambiguous" ones.
  std::vector<AdequacyFinding> reasons;
  // What to try for a verdict, one suggestion each.
  std::vector<std::string> advice;

  const CornerHealth& corner(Corner c) const { return corners[Index(c)]; }
  bool AnyFlagged() const;
  // The per-corner table: k +- sigma, c +- sigma, change and flag of each part, each
  // value marked when it is not measured (at a bound, not determined, unresolved, or
  // from a fit that carries no verdict).
  std::string Report(const CalibrationSummary& calibration) const;
  // The verdict, its reasons and the advice, in plain words.
  std::string VerdictReport() const;
};

// Compares `calibration`'s per-corner springs and dampers with `reference`'s, and
// concludes a verdict: none when the fit failed its adequacy test (no part is flagged
// then), or when an unjudged part or an ambiguity leaves the car's state open. Throws
// Error (bad input) for invalid options or a calibration without those estimates.
HealthAssessment AssessHealth(const CalibrationSummary& calibration,
                              const Vehicle& reference, const HealthOptions& options);

}  // namespace suspcal

#endif  // SUSPCAL_HEALTH_HEALTH_H_
