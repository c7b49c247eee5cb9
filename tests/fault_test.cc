#include "suspcal/vehicle/fault.h"

#include <gtest/gtest.h>

#include "suspcal/error.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

TEST(Fault, ParsesCornerPartAndReduction) {
  const Fault f = ParseFault("RR:spring:0.2");
  EXPECT_EQ(f.corner, Corner::kRR);
  EXPECT_EQ(f.part, Part::kSpring);
  EXPECT_DOUBLE_EQ(f.reduction, 0.2);
  EXPECT_EQ(FaultToString(f), "RR:spring:0.2");
}

TEST(Fault, RefusesMalformedText) {
  for (const char* text :
       {"FL", "FL:damper", "XX:damper:0.5", "FL:tyre:0.5", "FL:damper:1",
        "FL:damper:-0.1", "FL:damper:half", "FL:damper:", "FL:damper:nan"}) {
    SCOPED_TRACE(text);
    EXPECT_THROW(ParseFault(text), Error);
  }
}

TEST(Fault, ApplyScalesTheRightPart) {
  const Vehicle v = ReadVehicle("reference");
  const Vehicle f =
      ApplyFaults(v, {ParseFault("FL:damper:0.5"), ParseFault("RR:spring:0.2")});
  EXPECT_DOUBLE_EQ(f.corner(Corner::kFL).damper_coefficient, 645);
  EXPECT_DOUBLE_EQ(f.corner(Corner::kFL).spring_stiffness, 19960);
  EXPECT_DOUBLE_EQ(f.corner(Corner::kRR).spring_stiffness, 14000);
  EXPECT_DOUBLE_EQ(f.corner(Corner::kFR).damper_coefficient, 1290);
}

}  // namespace
}  // namespace suspcal
