#include "suspcal/health.h"

#include <fmt/format.h>

#include <cmath>

#include "suspcal/error.h"

namespace suspcal {
namespace {

std::string PartName(Corner c, bool damper) {
  return std::string(CornerName(c)) + (damper ? ".damper_coefficient" : ".spring_stiffness");
}

int NearestSeverity(double loss) {
  double best = kSeverityLevels[0];
  for (double level : kSeverityLevels) {
    if (std::abs(loss - level) < std::abs(loss - best)) best = level;
  }
  return static_cast<int>(std::lround(100 * best));
}

PartHealth Assess(const ParameterEstimate& estimate, double reference,
                  const HealthOptions& options) {
  PartHealth h;
  h.change = estimate.value / reference - 1;
  h.change_std = estimate.std_dev / reference;
  h.determined = estimate.determined;
  const double loss = -h.change;
  h.flagged = h.determined && loss >= options.min_loss &&
              loss >= options.significance * h.change_std;
  if (h.flagged) h.severity_percent = NearestSeverity(loss);
  return h;
}

std::string ChangeText(const PartHealth& h) {
  if (!h.determined) return "not determined";
  std::string text = fmt::format("{:+.1f} % ± {:.1f}", 100 * h.change, 100 * h.change_std);
  if (h.flagged) text += fmt::format("  FLAGGED (~{} % loss)", h.severity_percent);
  return text;
}

}  // namespace

bool HealthOptions::IsValid(std::string* error) const {
  if (significance >= 0 && min_loss > 0 && min_loss < 1) return true;
  if (error != nullptr) {
    *error = fmt::format("significance must be >= 0 and 0 < min_loss < 1, got {:g} and {:g}",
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

HealthAssessment AssessHealth(const CalibrationSummary& calibration, const Vehicle& reference,
                              const HealthOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("invalid health options: " + error);
  HealthAssessment out;
  for (Corner c : kAllCorners) {
    for (bool damper : {true, false}) {
      const ParameterEstimate* p = calibration.Find(PartName(c, damper));
      if (p == nullptr) ThrowBadInput("the calibration has no " + PartName(c, damper));
      const CornerParameters& ref = reference.corner(c);
      PartHealth& h = damper ? out.corners[Index(c)].damper : out.corners[Index(c)].spring;
      h = Assess(*p, damper ? ref.damper_coefficient : ref.spring_stiffness, options);
    }
  }
  return out;
}

std::string HealthAssessment::Report(const CalibrationSummary& calibration) const {
  std::string out = fmt::format("  {:<6} {:>18} {:<34} {:>16} {}\n", "corner",
                                "spring k [N/m]", "  change", "damper c [N s/m]", "  change");
  for (Corner c : kAllCorners) {
    const ParameterEstimate* k = calibration.Find(PartName(c, false));
    const ParameterEstimate* d = calibration.Find(PartName(c, true));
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
