// Where the accelerometers sit on the body.
#ifndef SUSPCAL_VEHICLE_LAYOUT_H_
#define SUSPCAL_VEHICLE_LAYOUT_H_

#include <string>
#include <vector>

#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// One vertical accelerometer on the body (the sprung mass).
struct Sensor {
  std::string name;    // channel name in recordings
  BodyPoint position;  // m, vehicle frame (x forward of the CG, y left)
};

// The sensors of a recording, in channel order.
struct SensorLayout {
  std::vector<Sensor> sensors;

  int size() const { return static_cast<int>(sensors.size()); }
  std::vector<std::string> names() const;
  // True when there is at least one sensor, names are unique and non-empty, and
  // positions are finite. Otherwise writes the reason.
  bool IsValid(std::string* error) const;
};

// One sensor above each wheel centre, named FL, FR, RL, RR: the default layout.
SensorLayout CornerLayout(const Vehicle& vehicle);

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_LAYOUT_H_
