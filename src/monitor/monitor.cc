#include "suspcal/monitor/monitor.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <utility>

#include "suspcal/error.h"
#include "suspcal/recording/recording.h"

namespace suspcal {
namespace {

// The model's layout in the reference's channel order.
SensorLayout ModelLayout(const MonitorModel& model, const MonitorReference& reference) {
  RecordingInfo channels;
  channels.path = reference.source;
  channels.channels = reference.channels;
  return LayoutInChannelOrder(model.layout, channels);
}

OrderTest TestOnce(const MonitorReference& reference, const std::string& path,
                   const MonitorOptions& options, const MonitorModel* model) {
  OrderTest t;
  t.order = static_cast<int>(reference.subspace.cols());
  t.result = TestRecording(reference, path, options);
  t.unshifted_chi2 = std::numeric_limits<double>::quiet_NaN();
  if (model == nullptr) return t;
  const SensorLayout layout = ModelLayout(*model, reference);
  if (model->reference_speed_m_s != model->speed_m_s) {
    t.unshifted_chi2 = t.result.chi2;
    t.result = ShiftResidual(t.result, SpeedShift(reference, model->vehicle, layout,
                                                  model->reference_speed_m_s, model->speed_m_s));
  }
  t.location = LocateChange(reference, t.result, model->vehicle, layout, model->speed_m_s,
                            model->test, model->side);
  return t;
}

}  // namespace

std::vector<MonitorOptions> MonitorOptionsAtOrders(const MonitorOptions& base,
                                                   const std::vector<int>& orders) {
  const std::vector<int> each = orders.empty() ? std::vector<int>{base.order} : orders;
  std::vector<MonitorOptions> options(each.size(), base);
  for (size_t t = 0; t < each.size(); ++t) {
    options[t].order = each[t];
    options[t].false_alarm =
        JointFalseAlarm(base.false_alarm, static_cast<int>(each.size()));
  }
  return options;
}

std::vector<MonitorReference> BuildMonitorReferences(
    const std::string& path, const std::vector<MonitorOptions>& options) {
  std::vector<MonitorReference> references;
  for (const MonitorOptions& o : options)
    references.push_back(BuildMonitorReference(path, o));
  return references;
}

bool MonitorModel::IsValid(std::string* error) const {
  if (!vehicle.IsValid(error)) return false;
  if (!(speed_m_s >= 0 && std::isfinite(speed_m_s) && reference_speed_m_s >= 0 &&
        std::isfinite(reference_speed_m_s))) {
    if (error != nullptr) {
      *error = fmt::format("speeds must be finite and >= 0 m/s, got {:g} and {:g}", speed_m_s,
                           reference_speed_m_s);
    }
    return false;
  }
  return true;
}

MonitorSummary MonitorRecording(const std::vector<MonitorReference>& references,
                                const std::string& path,
                                const std::vector<MonitorOptions>& options,
                                const MonitorModel* model, double false_alarm) {
  if (references.empty() || options.size() != references.size()) {
    ThrowBadInput(fmt::format("{} references need one set of options each, got {}",
                              references.size(), options.size()));
  }
  std::string error;
  if (model != nullptr && !model->IsValid(&error)) ThrowBadInput(error);
  MonitorSummary summary;
  summary.false_alarm = false_alarm;
  std::vector<int> orders;
  std::vector<MonitorResult> results;
  std::vector<ChangeLocation> locations;
  for (size_t t = 0; t < references.size(); ++t) {
    summary.tests.push_back(TestOnce(references[t], path, options[t], model));
    const OrderTest& test = summary.tests.back();
    orders.push_back(test.order);
    results.push_back(test.result);
    if (test.location) locations.push_back(*test.location);
  }
  summary.joint = CombineTests(orders, results, locations);
  return summary;
}

}  // namespace suspcal
