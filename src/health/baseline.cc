#include "suspcal/health/baseline.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "health/internal/parts.h"
#include "health/internal/verdict.h"
#include "internal/json_io.h"
#include "internal/statistics.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/fault.h"

namespace suspcal {
namespace {

using internal::IsDamper;
using internal::kNumParts;
using internal::PartCorner;
using internal::PartLabel;
using internal::PartOf;
using internal::StdOf;
using internal::ValueOf;

constexpr double kInf = std::numeric_limits<double>::infinity();
using internal::Median;
using internal::RobustStd;  // eq. 8.1

// Root mean square deviation from `centre` (eq. 8.1b).
double RmsDeviation(const std::vector<double>& v, double centre) {
  double sum = 0;
  for (double x : v) sum += (x - centre) * (x - centre);
  return std::sqrt(sum / static_cast<double>(v.size()));
}

// How the observed spread of a part is measured: robustly, on all calibrations, to find
// the outliers (eq. 8.1); as a standard deviation, on those kept (eq. 8.1b).
enum class SpreadMeasure { kRobust, kStandardDeviation };

// The part statistics of the calibrations `used` (eqs. 8.1-8.3).
void ComputeParts(const std::vector<const CalibrationRecord*>& used,
                  SpreadMeasure measure, Baseline* b) {
  for (int p = 0; p < kNumParts; ++p) {
    std::vector<double> values, sigmas;
    for (const CalibrationRecord* r : used) values.push_back(ValueOf(*r, p));
    PartBaseline& part = PartOf(*b, p);
    part.median = Median(values);
    std::vector<double> relative;
    for (const CalibrationRecord* r : used) {
      relative.push_back(ValueOf(*r, p) / part.median - 1);
      sigmas.push_back(StdOf(*r, p) / part.median);
    }
    part.observed_spread = measure == SpreadMeasure::kRobust
                               ? RobustStd(relative, 0.0)
                               : RmsDeviation(relative, 0.0);
    part.calibration_std = Median(sigmas);
    part.part_spread =
        std::sqrt(std::max(0.0, part.observed_spread * part.observed_spread -
                                    part.calibration_std * part.calibration_std));
  }
}

// The reason a calibration is an outlier of the fleet statistics `b` (eq. 8.2), or "".
std::string OutlierReason(const CalibrationRecord& r, const Baseline& b,
                          double outlier_z) {
  for (int p = 0; p < kNumParts; ++p) {
    if (!std::isfinite(StdOf(r, p))) return PartLabel(p) + " was not determined";
  }
  for (int p = 0; p < kNumParts; ++p) {
    const PartBaseline& part = PartOf(b, p);
    if (part.observed_spread <= 0) continue;
    const double change = ValueOf(r, p) / part.median - 1;
    const double z = change / part.observed_spread;
    if (std::abs(z) > outlier_z) {
      return fmt::format("{} {:+.1f} % from the fleet median (robust z = {:.1f})",
                         PartLabel(p), 100 * change, z);
    }
  }
  return "";
}

// Why a calibration reached no verdict ("" when it did, or predates verdicts).
std::string NoVerdictReason(const CalibrationRecord& r) {
  if (r.verdict != "no_verdict") return "";
  return "no verdict" + (r.reasons.empty() ? std::string() : ": " + r.reasons[0].message);
}

// The largest loss z of a calibration over its determined parts, against `b` (eq. 8.5
// without min_loss): how far its worst part lies below the fleet.
double LargestLossZ(const CalibrationRecord& r, const Baseline& b) {
  double largest = -kInf;
  for (int p = 0; p < kNumParts; ++p) {
    if (!std::isfinite(StdOf(r, p))) continue;
    const PartBaseline& part = PartOf(b, p);
    const double relative_sigma = StdOf(r, p) / part.median;
    const double change_std =
        std::sqrt(part.part_spread * part.part_spread + relative_sigma * relative_sigma);
    largest = std::max(largest, -(ValueOf(r, p) / part.median - 1) / change_std);
  }
  return largest;
}

// eq. 8.4b: the (1 - false_alarm) quantile of the fleet's own largest loss z, the order
// statistic of rank ceil((1 - false_alarm)(N + 1)) (at most N, given N >= 1 /
// false_alarm).
double FleetQuantileThreshold(const std::vector<const CalibrationRecord*>& used,
                              const Baseline& b, double false_alarm) {
  std::vector<double> largest;
  for (const CalibrationRecord* r : used) largest.push_back(LargestLossZ(*r, b));
  std::sort(largest.begin(), largest.end());
  const int n = static_cast<int>(largest.size());
  const int rank =
      std::min(n, static_cast<int>(std::ceil((1 - false_alarm) * (n + 1) - 1e-9)));
  return largest[rank - 1];
}

}  // namespace

int BaselineOptions::MinimumVehicles() const {
  if (!(false_alarm >= 1e-6)) return std::numeric_limits<int>::max();
  return std::max(min_vehicles, static_cast<int>(std::ceil(1 / false_alarm - 1e-9)));
}

bool BaselineOptions::IsValid(std::string* error) const {
  if (false_alarm > 0 && false_alarm < 0.5 && outlier_z > 0 && min_vehicles >= 3)
    return true;
  if (error != nullptr) {
    *error = fmt::format(
        "false_alarm must be in (0, 0.5), outlier_z > 0 and min_vehicles >= 3, got {:g}, "
        "{:g} "
        "and {}",
        false_alarm, outlier_z, min_vehicles);
  }
  return false;
}

Baseline BuildBaseline(const std::vector<CalibrationRecord>& calibrations,
                       const BaselineOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("invalid baseline options: " + error);
  if (calibrations.empty()) ThrowBadInput("a baseline needs calibrations, got none");
  Baseline b;
  b.vehicle = calibrations.front().vehicle;
  for (const CalibrationRecord& r : calibrations) {
    if (r.vehicle != b.vehicle) {
      ThrowBadInput(
          fmt::format("{} is a calibration of {}, {} one of {}: a baseline is for one "
                      "vehicle model",
                      r.source, r.vehicle, calibrations.front().source, b.vehicle));
    }
  }
  // One pass (eq. 8.2): the median and MAD of all calibrations are robust to the
  // outliers themselves; repeating the pass on the remainder would shrink the spread and
  // cut into healthy vehicles.
  // A calibration that reached no verdict says nothing of the fleet.
  std::vector<std::string> reasons(calibrations.size());
  std::vector<const CalibrationRecord*> all;
  for (size_t k = 0; k < calibrations.size(); ++k) {
    reasons[k] = NoVerdictReason(calibrations[k]);
    if (reasons[k].empty()) all.push_back(&calibrations[k]);
  }
  if (all.empty()) {
    ThrowBadInput(fmt::format("none of the {} calibrations reached a verdict; {}: {}",
                              calibrations.size(), calibrations.front().source,
                              reasons.front()));
  }
  ComputeParts(all, SpreadMeasure::kRobust, &b);
  std::vector<bool> excluded(calibrations.size(), false);
  std::vector<const CalibrationRecord*> used;
  for (size_t k = 0; k < calibrations.size(); ++k) {
    if (reasons[k].empty())
      reasons[k] = OutlierReason(calibrations[k], b, options.outlier_z);
    excluded[k] = !reasons[k].empty();
    if (!excluded[k]) used.push_back(&calibrations[k]);
  }
  if (!used.empty()) ComputeParts(used, SpreadMeasure::kStandardDeviation, &b);
  for (size_t k = 0; k < calibrations.size(); ++k) {
    if (excluded[k]) {
      b.excluded.push_back({calibrations[k].source, reasons[k]});
    } else {
      b.sources.push_back(calibrations[k].source);
    }
  }
  b.vehicles = static_cast<int>(b.sources.size());
  const int needed = options.MinimumVehicles();
  if (b.vehicles < needed) {
    ThrowBadInput(fmt::format(
        "{} healthy vehicles remain ({} given, {} left out as outliers or without a "
        "verdict); a "
        "false-alarm rate of {:g} needs at least {}",
        b.vehicles, calibrations.size(), b.excluded.size(), options.false_alarm, needed));
  }
  b.false_alarm = options.false_alarm;
  b.part_false_alarm = 1 - std::pow(1 - options.false_alarm, 1.0 / kNumParts);
  b.normal_z_threshold = internal::UpperNormalQuantile(b.part_false_alarm);
  if (options.fleet_quantile) {
    b.z_threshold = FleetQuantileThreshold(used, b, options.false_alarm);
    b.threshold_rule = "fleet quantile";
    if (!(b.z_threshold > 0)) {
      ThrowComputation(fmt::format(
          "the fleet's {:g} quantile of its largest loss z is {:.2f}, not a usable "
          "threshold; use the normal threshold",
          1 - options.false_alarm, b.z_threshold));
    }
  } else {
    b.z_threshold = b.normal_z_threshold;
    b.threshold_rule = "normal";
  }
  return b;
}

std::string Baseline::Report() const {
  std::string out = fmt::format(
      "Baseline of {} from {} vehicles: false-alarm rate {:g} per vehicle, threshold z = "
      "{:.2f} ({}; the normal one for {:.4g} per part: {:.2f})\n  {:<10} {:>12} {:>10} "
      "{:>10} {:>10}\n",
      vehicle, vehicles, false_alarm, z_threshold, threshold_rule, part_false_alarm,
      normal_z_threshold, "part", "median", "observed", "calib.", "parts");
  for (int p = 0; p < kNumParts; ++p) {
    const PartBaseline& part = PartOf(*this, p);
    out += fmt::format("  {:<10} {:>12.1f} {:>9.1f}% {:>9.1f}% {:>9.1f}%\n", PartLabel(p),
                       part.median, 100 * part.observed_spread,
                       100 * part.calibration_std, 100 * part.part_spread);
  }
  for (const Excluded& e : excluded)
    out += "  left out " + e.source + ": " + e.reason + "\n";
  return out;
}

HealthAssessment AssessHealthAgainstBaseline(const CalibrationSummary& calibration,
                                             const Baseline& baseline,
                                             const HealthOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("invalid health options: " + error);
  if (calibration.fitted.name != baseline.vehicle) {
    ThrowBadInput(fmt::format("the baseline is of {}, the calibration of {}",
                              baseline.vehicle, calibration.fitted.name));
  }
  std::array<internal::PartReference, kNumParts> references;
  for (int p = 0; p < kNumParts; ++p) {
    const PartBaseline& part = PartOf(baseline, p);
    references[p] = {part.median, part.part_spread, baseline.z_threshold};
  }
  return internal::AssessAgainst(calibration, references, options);
}

}  // namespace suspcal
