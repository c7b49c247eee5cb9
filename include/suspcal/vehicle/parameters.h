// A vehicle's values as free parameters of a fit or a change: each corner's spring and
// damper, the axles' tyres, the inertias and the masses (docs/calibration.md §2).
#ifndef SUSPCAL_VEHICLE_PARAMETERS_H_
#define SUSPCAL_VEHICLE_PARAMETERS_H_

#include <string>
#include <vector>

#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// A vehicle value that a fit frees. It enters as theta = ln(value / nominal), so that
// it stays positive and its steps are relative.
enum class ParameterKind {
  kSpringStiffness,    // one corner's spring, N/m
  kDamperCoefficient,  // one corner's damper, N s/m
  kTyreStiffness,      // both tyres of an axle, N/m
  kPitchInertia,       // kg m²
  kRollInertia,        // kg m²
  kSprungMass,         // kg
  kUnsprungMass,       // one corner's, kg
};

struct FreeParameter {
  ParameterKind kind = ParameterKind::kSpringStiffness;
  // The corner of a spring or damper; for a tyre stiffness, a corner of its axle.
  Corner corner = Corner::kFL;

  // "FL.spring_stiffness", "front.tyre_stiffness", "pitch_inertia", "sprung_mass",
  // "RR.unsprung_mass", ...
  std::string Name() const;
  // The value in `vehicle` (for an axle's tyres, its first corner's).
  double Get(const Vehicle& vehicle) const;
  void Set(double value, Vehicle* vehicle) const;
};

// `nominal` with parameter k set to its nominal value times exp(theta[k]).
Vehicle ApplyParameters(const Vehicle& nominal, const std::vector<FreeParameter>& free,
                        const double* theta);

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_PARAMETERS_H_
