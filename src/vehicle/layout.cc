#include "suspcal/vehicle/layout.h"

#include <fmt/format.h>

#include <cmath>
#include <set>

#include "internal/json_io.h"
#include "suspcal/error.h"

namespace suspcal {

std::vector<std::string> SensorLayout::names() const {
  std::vector<std::string> result;
  for (const auto& sensor : sensors) result.push_back(sensor.name);
  return result;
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

SensorLayout ReadLayout(const std::string& path) {
  const nlohmann::json doc = internal::ParseJson(internal::ReadTextFile(path), path);
  internal::RequireObject(doc, "", path);
  internal::RejectUnknownKeys(doc, {"sensors", "description"}, "", path);
  const auto sensors = doc.find("sensors");
  if (sensors == doc.end() || !sensors->is_array()) {
    ThrowBadInput(fmt::format("{}: sensors must be an array of {{name, x, y}}", path));
  }
  SensorLayout layout;
  for (size_t i = 0; i < sensors->size(); ++i) {
    const std::string where = fmt::format("sensors[{}]", i);
    const auto& entry = (*sensors)[i];
    internal::RequireObject(entry, where, path);
    internal::RejectUnknownKeys(entry, {"name", "x", "y"}, where, path);
    const auto name = entry.find("name");
    if (name == entry.end() || !name->is_string()) {
      ThrowBadInput(fmt::format("{}: {}.name must be a string", path, where));
    }
    layout.sensors.push_back({name->get<std::string>(),
                              {internal::RequireFinite(entry, "x", where, path),
                               internal::RequireFinite(entry, "y", where, path)}});
  }
  std::string error;
  if (!layout.IsValid(&error)) ThrowBadInput(fmt::format("{}: {}", path, error));
  return layout;
}

}  // namespace suspcal
