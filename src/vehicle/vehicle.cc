#include "suspcal/vehicle/vehicle.h"

#include <fmt/format.h>

#include <cmath>

#include "suspcal/error.h"
#include "vehicle/internal/vehicle_fields.h"

namespace suspcal {
namespace {

template <typename Field>
bool CheckRange(double value, const Field& field, const std::string& name,
                std::string* error) {
  if (value >= field.min && value <= field.max) return true;
  if (error != nullptr) {
    *error = fmt::format("{} must be {:g}-{:g} {}, got {:g}", name, field.min, field.max,
                         field.unit, value);
  }
  return false;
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
  using internal::kBodyFields;
  using internal::kCornerFields;
  for (const auto& field : kBodyFields) {
    if (!CheckRange(this->*field.member, field, field.key, error)) return false;
  }
  double unsprung_total = 0;
  for (Corner c : kAllCorners) {
    for (const auto& field : kCornerFields) {
      const std::string field_name =
          fmt::format("corners.{}.{}", CornerName(c), field.key);
      if (!CheckRange(corner(c).*field.member, field, field_name, error)) return false;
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

}  // namespace suspcal
