#include "suspcal/vehicle/layout.h"

#include <fmt/format.h>

#include <cmath>
#include <set>

#include "suspcal/error.h"

namespace suspcal {

bool IsAngularRate(SensorKind kind) {
  return kind == SensorKind::kPitchRate || kind == SensorKind::kRollRate;
}

std::vector<std::string> SensorLayout::names() const {
  std::vector<std::string> result;
  for (const auto& sensor : sensors) result.push_back(sensor.name);
  return result;
}

bool SensorLayout::HasWheelSensor() const {
  for (const auto& sensor : sensors) {
    if (sensor.kind == SensorKind::kWheelAcceleration) return true;
  }
  return false;
}

bool SensorLayout::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (sensors.empty()) return fail("the layout has no sensors");
  std::set<std::string> seen;
  for (const auto& sensor : sensors) {
    if (sensor.name.empty()) return fail("a sensor has an empty name");
    if (!seen.insert(sensor.name).second) {
      return fail(fmt::format("sensor name {} appears twice", sensor.name));
    }
    if (!std::isfinite(sensor.position.x) || !std::isfinite(sensor.position.y)) {
      return fail(fmt::format("sensor {} has a non-finite position", sensor.name));
    }
    if (!(sensor.scale > 0) || !std::isfinite(sensor.scale)) {
      return fail(fmt::format("sensor {}: scale must be finite and > 0, got {}",
                              sensor.name, sensor.scale));
    }
    if (sensor.sign != 1 && sensor.sign != -1) {
      return fail(fmt::format("sensor {}: sign must be 1 or -1, got {}", sensor.name,
                              sensor.sign));
    }
  }
  return true;
}

SensorLayout CornerLayout(const Vehicle& vehicle) {
  SensorLayout layout;
  for (Corner c : kAllCorners) {
    layout.sensors.push_back({CornerName(c), vehicle.CornerPosition(c)});
  }
  return layout;
}

SensorLayout CornerAndWheelLayout(const Vehicle& vehicle) {
  SensorLayout layout = CornerLayout(vehicle);
  for (Corner c : kAllCorners)
    layout.sensors.emplace_back(std::string(CornerName(c)) + "_wheel", c);
  return layout;
}

}  // namespace suspcal
