// Where the accelerometers sit on the body.
#ifndef SUSPCAL_VEHICLE_LAYOUT_H_
#define SUSPCAL_VEHICLE_LAYOUT_H_

#include <string>
#include <vector>

#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// One vertical accelerometer on the body (the sprung mass), and how its channel's
// numbers become m/s²: value = sign x scale x (number in `unit`).
struct Sensor {
  Sensor() = default;
  Sensor(std::string sensor_name, BodyPoint sensor_position)
      : name(std::move(sensor_name)), position(sensor_position) {}

  std::string name;    // channel name in recordings
  BodyPoint position;  // m, vehicle frame (x forward of the CG, y left)
  // The channel's unit (m/s2, g, mg); "" = the recording's (its header, or --units).
  std::string unit;
  double scale = 1;  // > 0: a calibration factor of the sensor
  double sign = 1;   // -1 for a sensor mounted upside down
};

// The sensors of a recording, in channel order.
struct SensorLayout {
  std::vector<Sensor> sensors;

  int size() const { return static_cast<int>(sensors.size()); }
  std::vector<std::string> names() const;
  // True when there is at least one sensor, names are unique and non-empty, positions
  // finite, scales finite and > 0 and signs +1 or -1. Otherwise writes the reason.
  bool IsValid(std::string* error) const;
};

// One sensor above each wheel centre, named FL, FR, RL, RR: the default layout.
SensorLayout CornerLayout(const Vehicle& vehicle);

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_LAYOUT_H_
