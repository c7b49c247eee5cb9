// The vehicle files of data/vehicles, compiled in (generated source).
#ifndef SUSPCAL_INTERNAL_SHIPPED_VEHICLES_H_
#define SUSPCAL_INTERNAL_SHIPPED_VEHICLES_H_

#include <string>
#include <vector>

namespace suspcal::internal {

struct ShippedVehicle {
  const char* name;  // file name without extension
  const char* json;  // file contents
};

const std::vector<ShippedVehicle>& ShippedVehicles();

}  // namespace suspcal::internal

#endif  // SUSPCAL_INTERNAL_SHIPPED_VEHICLES_H_
