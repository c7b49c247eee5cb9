// The location tests' statistics without their p-values and the directional alarm
// (docs/monitor.md eqs. 9.8, 9.10), for studies that test many draws of one residual.
#ifndef SUSPCAL_MONITOR_INTERNAL_LOCATION_STATISTICS_H_
#define SUSPCAL_MONITOR_INTERNAL_LOCATION_STATISTICS_H_

#include <vector>

#include "suspcal/monitor/change_location.h"

namespace suspcal::internal {

// LocateChange's parts, by decreasing chi2, with chi2, change and separability set and
// p_value left at 1. Throws as LocateChange.
std::vector<PartSensitivity> LocationStatistics(const MonitorReference& reference,
                                                const MonitorResult& result,
                                                const ChangeModel& model,
                                                LocationTest test);

}  // namespace suspcal::internal

#endif  // SUSPCAL_MONITOR_INTERNAL_LOCATION_STATISTICS_H_
