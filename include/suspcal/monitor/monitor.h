// The monitor as one call: a recording tested against a healthy reference at one order
// or several (docs/monitor.md eq. 9.16), with the model's shift for a speed change taken
// out (eq. 9.9) and the change located at a corner's part (eqs. 9.7-9.15) when a vehicle
// model is given. The pieces are in the headers included here.
#ifndef SUSPCAL_MONITOR_MONITOR_H_
#define SUSPCAL_MONITOR_MONITOR_H_

#include <optional>
#include <string>
#include <vector>

#include "suspcal/monitor/change_location.h"
#include "suspcal/monitor/distributions.h"
#include "suspcal/monitor/monitor_io.h"
#include "suspcal/monitor/multi_order.h"
#include "suspcal/monitor/speed_shift.h"
#include "suspcal/monitor/subspace_test.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// The options of the test at each of `orders`, `base` otherwise, each at
// JointFalseAlarm(base.false_alarm, orders.size()). Throws Error (bad input) for a
// false-alarm rate outside (0, 1); the tests validate the rest.
std::vector<MonitorOptions> MonitorOptionsAtOrders(const MonitorOptions& base,
                                                   const std::vector<int>& orders);

// The references of one healthy recording, one for each of `options` (as
// MonitorOptionsAtOrders gives them).
std::vector<MonitorReference> BuildMonitorReferences(
    const std::string& path, const std::vector<MonitorOptions>& options);

// The vehicle model of the location tests and of the speed shift.
struct MonitorModel {
  Vehicle vehicle;
  SensorLayout layout;         // names and places the recordings' channels, in any order
  double speed_m_s = 0;            // of the tested record, m/s
  double reference_speed_m_s = 0;  // of the reference, m/s; the shift is taken out when
                               // it differs from `speed`
  LocationTest test = LocationTest::kSensitivity;
  AlarmSide side = AlarmSide::kLoss;

  bool IsValid(std::string* error) const;
};

// One order's test of the record.
struct OrderTest {
  int order = 0;
  MonitorResult result;  // with the speed shift taken out when there is one
  // chi2 before the speed shift was taken out; NaN without a shift.
  double unshifted_chi2 = 0;
  std::optional<ChangeLocation> location;  // with a model
};

struct MonitorSummary {
  std::vector<OrderTest> tests;  // one per reference, in their order
  JointMonitorResult joint;      // their joint verdict (of the one test for one)
  double false_alarm = 0;        // the joint rate
};

// Tests the recording at `path` against each of `references` (their analysis; `options`
// as MonitorOptionsAtOrders gives them, one per reference), with `model` when not null.
// Throws Error (bad input) as TestRecording, LocateChange and SpeedShift do, and for
// options not one per reference.
MonitorSummary MonitorRecording(const std::vector<MonitorReference>& references,
                                const std::string& path,
                                const std::vector<MonitorOptions>& options,
                                const MonitorModel* model, double false_alarm);

}  // namespace suspcal

#endif  // SUSPCAL_MONITOR_MONITOR_H_
