#include "suspcal/health/health.h"

#include <fmt/format.h>

#include <cmath>

#include "health/internal/verdict.h"
#include "internal/statistics.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/fault.h"

namespace suspcal {
namespace {

// The value column: k or c with its sigma when measured; a bound as an inequality; no
// sigma for a value the data did not determine or a fit that carries no verdict.
std::string ValueText(const ParameterEstimate& e, const PartHealth& h, bool verdict) {
  if (h.at_lower_bound) return fmt::format("<= {:.0f}", e.value);
  if (h.at_upper_bound) return fmt::format(">= {:.0f}", e.value);
  if (!h.determined || !verdict) return fmt::format("{:.0f}", e.value);
  return fmt::format("{:.0f} ± {:.0f}", e.value, e.std_dev);
}

std::string ChangeText(const PartHealth& h, bool verdict) {
  std::string text;
  if (h.at_lower_bound) {
    text = fmt::format("<= {:+.0f} % (lower bound)", 100 * h.change);
  } else if (h.at_upper_bound) {
    text = fmt::format(">= {:+.0f} % (upper bound)", 100 * h.change);
  } else if (!h.determined) {
    text = "not determined";
  } else if (!verdict) {
    text = fmt::format("{:+.1f} % (no verdict)", 100 * h.change);
  } else {
    text = fmt::format("{:+.1f} % ± {:.1f}", 100 * h.change, 100 * h.change_std);
    if (h.unresolved) text += " (unresolved)";
    if (h.above_reference) text += " (above reference)";
  }
  if (h.flagged) text += fmt::format("  FLAGGED (~{} % loss)", h.severity_percent);
  return text;
}

std::string PartsText(const HealthAssessment& a) {
  std::string out;
  for (Corner c : kAllCorners) {
    for (bool damper : {false, true}) {
      const PartHealth& h = damper ? a.corner(c).damper : a.corner(c).spring;
      if (!h.flagged) continue;
      out += fmt::format("{}{} {} (~{} % loss)", out.empty() ? "" : ", ", CornerName(c),
                         damper ? "damper" : "spring", h.severity_percent);
    }
  }
  return out;
}

// The flag threshold for `significance` normal standard deviations on a record of K
// Welch segments: the same tail of Student's t with the spectra's 2K / 1.056 degrees of
// freedom (eq. 12.8), so that a short record's heavier-tailed estimates do not flag
// more often.
double FlagThreshold(double significance, const CalibrationSummary& calibration) {
  if (calibration.spectrum_segments <= 0) return significance;
  const double tail = 0.5 * std::erfc(significance / std::sqrt(2.0));
  return internal::UpperStudentQuantile(tail, 2 * calibration.spectrum_segments / 1.056);
}

}  // namespace

const char* VerdictName(Verdict verdict) {
  switch (verdict) {
    case Verdict::kHealthy:
      return "healthy";
    case Verdict::kFaults:
      return "faults";
    case Verdict::kNoVerdict:
      return "no_verdict";
  }
  return "no_verdict";
}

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
  std::array<internal::PartReference, internal::kNumParts> references;
  for (int p = 0; p < internal::kNumParts; ++p) {
    const CornerParameters& nominal = reference.corner(internal::PartCorner(p));
    references[p].value = internal::IsDamper(p) ? nominal.damper_coefficient
                                                : nominal.spring_stiffness;
    references[p].z = FlagThreshold(options.significance, calibration);
  }
  return internal::AssessAgainst(calibration, references, options);
}

std::string HealthAssessment::Report(const CalibrationSummary& calibration) const {
  const bool carries = calibration.adequacy.adequate();
  std::string out =
      fmt::format("  {:<6} {:>18} {:<34} {:>16} {}\n", "corner", "spring k [N/m]",
                  "  change", "damper c [N s/m]", "  change");
  for (Corner c : kAllCorners) {
    const ParameterEstimate* k = calibration.Find(ParameterName(c, Part::kSpring));
    const ParameterEstimate* d = calibration.Find(ParameterName(c, Part::kDamper));
    const CornerHealth& h = corner(c);
    out += fmt::format("  {:<6} {:>18} {:<34} {:>16} {}\n", CornerName(c),
                       ValueText(*k, h.spring, carries), "  " + ChangeText(h.spring, carries),
                       ValueText(*d, h.damper, carries), "  " + ChangeText(h.damper, carries));
  }
  return out;
}

std::string HealthAssessment::VerdictReport() const {
  std::string out;
  switch (verdict) {
    case Verdict::kHealthy:
      out = "Verdict: healthy: no part flagged, and every part measured well enough to "
            "tell.\n";
      break;
    case Verdict::kFaults:
      out = "Verdict: faults: " + PartsText(*this) + ".\n";
      if (!reasons.empty()) out += "Not judged:\n";
      break;
    case Verdict::kNoVerdict:
      out = "Verdict: none (cannot tell): no part is flagged, because\n";
      break;
  }
  for (const AdequacyFinding& r : reasons) out += "  - " + r.message + "\n";
  if (!advice.empty()) out += "To get a verdict, try:\n";
  for (const std::string& a : advice) out += "  - " + a + "\n";
  return out;
}

}  // namespace suspcal
