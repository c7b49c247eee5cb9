#include "suspcal/vehicle/layout.h"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <set>

#include "suspcal/error.h"

namespace suspcal {

namespace {

// Why `name` cannot be a CSV header's column name that reads back as a channel, or ""
// (docs/model.md §8): a comma, quote, bracket or control character, a leading '#' or
// blank, a trailing blank, or the name of a time or speed column.
std::string NameProblem(const std::string& name) {
  if (name.find_first_of(",\"[]") != std::string::npos)
    return "holds a comma, a quote or a bracket";
  for (unsigned char c : name) {
    if (c < 0x20 || c == 0x7f) return "holds a control character";
  }
  if (name.front() == '#') return "starts with '#', a comment";
  if (name.front() == ' ' || name.back() == ' ') return "starts or ends with a blank";
  std::string lower;
  for (unsigned char c : name) lower += static_cast<char>(std::tolower(c));
  for (const char* reserved : {"time", "t", "timestamp"}) {
    const std::string r(reserved);
    if (lower == r || lower.rfind(r + "_", 0) == 0) return "is read as a time column";
  }
  for (const char* reserved : {"speed", "vehicle_speed", "velocity"}) {
    const std::string r(reserved);
    if (lower == r || lower.rfind(r + "_", 0) == 0) return "is read as a speed column";
  }
  return "";
}

}  // namespace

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
    if (const std::string why = NameProblem(sensor.name); !why.empty()) {
      return fail(fmt::format("sensor name '{}' {}: a recording's header could not hold "
                              "it",
                              sensor.name.substr(0, 40), why));
    }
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
