// The vehicle file's fields, in file order, with a pointer to their storage: the one
// list that the file's reader and writer and Vehicle::IsValid go by.
#ifndef SUSPCAL_VEHICLE_INTERNAL_VEHICLE_FIELDS_H_
#define SUSPCAL_VEHICLE_INTERNAL_VEHICLE_FIELDS_H_

#include "suspcal/vehicle/vehicle.h"

namespace suspcal::internal {

// The body-level fields.
struct BodyField {
  const char* key;
  double Vehicle::*member;
};
inline constexpr BodyField kBodyFields[] = {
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
inline constexpr CornerField kCornerFields[] = {
    {"unsprung_mass", &CornerParameters::unsprung_mass},
    {"spring_stiffness", &CornerParameters::spring_stiffness},
    {"damper_coefficient", &CornerParameters::damper_coefficient},
    {"tyre_stiffness", &CornerParameters::tyre_stiffness},
    {"tyre_damping", &CornerParameters::tyre_damping},
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_VEHICLE_INTERNAL_VEHICLE_FIELDS_H_
