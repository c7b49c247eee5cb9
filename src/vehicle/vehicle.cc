#include "suspcal/vehicle/vehicle.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>

#include "internal/embedded_files.h"
#include "internal/json_io.h"
#include "suspcal/error.h"
#include "vehicle/internal/serialize.h"

namespace suspcal {
namespace {

constexpr const char* kReferenceAlias = "reference";
constexpr const char* kReferenceName = "reference_sedan";

// The body-level fields, in file order, with a pointer to their storage.
struct BodyField {
  const char* key;
  double Vehicle::*member;
};
constexpr BodyField kBodyFields[] = {
    {"sprung_mass", &Vehicle::sprung_mass},
    {"pitch_inertia", &Vehicle::pitch_inertia},
    {"roll_inertia", &Vehicle::roll_inertia},
    {"cg_to_front_axle", &Vehicle::cg_to_front_axle},
    {"cg_to_rear_axle", &Vehicle::cg_to_rear_axle},
    {"front_track", &Vehicle::front_track},
    {"rear_track", &Vehicle::rear_track},
};

struct CornerField {
  const char* key;
  double CornerParameters::*member;
};
constexpr CornerField kCornerFields[] = {
    {"unsprung_mass", &CornerParameters::unsprung_mass},
    {"spring_stiffness", &CornerParameters::spring_stiffness},
    {"damper_coefficient", &CornerParameters::damper_coefficient},
    {"tyre_stiffness", &CornerParameters::tyre_stiffness},
    {"tyre_damping", &CornerParameters::tyre_damping},
};

bool CheckPositive(double value, const std::string& field, std::string* error) {
  if (std::isfinite(value) && value > 0) return true;
  if (error != nullptr)
    *error = fmt::format("{} must be > 0 and finite, got {}", field, value);
  return false;
}

const internal::EmbeddedFile* FindShipped(const std::string& name) {
  const std::string wanted = name == kReferenceAlias ? kReferenceName : name;
  for (const auto& shipped : internal::ShippedVehicles()) {
    if (wanted == shipped.name) return &shipped;
  }
  return nullptr;
}

}  // namespace

const char* CornerName(Corner corner) {
  static constexpr const char* kNames[] = {"FL", "FR", "RL", "RR"};
  return kNames[Index(corner)];
}

bool ParseCorner(const std::string& text, Corner* corner) {
  for (Corner c : kAllCorners) {
    if (text == CornerName(c)) {
      *corner = c;
      return true;
    }
  }
  return false;
}

BodyPoint Vehicle::CornerPosition(Corner c) const {
  const double x = IsFront(c) ? cg_to_front_axle : -cg_to_rear_axle;
  const double half_track = 0.5 * (IsFront(c) ? front_track : rear_track);
  return {x, IsLeft(c) ? half_track : -half_track};
}

bool Vehicle::IsValid(std::string* error) const {
  for (const auto& field : kBodyFields) {
    if (!CheckPositive(this->*field.member, field.key, error)) return false;
  }
  double unsprung_total = 0;
  for (Corner c : kAllCorners) {
    for (const auto& field : kCornerFields) {
      const std::string field_name =
          fmt::format("corners.{}.{}", CornerName(c), field.key);
      if (!CheckPositive(corner(c).*field.member, field_name, error)) return false;
    }
    unsprung_total += corner(c).unsprung_mass;
  }
  // A wheel set heavier than the body means mixed units (for example grams or tonnes).
  if (unsprung_total >= sprung_mass) {
    if (error != nullptr) {
      *error = fmt::format(
          "the four unsprung masses ({} kg) must be lighter than sprung_mass ({} kg)",
          unsprung_total, sprung_mass);
    }
    return false;
  }
  return true;
}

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

}  // namespace internal

std::string VehicleToJson(const Vehicle& vehicle) {
  return internal::VehicleJson(vehicle).dump(2);
}

void WriteVehicle(const std::string& path, const Vehicle& vehicle) {
  internal::WriteTextFileAtomically(path, VehicleToJson(vehicle) + "\n");
}

std::vector<std::string> ShippedVehicleNames() {
  std::vector<std::string> names = {kReferenceAlias};
  for (const auto& shipped : internal::ShippedVehicles())
    names.emplace_back(shipped.name);
  return names;
}

}  // namespace suspcal
