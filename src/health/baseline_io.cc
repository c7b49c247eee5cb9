#include "suspcal/health/baseline_io.h"

#include <fmt/format.h>

#include <cmath>

#include "health/internal/parts.h"
#include "internal/json_io.h"
#include "suspcal/error.h"

namespace suspcal {

using internal::IsDamper;
using internal::kNumParts;
using internal::PartCorner;
using internal::PartOf;

void WriteBaseline(const std::string& path, const Baseline& b) {
  nlohmann::ordered_json doc;
  doc["vehicle"] = b.vehicle;
  doc["vehicles"] = b.vehicles;
  doc["false_alarm"] = b.false_alarm;
  doc["part_false_alarm"] = b.part_false_alarm;
  doc["z_threshold"] = b.z_threshold;
  doc["threshold_rule"] = b.threshold_rule;
  doc["normal_z_threshold"] = b.normal_z_threshold;
  for (int p = 0; p < kNumParts; ++p) {
    const PartBaseline& part = PartOf(b, p);
    doc["corners"][CornerName(PartCorner(p))][IsDamper(p) ? "damper" : "spring"] = {
        {"median", part.median},
        {"observed_spread", part.observed_spread},
        {"calibration_std", part.calibration_std},
        {"part_spread", part.part_spread}};
  }
  doc["sources"] = b.sources;
  doc["excluded"] = nlohmann::ordered_json::array();
  for (const Baseline::Excluded& e : b.excluded) {
    doc["excluded"].push_back({{"source", e.source}, {"reason", e.reason}});
  }
  internal::WriteJsonAtomically(path, doc, 2);
}

Baseline ReadBaseline(const std::string& path) {
  const nlohmann::json doc = internal::ParseJson(internal::ReadTextFile(path), path);
  internal::RequireObject(doc, "", path);
  Baseline b;
  b.vehicle = internal::RequireString(doc, "vehicle", "", path);
  b.vehicles = internal::RequireWholeNumber(doc, "vehicles", "", path, 1);
  b.false_alarm = internal::RequirePositive(doc, "false_alarm", "", path);
  b.part_false_alarm = internal::RequirePositive(doc, "part_false_alarm", "", path);
  b.z_threshold = internal::RequirePositive(doc, "z_threshold", "", path);
  b.threshold_rule = doc.contains("threshold_rule")
                         ? internal::RequireString(doc, "threshold_rule", "", path)
                         : "normal";
  b.normal_z_threshold =
      doc.contains("normal_z_threshold")
          ? internal::RequirePositive(doc, "normal_z_threshold", "", path)
          : b.z_threshold;
  if (!doc.contains("corners")) ThrowBadInput(path + ": corners is missing");
  for (int p = 0; p < kNumParts; ++p) {
    const std::string corner = CornerName(PartCorner(p));
    const char* kind = IsDamper(p) ? "damper" : "spring";
    const std::string where = fmt::format("corners.{}.{}", corner, kind);
    if (!doc["corners"].contains(corner) || !doc["corners"][corner].contains(kind)) {
      ThrowBadInput(fmt::format("{}: {} is missing", path, where));
    }
    const nlohmann::json& j = doc["corners"][corner][kind];
    PartBaseline& part = PartOf(b, p);
    part.median = internal::RequirePositive(j, "median", where, path);
    part.observed_spread = internal::RequireFinite(j, "observed_spread", where, path);
    part.calibration_std = internal::RequireFinite(j, "calibration_std", where, path);
    part.part_spread = internal::RequireFinite(j, "part_spread", where, path);
    if (part.observed_spread < 0 || part.calibration_std < 0 || part.part_spread < 0) {
      ThrowBadInput(fmt::format("{}: {} spreads must be >= 0", path, where));
    }
  }
  return b;
}

}  // namespace suspcal
