#include "suspcal/vehicle/parameters.h"

#include <cmath>

#include "suspcal/vehicle/fault.h"

namespace suspcal {

std::string FreeParameter::Name() const {
  switch (kind) {
    case ParameterKind::kSpringStiffness:
      return ParameterName(corner, Part::kSpring);
    case ParameterKind::kDamperCoefficient:
      return ParameterName(corner, Part::kDamper);
    case ParameterKind::kTyreStiffness:
      return IsFront(corner) ? "front.tyre_stiffness" : "rear.tyre_stiffness";
    case ParameterKind::kPitchInertia:
      return "pitch_inertia";
    case ParameterKind::kRollInertia:
      return "roll_inertia";
    case ParameterKind::kSprungMass:
      return "sprung_mass";
    case ParameterKind::kUnsprungMass:
      return std::string(CornerName(corner)) + ".unsprung_mass";
  }
  return "";
}

double FreeParameter::Get(const Vehicle& vehicle) const {
  switch (kind) {
    case ParameterKind::kSpringStiffness:
      return vehicle.corner(corner).spring_stiffness;
    case ParameterKind::kDamperCoefficient:
      return vehicle.corner(corner).damper_coefficient;
    case ParameterKind::kTyreStiffness:
      return vehicle.corner(IsFront(corner) ? Corner::kFL : Corner::kRL).tyre_stiffness;
    case ParameterKind::kPitchInertia:
      return vehicle.pitch_inertia;
    case ParameterKind::kRollInertia:
      return vehicle.roll_inertia;
    case ParameterKind::kSprungMass:
      return vehicle.sprung_mass;
    case ParameterKind::kUnsprungMass:
      return vehicle.corner(corner).unsprung_mass;
  }
  return 0;
}

void FreeParameter::Set(double value, Vehicle* vehicle) const {
  switch (kind) {
    case ParameterKind::kSpringStiffness:
      vehicle->corner(corner).spring_stiffness = value;
      break;
    case ParameterKind::kDamperCoefficient:
      vehicle->corner(corner).damper_coefficient = value;
      break;
    case ParameterKind::kTyreStiffness: {
      // Both tyres of the axle keep their ratio.
      const Corner left = IsFront(corner) ? Corner::kFL : Corner::kRL;
      const Corner right = IsFront(corner) ? Corner::kFR : Corner::kRR;
      const double ratio =
          vehicle->corner(right).tyre_stiffness / vehicle->corner(left).tyre_stiffness;
      vehicle->corner(left).tyre_stiffness = value;
      vehicle->corner(right).tyre_stiffness = value * ratio;
      break;
    }
    case ParameterKind::kPitchInertia:
      vehicle->pitch_inertia = value;
      break;
    case ParameterKind::kRollInertia:
      vehicle->roll_inertia = value;
      break;
    case ParameterKind::kSprungMass:
      vehicle->sprung_mass = value;
      break;
    case ParameterKind::kUnsprungMass:
      vehicle->corner(corner).unsprung_mass = value;
      break;
  }
}

Vehicle ApplyParameters(const Vehicle& nominal, const std::vector<FreeParameter>& free,
                        const double* theta) {
  Vehicle v = nominal;
  for (size_t k = 0; k < free.size(); ++k) {
    free[k].Set(free[k].Get(nominal) * std::exp(theta[k]), &v);
  }
  return v;
}

}  // namespace suspcal
