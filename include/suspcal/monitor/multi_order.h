// Tests of one record at several orders with a joint false-alarm rate (docs/monitor.md
// eq. 9.16).
#ifndef SUSPCAL_MONITOR_MULTI_ORDER_H_
#define SUSPCAL_MONITOR_MULTI_ORDER_H_

#include <string>
#include <vector>

#include "suspcal/monitor/change_location.h"
#include "suspcal/monitor/subspace_test.h"

namespace suspcal {

// Tests of one record at several orders, each against a reference of one recording at
// its order (docs/monitor.md eq. 9.16): each order's null vectors hold other faults.
// Each test is run at JointFalseAlarm(false_alarm, tests) = 1 - (1 - false_alarm)^(1 /
// tests), so that on a healthy record any of them alarms with probability at most
// `false_alarm` (Šidák), for the test of eq. 9.5 and for the directional alarm alike.
// Throws Error (bad input) for a rate outside (0, 1) or no test.
double JointFalseAlarm(double false_alarm, int tests);

struct JointMonitorResult {
  std::vector<int> orders;                // of the tests
  std::vector<MonitorResult> tests;       // each at JointFalseAlarm
  std::vector<ChangeLocation> locations;  // each test's, or none without the model
  bool alarm = false;                     // a test's (eq. 9.5)
  bool directional_alarm = false;         // a test's directional alarm (eq. 9.15)
  // The part that raised a directional alarm with the smallest p-value; else, when a
  // test alarms, the part that explains the residual best in the test of the smallest
  // p-value; else "".
  std::string points_to;
};

// The joint verdict of tests made at JointFalseAlarm. Throws Error (bad input) for no
// tests, orders not one per test, or locations neither none nor one per test.
JointMonitorResult CombineTests(std::vector<int> orders, std::vector<MonitorResult> tests,
                                std::vector<ChangeLocation> locations);

}  // namespace suspcal

#endif  // SUSPCAL_MONITOR_MULTI_ORDER_H_
