// The sensors of a recording: what each measures and where (docs/model.md §8).
#ifndef SUSPCAL_VEHICLE_LAYOUT_H_
#define SUSPCAL_VEHICLE_LAYOUT_H_

#include <string>
#include <vector>

#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// What a sensor measures. The angular rates follow ISO 8855 axes (x forward, y left,
// z up): pitch rate positive nose down, roll rate positive left side up, as the
// model's pitch and roll angles (docs/model.md §2).
enum class SensorKind {
  kBodyAcceleration,  // vertical acceleration of a point of the body, m/s²
  kPitchRate,         // the body's pitch rate, rad/s (a body IMU's gyro about y)
  kRollRate,          // the body's roll rate, rad/s (about x)
  kWheelAcceleration, // vertical acceleration of a corner's unsprung mass (a wheel-hub
                      // accelerometer), m/s²
};

bool IsAngularRate(SensorKind kind);

// One sensor on the body (the sprung mass) or on a wheel, and how its channel's numbers
// become SI: value = sign x scale x (number in `unit`).
struct Sensor {
  Sensor() = default;
  Sensor(std::string sensor_name, BodyPoint sensor_position)
      : name(std::move(sensor_name)), position(sensor_position) {}
  Sensor(std::string sensor_name, SensorKind sensor_kind)
      : name(std::move(sensor_name)), kind(sensor_kind) {}
  Sensor(std::string sensor_name, Corner wheel)
      : name(std::move(sensor_name)),
        kind(SensorKind::kWheelAcceleration),
        corner(wheel) {}

  std::string name;    // channel name in recordings
  BodyPoint position;  // m, vehicle frame (x forward of the CG, y left); accelerometers
  SensorKind kind = SensorKind::kBodyAcceleration;
  Corner corner = Corner::kFL;  // the wheel of a kWheelAcceleration
  // The channel's unit (m/s2, g, mg for an accelerometer; rad/s, deg/s for a rate);
  // "" = the recording's (its header, or --units; else m/s2 or rad/s).
  std::string unit;
  double scale = 1;  // > 0: a calibration factor of the sensor
  double sign = 1;   // -1 for a sensor mounted upside down
};

// The sensors of a recording, in channel order.
struct SensorLayout {
  std::vector<Sensor> sensors;

  int size() const { return static_cast<int>(sensors.size()); }
  std::vector<std::string> names() const;
  // Whether a sensor is on a wheel: then a reading has a direct share of the road's
  // velocity (the tyre's damping), and the model a feed-through.
  bool HasWheelSensor() const;
  // True when there is at least one sensor, names are unique and non-empty, positions
  // finite, scales finite and > 0 and signs +1 or -1. Otherwise writes the reason.
  bool IsValid(std::string* error) const;
};

// One sensor above each wheel centre, named FL, FR, RL, RR: the default layout.
SensorLayout CornerLayout(const Vehicle& vehicle);
// CornerLayout's sensors and an accelerometer on each wheel's hub, named FL_wheel ..
// RR_wheel.
SensorLayout CornerAndWheelLayout(const Vehicle& vehicle);

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_LAYOUT_H_
