// The description of a vehicle: masses, inertias, geometry and the four corners'
// suspension and tyre parameters, in SI units. See docs/model.md §1.
#ifndef SUSPCAL_VEHICLE_VEHICLE_H_
#define SUSPCAL_VEHICLE_VEHICLE_H_

#include <array>
#include <string>
#include <vector>

namespace suspcal {

// The four corners, in the order used by every vector and matrix in suspcal.
enum class Corner { kFL = 0, kFR = 1, kRL = 2, kRR = 3 };
inline constexpr int kNumCorners = 4;
inline constexpr std::array<Corner, kNumCorners> kAllCorners = {Corner::kFL, Corner::kFR,
                                                                Corner::kRL, Corner::kRR};

// "FL", "FR", "RL", "RR".
const char* CornerName(Corner corner);
// Parses "FL" ... "RR" (upper case); returns false on anything else.
bool ParseCorner(const std::string& text, Corner* corner);
inline int Index(Corner corner) { return static_cast<int>(corner); }
inline bool IsFront(Corner corner) { return Index(corner) < 2; }
inline bool IsLeft(Corner corner) { return Index(corner) % 2 == 0; }

// One corner's suspension and tyre. All values must be finite and > 0.
struct CornerParameters {
  double unsprung_mass = 0;       // kg: wheel, hub, brake, half the link masses.
  double spring_stiffness = 0;    // N/m: wheel rate of the suspension spring.
  double damper_coefficient = 0;  // N s/m: linear damper rate at the wheel.
  double tyre_stiffness = 0;      // N/m: vertical tyre rate.
  double tyre_damping = 0;        // N s/m: tyre structural damping (small).
};

// A body point in the vehicle frame: x forward of the centre of gravity, y to the left,
// metres. z is up.
struct BodyPoint {
  double x = 0;  // m
  double y = 0;  // m
};

// The full-car description (docs/model.md §1). Plain data; check it with IsValid.
struct Vehicle {
  std::string name;
  double sprung_mass = 0;       // kg: body mass ms.
  double pitch_inertia = 0;     // kg m²: body inertia about the lateral axis, Iy.
  double roll_inertia = 0;      // kg m²: body inertia about the longitudinal axis, Ix.
  double cg_to_front_axle = 0;  // m: l1.
  double cg_to_rear_axle = 0;   // m: l2.
  double front_track = 0;       // m: wf.
  double rear_track = 0;        // m: wr.
  std::array<CornerParameters, kNumCorners> corners;

  const CornerParameters& corner(Corner c) const { return corners[Index(c)]; }
  CornerParameters& corner(Corner c) { return corners[Index(c)]; }
  double wheelbase() const { return cg_to_front_axle + cg_to_rear_axle; }
  // The body point above the wheel centre of a corner.
  BodyPoint CornerPosition(Corner c) const;

  // True when every value is finite and > 0. Otherwise writes the first offending field
  // as "corners.FL.spring_stiffness must be > 0, got -5" and returns false.
  bool IsValid(std::string* error) const;
};

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_VEHICLE_H_
