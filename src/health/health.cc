#include "suspcal/health/health.h"

#include <fmt/format.h>

#include <cmath>

#include "internal/json_io.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/fault.h"

namespace suspcal {
namespace {

PartHealth Assess(const ParameterEstimate& estimate, double reference,
                  const HealthOptions& options) {
  PartHealth h;
  h.change = estimate.value / reference - 1;
  h.change_std = estimate.std_dev / reference;
  h.determined = estimate.determined;
  h.at_lower_bound = estimate.at_lower_bound;
  const double loss = -h.change;
  // Only a determined value is flagged: with the pitch mode missing, say, the rear values
  // wander to a bound that the data do not ask for. On the lower bound sigma says little
  // (the bound, not the data, stops the fit), so the loss there suffices (eq. 6.3).
  h.flagged = h.determined && loss >= options.min_loss &&
              (h.at_lower_bound || loss >= options.significance * h.change_std);
  if (h.flagged) h.severity_percent = NearestSeverityPercent(loss);
  return h;
}

std::string ChangeText(const PartHealth& h) {
  std::string text;
  if (h.at_lower_bound) {
    text = fmt::format("{:+.1f} % (lower bound)", 100 * h.change);
  } else if (!h.determined) {
    text = "not determined";
  } else {
    text = fmt::format("{:+.1f} % ± {:.1f}", 100 * h.change, 100 * h.change_std);
  }
  if (h.flagged) text += fmt::format("  FLAGGED (~{} % loss)", h.severity_percent);
  return text;
}

// A number, or null when it is not finite (an undetermined value's sigma).
}  // namespace

int NearestSeverityPercent(double loss) {
  double best = kSeverityLevels[0];
  for (double level : kSeverityLevels) {
    if (std::abs(loss - level) < std::abs(loss - best)) best = level;
  }
  return static_cast<int>(std::lround(100 * best));
}

bool HealthOptions::IsValid(std::string* error) const {
  if (significance >= 0 && min_loss > 0 && min_loss < 1) return true;
  if (error != nullptr) {
    *error =
        fmt::format("significance must be >= 0 and 0 < min_loss < 1, got {:g} and {:g}",
                    significance, min_loss);
  }
  return false;
}

bool HealthAssessment::AnyFlagged() const {
  for (const CornerHealth& c : corners) {
    if (c.damper.flagged || c.spring.flagged) return true;
  }
  return false;
}

HealthAssessment AssessHealth(const CalibrationSummary& calibration,
                              const Vehicle& reference, const HealthOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("invalid health options: " + error);
  HealthAssessment out;
  for (Corner c : kAllCorners) {
    for (bool damper : {true, false}) {
      const std::string name = ParameterName(c, damper ? Part::kDamper : Part::kSpring);
      const ParameterEstimate* p = calibration.Find(name);
      if (p == nullptr) ThrowBadInput("the calibration has no " + name);
      const CornerParameters& ref = reference.corner(c);
      PartHealth& h =
          damper ? out.corners[Index(c)].damper : out.corners[Index(c)].spring;
      h = Assess(*p, damper ? ref.damper_coefficient : ref.spring_stiffness, options);
    }
  }
  return out;
}

std::string HealthAssessment::Report(const CalibrationSummary& calibration) const {
  std::string out =
      fmt::format("  {:<6} {:>18} {:<34} {:>16} {}\n", "corner", "spring k [N/m]",
                  "  change", "damper c [N s/m]", "  change");
  for (Corner c : kAllCorners) {
    const ParameterEstimate* k = calibration.Find(ParameterName(c, Part::kSpring));
    const ParameterEstimate* d = calibration.Find(ParameterName(c, Part::kDamper));
    const CornerHealth& h = corner(c);
    out += fmt::format("  {:<6} {:>18} {:<34} {:>16} {}\n", CornerName(c),
                       fmt::format("{:.0f} ± {:.0f}", k->value, k->std_dev),
                       "  " + ChangeText(h.spring),
                       fmt::format("{:.0f} ± {:.0f}", d->value, d->std_dev),
                       "  " + ChangeText(h.damper));
  }
  return out;
}

}  // namespace suspcal
