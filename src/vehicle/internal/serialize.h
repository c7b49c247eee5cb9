// JSON forms of suspcal's values, shared by the writers of src/.
#ifndef SUSPCAL_VEHICLE_INTERNAL_SERIALIZE_H_
#define SUSPCAL_VEHICLE_INTERNAL_SERIALIZE_H_

#include <nlohmann/json.hpp>
#include <vector>

#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal::internal {

nlohmann::ordered_json VehicleJson(const Vehicle& vehicle);
// [{"label", "frequency_hz", "damping_ratio", "shape": {"FL": [re, im], ...}}, ...]
nlohmann::ordered_json ModesJson(const SensorLayout& layout,
                                 const std::vector<Mode>& modes);
// [{"name", "kind", "x", "y", "axis", "unit", "scale", "sign"}, ...], the optional
// members only when they differ from the defaults.
nlohmann::ordered_json LayoutJson(const SensorLayout& layout);
// One entry of a layout's sensors array, checked; `where` ("sensors[2]") and `source`
// (the file) go into the messages.
Sensor SensorFromJson(const nlohmann::json& entry, const std::string& where,
                      const std::string& source);

}  // namespace suspcal::internal

#endif  // SUSPCAL_VEHICLE_INTERNAL_SERIALIZE_H_
