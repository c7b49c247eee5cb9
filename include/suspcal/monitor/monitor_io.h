// The monitor's files: references (one order or several) and test results as JSON.
#ifndef SUSPCAL_MONITOR_MONITOR_IO_H_
#define SUSPCAL_MONITOR_MONITOR_IO_H_

#include <string>
#include <vector>

#include "suspcal/monitor/change_location.h"
#include "suspcal/monitor/multi_order.h"
#include "suspcal/monitor/subspace_test.h"

namespace suspcal {

// A reference as a file, so that a recording is analysed once (docs/monitor.md §1):
// JSON with the format's version, the analysis settings and the matrices S, U1 and the
// reference's covariance, full precision; written whole or not at all. Reading it back
// gives the same tests to the last digit. Read throws Error (bad input) naming the file
// and the field for a missing or malformed field, a matrix of the wrong size or a value
// that is not finite.
void WriteMonitorReference(const std::string& path, const MonitorReference& reference);
MonitorReference ReadMonitorReference(const std::string& path);

// References of one recording at several orders (eq. 9.16) as one file:
// {"suspcal_monitor_references", "references": [each as WriteMonitorReference writes
// it]}, whole or not at all. Reading takes either kind of file (one reference gives
// one) and throws as ReadMonitorReference, naming the reference, and when the
// references' channels or rates differ.
void WriteMonitorReferences(const std::string& path,
                            const std::vector<MonitorReference>& references);
std::vector<MonitorReference> ReadMonitorReferences(const std::string& path);

// {"chi2", "dof", "covariance_dof", "p_value", "threshold", "alarm"} and, when `location`
// is given, "location_test" ("sensitivity" or "min-max"), "directional_side" ("loss" or
// "either"), "directional_threshold", "directional_alarm", "points_to" and "sensitivity":
// [{"part", "chi2", "p_value", "change"}] (with "separability" for the min-max test);
// whole or not at all.
void WriteMonitorResult(const std::string& path, const MonitorResult& result,
                        const ChangeLocation* location = nullptr);

// {"alarm", "directional_alarm" and "points_to" (with locations), "tests": [each test's
// WriteMonitorResult object with its "order"]}; whole or not at all.
void WriteJointMonitorResult(const std::string& path, const JointMonitorResult& joint);

}  // namespace suspcal

#endif  // SUSPCAL_MONITOR_MONITOR_IO_H_
