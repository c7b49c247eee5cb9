#include "suspcal/monitor/multi_order.h"

#include <fmt/format.h>

#include <cmath>
#include <utility>

#include "suspcal/error.h"

namespace suspcal {

double JointFalseAlarm(double false_alarm, int tests) {
  if (!(false_alarm > 0 && false_alarm < 1) || tests < 1) {
    ThrowBadInput(fmt::format(
        "joint tests need a false-alarm rate in (0, 1) and a test, got {} and {}",
        false_alarm, tests));
  }
  return tests == 1 ? false_alarm : -std::expm1(std::log1p(-false_alarm) / tests);
}

namespace {

// The p-value of the part a location names.
double NamedPartPValue(const ChangeLocation& location) {
  for (const PartSensitivity& part : location.parts) {
    if (part.part == location.points_to) return part.p_value;
  }
  return 1;
}

}  // namespace

JointMonitorResult CombineTests(std::vector<int> orders, std::vector<MonitorResult> tests,
                                std::vector<ChangeLocation> locations) {
  if (tests.empty() || orders.size() != tests.size() ||
      !(locations.empty() || locations.size() == tests.size())) {
    ThrowBadInput(fmt::format(
        "joint tests need one order and none or one location per test, got {} tests, {} "
        "orders and {} locations",
        tests.size(), orders.size(), locations.size()));
  }
  JointMonitorResult joint;
  joint.orders = std::move(orders);
  joint.tests = std::move(tests);
  joint.locations = std::move(locations);
  size_t smallest_p = 0;
  for (size_t t = 0; t < joint.tests.size(); ++t) {
    joint.alarm = joint.alarm || joint.tests[t].alarm;
    if (joint.tests[t].p_value < joint.tests[smallest_p].p_value) smallest_p = t;
  }
  const ChangeLocation* named = nullptr;
  for (const ChangeLocation& location : joint.locations) {
    if (!location.alarm) continue;
    joint.directional_alarm = true;
    if (named == nullptr || NamedPartPValue(location) < NamedPartPValue(*named))
      named = &location;
  }
  if (named == nullptr && joint.alarm && !joint.locations.empty())
    named = &joint.locations[smallest_p];
  if (named != nullptr) joint.points_to = named->points_to;
  return joint;
}

}  // namespace suspcal
