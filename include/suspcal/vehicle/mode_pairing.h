// Pairing modes seen at the sensors with the vehicle model's modes, to name them bounce,
// pitch, roll or a wheel's hop (docs/identification.md eqs. 7.1-7.2).
#ifndef SUSPCAL_VEHICLE_MODE_PAIRING_H_
#define SUSPCAL_VEHICLE_MODE_PAIRING_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// A mode seen at the sensors.
struct ObservedMode {
  double frequency_hz = 0;  // Hz
  Eigen::VectorXcd shape;   // at the layout's sensors, in their order (any scale)
};

// The label (ModeLabelName) of each of `modes` by one-to-one pairing with `vehicle`'s
// modes at `layout` (cost |f - f_model| / f_model + 1 - MAC, the hops against their
// axle's pair, eq. 7.1), each hop then given the wheel above which the body moves most
// (eq. 7.2); "" for a mode whose pair costs more than `max_cost` or whose frequency
// differs by more than `max_frequency_offset` (relative).
std::vector<std::string> PairModes(const Vehicle& vehicle, const SensorLayout& layout,
                                   const std::vector<ObservedMode>& modes,
                                   double max_cost = 0.6,
                                   double max_frequency_offset = 0.15);

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_MODE_PAIRING_H_
