#include "suspcal/vehicle/fault.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdlib>

#include "suspcal/error.h"

namespace suspcal {

const char* PartName(Part part) { return part == Part::kDamper ? "damper" : "spring"; }

std::string ParameterName(Corner corner, Part part) {
  return std::string(CornerName(corner)) +
         (part == Part::kDamper ? ".damper_coefficient" : ".spring_stiffness");
}

bool IsCornerPartName(const std::string& name) {
  for (Corner c : kAllCorners) {
    for (Part part : {Part::kDamper, Part::kSpring})
      if (name == ParameterName(c, part)) return true;
  }
  return false;
}

Fault ParseFault(const std::string& text) {
  const auto first = text.find(':');
  const auto second = first == std::string::npos ? first : text.find(':', first + 1);
  if (second == std::string::npos) {
    ThrowBadInput(fmt::format(
        "fault '{}': expected CORNER:PART:REDUCTION, for example FL:damper:0.5", text));
  }
  Fault fault;
  const std::string corner = text.substr(0, first);
  if (!ParseCorner(corner, &fault.corner)) {
    ThrowBadInput(fmt::format("fault '{}': corner must be FL, FR, RL or RR, got '{}'",
                              text, corner));
  }
  const std::string part = text.substr(first + 1, second - first - 1);
  if (part == "damper") {
    fault.part = Part::kDamper;
  } else if (part == "spring") {
    fault.part = Part::kSpring;
  } else {
    ThrowBadInput(
        fmt::format("fault '{}': part must be damper or spring, got '{}'", text, part));
  }
  const std::string number = text.substr(second + 1);
  char* end = nullptr;
  fault.reduction = std::strtod(number.c_str(), &end);
  if (number.empty() || *end != '\0' || !std::isfinite(fault.reduction) ||
      fault.reduction < 0 || fault.reduction >= 1) {
    ThrowBadInput(fmt::format(
        "fault '{}': reduction must be a number in [0, 1) (0.5 = 50 % weaker), got '{}'",
        text, number));
  }
  return fault;
}

std::string FaultToString(const Fault& fault) {
  return fmt::format("{}:{}:{}", CornerName(fault.corner), PartName(fault.part),
                     fault.reduction);
}

Vehicle ApplyFaults(const Vehicle& vehicle, const std::vector<Fault>& faults) {
  Vehicle faulty = vehicle;
  for (const Fault& fault : faults) {
    CornerParameters& p = faulty.corner(fault.corner);
    double& value =
        fault.part == Part::kDamper ? p.damper_coefficient : p.spring_stiffness;
    value *= 1.0 - fault.reduction;
  }
  return faulty;
}

std::string ParameterName(const Fault& fault) {
  return ParameterName(fault.corner, fault.part);
}

}  // namespace suspcal
