// The eight corner parts of a baseline by index: the dampers FL..RR (0-3), then the
// springs (4-7); shared by the baseline's fit and its file.
#ifndef SUSPCAL_HEALTH_INTERNAL_PARTS_H_
#define SUSPCAL_HEALTH_INTERNAL_PARTS_H_

#include <fmt/format.h>

#include <string>

#include "suspcal/health/baseline.h"

namespace suspcal::internal {

inline constexpr int kNumParts = 2 * kNumCorners;  // damper and spring of each corner

// Part p: the damper (p < 4) or the spring (p >= 4) of corner p % 4.
inline Corner PartCorner(int p) { return kAllCorners[p % kNumCorners]; }
inline bool IsDamper(int p) { return p < kNumCorners; }
inline std::string PartLabel(int p) {
  return fmt::format("{} {}", CornerName(PartCorner(p)),
                     IsDamper(p) ? "damper" : "spring");
}
inline double ValueOf(const CalibrationRecord& r, int p) {
  const int c = Index(PartCorner(p));
  return IsDamper(p) ? r.damper_coefficient[c] : r.spring_stiffness[c];
}
inline double StdOf(const CalibrationRecord& r, int p) {
  const int c = Index(PartCorner(p));
  return IsDamper(p) ? r.damper_coefficient_std[c] : r.spring_stiffness_std[c];
}
inline PartBaseline& PartOf(Baseline& b, int p) {
  return IsDamper(p) ? b.dampers[Index(PartCorner(p))] : b.springs[Index(PartCorner(p))];
}
inline const PartBaseline& PartOf(const Baseline& b, int p) {
  return IsDamper(p) ? b.dampers[Index(PartCorner(p))] : b.springs[Index(PartCorner(p))];
}

}  // namespace suspcal::internal

#endif  // SUSPCAL_HEALTH_INTERNAL_PARTS_H_
