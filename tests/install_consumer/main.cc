// Prints the bounce frequency of the shipped reference vehicle.
#include <cstdio>

#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle_io.h"

int main() {
  const suspcal::Vehicle vehicle = suspcal::ReadVehicle("reference");
  const auto modes = suspcal::ComputeModes(vehicle, suspcal::CornerLayout(vehicle));
  std::printf("bounce %.3f Hz\n", modes.front().frequency_hz);
  return modes.size() == 7 ? 0 : 1;
}
