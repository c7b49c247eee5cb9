#include "health/internal/verdict.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "suspcal/error.h"
#include "suspcal/vehicle/fault.h"

namespace suspcal::internal {
namespace {

const ParameterEstimate& EstimateOf(const CalibrationSummary& calibration, int p,
                                    int* index) {
  const std::string name =
      ParameterName(PartCorner(p), IsDamper(p) ? Part::kDamper : Part::kSpring);
  for (size_t k = 0; k < calibration.parameters.size(); ++k) {
    if (calibration.parameters[k].name != name) continue;
    *index = static_cast<int>(k);
    return calibration.parameters[k];
  }
  ThrowBadInput("the calibration has no " + name);
}

// Part p at `value` (its estimate, or an ambiguity's value), with the estimate's sigma
// and status (eqs. 6.2, 6.3, 12.5).
PartHealth Assess(double value, const ParameterEstimate& estimate,
                  const PartReference& reference, const HealthOptions& options) {
  PartHealth h;
  h.change = value / reference.value - 1;
  h.estimate_std = estimate.std_dev / reference.value;
  h.change_std = std::hypot(reference.spread, h.estimate_std);
  h.determined = estimate.determined;
  h.at_lower_bound = estimate.at_lower_bound;
  h.at_upper_bound = estimate.at_bound && !estimate.at_lower_bound;
  const double loss = -h.change;
  // On the lower bound sigma says little (the bound, not the data, stops the fit), so
  // the loss there suffices (eq. 6.3).
  h.flagged = h.determined && !h.at_upper_bound && loss >= options.min_loss &&
              (h.at_lower_bound || loss >= reference.z * h.change_std);
  h.unresolved = h.determined && !h.flagged && !h.at_lower_bound && !h.at_upper_bound &&
                 reference.z * h.estimate_std > options.min_loss;
  h.above_reference = h.determined && !h.at_upper_bound && -loss >= options.min_loss &&
                     -loss >= reference.z * h.change_std;
  if (h.flagged) h.severity_percent = NearestSeverityPercent(loss);
  return h;
}

PartHealth& PartIn(HealthAssessment& out, int p) {
  CornerHealth& corner = out.corners[Index(PartCorner(p))];
  return IsDamper(p) ? corner.damper : corner.spring;
}
const PartHealth& PartIn(const HealthAssessment& out, int p) {
  const CornerHealth& corner = out.corners[Index(PartCorner(p))];
  return IsDamper(p) ? corner.damper : corner.spring;
}

// The finding of an unjudged part: one the data did not determine, one above its
// reference, or one too uncertain, naming the record length that would resolve it.
AdequacyFinding UnjudgedFinding(const PartHealth& h, const PartReference& reference,
                                const CalibrationSummary& calibration,
                                const HealthOptions& options, int p) {
  if (!h.determined) {
    return {"undetermined", PartLabel(p) + " is not determined by the data"};
  }
  // sigma shrinks as 1 / sqrt(length): the factor that brings z sigma to min_loss.
  const double factor = std::pow(reference.z * h.estimate_std / options.min_loss, 2);
  const std::string needed =
      calibration.record_duration_s > 0
          ? fmt::format("a record of about {:.0f} s would",
                        factor * calibration.record_duration_s)
          : fmt::format("a record about {:.1f} times as long would", factor);
  if (h.above_reference) {
    return {"above_reference",
            fmt::format("{} is {:+.1f} % ± {:.1f} above its reference: parts do not gain "
                        "with wear, so the reference (the vehicle file, its masses) is "
                        "not this car's",
                        PartLabel(p), 100 * h.change, 100 * h.change_std)};
  }
  return {"unresolved",
          fmt::format("{} is {:+.1f} % ± {:.1f}: too uncertain to tell a {:.0f} % loss "
                      "at {:.1f} σ from none; {}",
                      PartLabel(p), 100 * h.change, 100 * h.estimate_std,
                      100 * options.min_loss, reference.z, needed)};
}

// Whether the ambiguity's values would flag other parts than the estimates do.
bool ChangesTheFlags(const CalibrationSummary& calibration, const Ambiguity& ambiguity,
                     const std::array<PartReference, kNumParts>& references,
                     const HealthOptions& options, const HealthAssessment& out) {
  for (int p = 0; p < kNumParts; ++p) {
    int index = 0;
    const ParameterEstimate& e = EstimateOf(calibration, p, &index);
    const bool flagged =
        Assess(ambiguity.values[index], e, references[p], options).flagged;
    if (flagged != PartIn(out, p).flagged) return true;
  }
  return false;
}

void AddAdvice(const std::string& advice, HealthAssessment* out) {
  if (std::find(out->advice.begin(), out->advice.end(), advice) == out->advice.end())
    out->advice.push_back(advice);
}

// What to try for each reason (docs/verdict.md §3).
void Advise(HealthAssessment* out) {
  for (const AdequacyFinding& r : out->reasons) {
    if (r.reason == "model_mismatch" || r.reason == "band_misfit" ||
        r.reason == "channel_misfit") {
      AddAdvice(
          "give the road speed (--speed or --input-delay) for a record made on the road",
          out);
      AddAdvice(
          "check that the vehicle file is this car's (--free-masses when its load is not "
          "known) and that the layout names each channel's corner (a channel on the "
          "wrong corner misfits)",
          out);
    } else if (r.reason == "above_reference") {
      AddAdvice(
          "check that the vehicle file is this car's: a load other than its masses moves "
          "every spring and damper (--free-masses fits the masses)",
          out);
    } else if (r.reason == "at_bound") {
      AddAdvice(
          "check the vehicle file: the model reached a bound it cannot pass "
          "(--free-masses when the load is not known; --lower and --upper set the bounds)",
          out);
    } else if (r.reason == "not_converged" || r.reason == "ambiguous") {
      AddAdvice("a longer record, or more global starts (--global-runs)", out);
    } else if (r.reason == "undetermined" || r.reason == "unresolved") {
      AddAdvice("a longer record (sigma shrinks as 1/sqrt(length))", out);
      AddAdvice(
          "give the road speed (--speed) for a record made on the road: it adds the "
          "front-to-rear delay's information",
          out);
    }
  }
}

}  // namespace

HealthAssessment AssessAgainst(const CalibrationSummary& calibration,
                               const std::array<PartReference, kNumParts>& references,
                               const HealthOptions& options) {
  HealthAssessment out;
  for (int p = 0; p < kNumParts; ++p) {
    int index = 0;
    const ParameterEstimate& e = EstimateOf(calibration, p, &index);
    PartIn(out, p) = Assess(e.value, e, references[p], options);
  }
  if (!calibration.adequacy.adequate()) {
    out.reasons = calibration.adequacy.findings;
  } else {
    for (int p = 0; p < kNumParts; ++p) {
      const PartHealth& h = PartIn(out, p);
      if (!h.judged())  // at an upper bound it is already an adequacy finding
        out.reasons.push_back(
            UnjudgedFinding(h, references[p], calibration, options, p));
    }
    for (const Ambiguity& a : calibration.ambiguities) {
      if (!ChangesTheFlags(calibration, a, references, options, out)) continue;
      out.reasons.push_back(
          {"ambiguous",
           fmt::format("a second minimum of the fit, chi² {:.2f} above the best, flags "
                       "other parts: the data do not choose between them",
                       2 * (a.cost - calibration.cost))});
      break;
    }
  }
  // Every reason but an unjudged part's leaves the car's state open: nothing is flagged.
  const bool blocked = std::any_of(out.reasons.begin(), out.reasons.end(), [](auto& r) {
    return r.reason != "undetermined" && r.reason != "unresolved";
  });
  if (blocked) {
    for (int p = 0; p < kNumParts; ++p) {
      PartIn(out, p).flagged = false;
      PartIn(out, p).severity_percent = 0;
    }
  }
  out.verdict = out.AnyFlagged()        ? Verdict::kFaults
                : out.reasons.empty()   ? Verdict::kHealthy
                                        : Verdict::kNoVerdict;
  Advise(&out);
  return out;
}

}  // namespace suspcal::internal
