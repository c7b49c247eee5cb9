// Suspension faults: a weaker damper or spring at one corner.
#ifndef SUSPCAL_VEHICLE_FAULT_H_
#define SUSPCAL_VEHICLE_FAULT_H_

#include <string>
#include <vector>

#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

enum class Part { kDamper, kSpring };

// "damper", "spring".
const char* PartName(Part part);

// The calibration's name of a corner part's value: "FL.damper_coefficient",
// "RR.spring_stiffness", ...
std::string ParameterName(Corner corner, Part part);
// Whether `name` is one of those (a corner's spring or damper, not a mass or a tyre).
bool IsCornerPartName(const std::string& name);

// A part of one corner that has lost a fraction of its coefficient:
// coefficient = nominal * (1 - reduction).
struct Fault {
  Corner corner = Corner::kFL;
  Part part = Part::kDamper;
  double reduction = 0;  // in [0, 1): 0.5 is a damper 50 % weaker
};

// Parses "FL:damper:0.5" (corner FL..RR, part damper|spring, reduction in [0, 1)).
// Throws Error (bad input) quoting the text and saying which part is wrong.
Fault ParseFault(const std::string& text);

// "FL:damper:0.5".
std::string FaultToString(const Fault& fault);

// The calibration's name of the faulty part's value (ParameterName of its corner and
// part).
std::string ParameterName(const Fault& fault);

// The vehicle with the faults applied; two faults on the same part multiply.
Vehicle ApplyFaults(const Vehicle& vehicle, const std::vector<Fault>& faults);

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_FAULT_H_
