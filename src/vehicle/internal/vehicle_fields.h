// The vehicle file's fields, in file order, with a pointer to their storage: the one
// list that the file's reader and writer and Vehicle::IsValid go by.
#ifndef SUSPCAL_VEHICLE_INTERNAL_VEHICLE_FIELDS_H_
#define SUSPCAL_VEHICLE_INTERNAL_VEHICLE_FIELDS_H_

#include "suspcal/vehicle/vehicle.h"

namespace suspcal::internal {

// The body-level fields. Their ranges take in any road vehicle from a small car to a
// heavy truck, five times beyond either way, so that a calibration's bounds stay
// inside; outside, a value is a unit mistake or a typing error (docs/model.md §1).
struct BodyField {
  const char* key;
  double Vehicle::*member;
  const char* unit;
  double min, max;  // the range Vehicle::IsValid accepts
};
inline constexpr BodyField kBodyFields[] = {
    {"sprung_mass", &Vehicle::sprung_mass, "kg", 10, 1e5},
    {"pitch_inertia", &Vehicle::pitch_inertia, "kg m^2", 1, 1e7},
    {"roll_inertia", &Vehicle::roll_inertia, "kg m^2", 1, 1e7},
    {"cg_to_front_axle", &Vehicle::cg_to_front_axle, "m", 0.05, 20},
    {"cg_to_rear_axle", &Vehicle::cg_to_rear_axle, "m", 0.05, 20},
    {"front_track", &Vehicle::front_track, "m", 0.2, 5},
    {"rear_track", &Vehicle::rear_track, "m", 0.2, 5},
};

struct CornerField {
  const char* key;
  double CornerParameters::*member;
  const char* unit;
  double min, max;  // the range Vehicle::IsValid accepts
};
inline constexpr CornerField kCornerFields[] = {
    {"unsprung_mass", &CornerParameters::unsprung_mass, "kg", 0.5, 5000},
    {"spring_stiffness", &CornerParameters::spring_stiffness, "N/m", 100, 1e8},
    {"damper_coefficient", &CornerParameters::damper_coefficient, "N s/m", 1e-9, 1e7},
    {"tyre_stiffness", &CornerParameters::tyre_stiffness, "N/m", 1e3, 1e9},
    {"tyre_damping", &CornerParameters::tyre_damping, "N s/m", 1e-9, 1e6},
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_VEHICLE_INTERNAL_VEHICLE_FIELDS_H_
