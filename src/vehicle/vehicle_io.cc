#include "suspcal/vehicle/vehicle_io.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <set>

#include "internal/embedded_files.h"
#include "internal/json_io.h"
#include "suspcal/error.h"
#include "vehicle/internal/serialize.h"
#include "vehicle/internal/vehicle_fields.h"

namespace suspcal {
namespace {

using internal::kBodyFields;
using internal::kCornerFields;

constexpr const char* kReferenceAlias = "reference";
constexpr const char* kReferenceName = "reference_sedan";

const internal::EmbeddedFile* FindShipped(const std::string& name) {
  const std::string wanted = name == kReferenceAlias ? kReferenceName : name;
  for (const auto& shipped : internal::ShippedVehicles()) {
    if (wanted == shipped.name) return &shipped;
  }
  return nullptr;
}

}  // namespace

Vehicle ParseVehicleJson(const std::string& text, const std::string& source) {
  const nlohmann::json doc = internal::ParseJson(text, source);
  internal::RequireObject(doc, "", source);
  internal::RejectUnknownKeys(
      doc,
      {"name", "description", "source", "sprung_mass", "pitch_inertia", "roll_inertia",
       "cg_to_front_axle", "cg_to_rear_axle", "front_track", "rear_track", "corners"},
      "", source);
  Vehicle vehicle;
  const auto name = doc.find("name");
  if (name == doc.end() || !name->is_string() || name->get<std::string>().empty()) {
    ThrowBadInput(fmt::format("{}: name must be a non-empty string", source));
  }
  vehicle.name = name->get<std::string>();
  for (const auto& field : kBodyFields) {
    vehicle.*field.member = internal::RequirePositive(doc, field.key, "", source);
  }
  const auto corners = doc.find("corners");
  if (corners == doc.end()) ThrowBadInput(fmt::format("{}: corners is missing", source));
  internal::RequireObject(*corners, "corners", source);
  internal::RejectUnknownKeys(*corners, {"FL", "FR", "RL", "RR"}, "corners", source);
  for (Corner c : kAllCorners) {
    const std::string where = fmt::format("corners.{}", CornerName(c));
    const auto entry = corners->find(CornerName(c));
    if (entry == corners->end())
      ThrowBadInput(fmt::format("{}: {} is missing", source, where));
    internal::RequireObject(*entry, where, source);
    internal::RejectUnknownKeys(*entry,
                                {"unsprung_mass", "spring_stiffness",
                                 "damper_coefficient", "tyre_stiffness", "tyre_damping"},
                                where, source);
    for (const auto& field : kCornerFields) {
      vehicle.corner(c).*field.member =
          internal::RequirePositive(*entry, field.key, where, source);
    }
  }
  std::string error;
  if (!vehicle.IsValid(&error)) ThrowBadInput(fmt::format("{}: {}", source, error));
  return vehicle;
}

Vehicle ReadVehicle(const std::string& name_or_path) {
  if (const auto* shipped = FindShipped(name_or_path)) {
    return ParseVehicleJson(shipped->text,
                            fmt::format("shipped vehicle {}", shipped->name));
  }
  if (!std::ifstream(name_or_path)) {
    std::string names = kReferenceAlias;
    for (const auto& shipped : internal::ShippedVehicles())
      names += fmt::format(", {}", shipped.name);
    ThrowBadInput(fmt::format(
        "vehicle {}: cannot open it as a file, and it names no shipped vehicle ({})",
        name_or_path, names));
  }
  return ParseVehicleJson(internal::ReadTextFile(name_or_path), name_or_path);
}

namespace internal {

nlohmann::ordered_json VehicleJson(const Vehicle& vehicle) {
  nlohmann::ordered_json doc;
  doc["name"] = vehicle.name;
  for (const auto& field : kBodyFields) doc[field.key] = vehicle.*field.member;
  for (Corner c : kAllCorners) {
    auto& entry = doc["corners"][CornerName(c)];
    for (const auto& field : kCornerFields)
      entry[field.key] = vehicle.corner(c).*field.member;
  }
  return doc;
}

nlohmann::ordered_json ModesJson(const SensorLayout& layout,
                                 const std::vector<Mode>& modes) {
  nlohmann::ordered_json array = nlohmann::ordered_json::array();
  for (const Mode& mode : modes) {
    nlohmann::ordered_json entry;
    entry["label"] = ModeLabelName(mode.label);
    entry["frequency_hz"] = mode.frequency_hz;
    entry["damping_ratio"] = mode.damping_ratio;
    for (int s = 0; s < layout.size(); ++s) {
      entry["shape"][layout.sensors[s].name] = ComplexToJson(mode.shape(s));
    }
    array.push_back(entry);
  }
  return array;
}

nlohmann::ordered_json LayoutJson(const SensorLayout& layout) {
  nlohmann::ordered_json array = nlohmann::ordered_json::array();
  for (const Sensor& s : layout.sensors) {
    nlohmann::ordered_json entry = {{"name", s.name}};
    if (IsAngularRate(s.kind)) {
      entry["kind"] = "angular_rate";
      entry["axis"] = s.kind == SensorKind::kPitchRate ? "pitch" : "roll";
    } else if (s.kind == SensorKind::kWheelAcceleration) {
      entry["kind"] = "wheel_acceleration";
      entry["corner"] = CornerName(s.corner);
    } else {
      entry["x"] = s.position.x;
      entry["y"] = s.position.y;
    }
    if (!s.unit.empty()) entry["unit"] = s.unit;
    if (s.scale != 1) entry["scale"] = s.scale;
    if (s.sign != 1) entry["sign"] = s.sign;
    array.push_back(entry);
  }
  return array;
}

Sensor SensorFromJson(const nlohmann::json& entry, const std::string& where,
                      const std::string& source) {
  RequireObject(entry, where, source);
  RejectUnknownKeys(entry, {"name", "kind", "x", "y", "axis", "corner", "unit", "scale", "sign"},
                    where, source);
  Sensor sensor;
  sensor.name = RequireString(entry, "name", where, source);
  const std::string kind =
      entry.contains("kind") ? RequireString(entry, "kind", where, source) : "acceleration";
  if (kind == "acceleration") {
    sensor.position = {RequireFinite(entry, "x", where, source),
                       RequireFinite(entry, "y", where, source)};
  } else if (kind == "angular_rate") {
    const std::string axis = RequireString(entry, "axis", where, source);
    if (axis != "pitch" && axis != "roll") {
      ThrowBadInput(fmt::format("{}: {}.axis must be pitch or roll, got {}", source, where,
                                axis));
    }
    sensor.kind = axis == "pitch" ? SensorKind::kPitchRate : SensorKind::kRollRate;
  } else if (kind == "wheel_acceleration") {
    const std::string corner = RequireString(entry, "corner", where, source);
    if (!ParseCorner(corner, &sensor.corner)) {
      ThrowBadInput(fmt::format("{}: {}.corner must be FL, FR, RL or RR, got {}", source,
                                where, corner));
    }
    sensor.kind = SensorKind::kWheelAcceleration;
  } else {
    ThrowBadInput(fmt::format("{}: {}.kind must be acceleration (a vertical "
                              "accelerometer at x, y on the body), angular_rate (with "
                              "axis pitch or roll) or wheel_acceleration (with corner FL, "
                              "FR, RL or RR), got {}",
                              source, where, kind));
  }
  if (entry.contains("unit")) sensor.unit = RequireString(entry, "unit", where, source);
  if (entry.contains("scale")) sensor.scale = RequirePositive(entry, "scale", where, source);
  if (entry.contains("sign")) {
    sensor.sign = RequireFinite(entry, "sign", where, source);
    if (sensor.sign != 1 && sensor.sign != -1) {
      ThrowBadInput(fmt::format("{}: {}.sign must be 1 or -1 (-1: mounted upside down), "
                                "got {}",
                                source, where, sensor.sign));
    }
  }
  return sensor;
}

}  // namespace internal

std::string VehicleToJson(const Vehicle& vehicle) {
  return internal::VehicleJson(vehicle).dump(2);
}

void WriteVehicle(const std::string& path, const Vehicle& vehicle) {
  internal::WriteJsonAtomically(path, internal::VehicleJson(vehicle));
}

std::vector<std::string> ShippedVehicleNames() {
  std::vector<std::string> names = {kReferenceAlias};
  for (const auto& shipped : internal::ShippedVehicles())
    names.emplace_back(shipped.name);
  return names;
}

SensorLayout ReadLayout(const std::string& path) {
  const nlohmann::json doc = internal::ParseJson(internal::ReadTextFile(path), path);
  internal::RequireObject(doc, "", path);
  internal::RejectUnknownKeys(doc, {"sensors", "description"}, "", path);
  const auto sensors = doc.find("sensors");
  if (sensors == doc.end() || !sensors->is_array()) {
    ThrowBadInput(fmt::format("{}: sensors must be an array of {{name, kind, x, y}}", path));
  }
  SensorLayout layout;
  for (size_t i = 0; i < sensors->size(); ++i) {
    const std::string where = fmt::format("sensors[{}]", i);
    const auto& entry = (*sensors)[i];
    layout.sensors.push_back(internal::SensorFromJson(entry, where, path));
  }
  std::string error;
  if (!layout.IsValid(&error)) ThrowBadInput(fmt::format("{}: {}", path, error));
  return layout;
}

void WriteModes(const std::string& path, const std::string& vehicle_name,
                const SensorLayout& layout, const std::vector<Mode>& modes) {
  nlohmann::ordered_json doc;
  doc["vehicle"] = vehicle_name;
  doc["sensors"] = internal::LayoutJson(layout);
  doc["modes"] = internal::ModesJson(layout, modes);
  internal::WriteJsonAtomically(path, doc, 2);
}

}  // namespace suspcal
