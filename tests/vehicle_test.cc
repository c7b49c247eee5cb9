#include "suspcal/vehicle/vehicle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "internal/json_io.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/vehicle_io.h"
#include "vehicle/internal/serialize.h"

namespace suspcal {
namespace {

// Expects parsing `doc` to fail as bad input with a message containing `expected`.
void ExpectRefused(const nlohmann::json& doc, const std::string& expected) {
  try {
    ParseVehicleJson(doc.dump(), "car.json");
    ADD_FAILURE() << "accepted, expected refusal with: " << expected;
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_EQ(e.exit_status(), 2);
    EXPECT_NE(std::string(e.what()).find("car.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
        << "message: " << e.what() << "\nexpected to contain: " << expected;
  }
}

nlohmann::json ReferenceDoc() {
  return nlohmann::json::parse(VehicleToJson(ReadVehicle("reference")));
}

TEST(Vehicle, LoadsShippedReferenceSedan) {
  const Vehicle v = ReadVehicle("reference");
  EXPECT_EQ(v.name, "reference_sedan");
  EXPECT_DOUBLE_EQ(v.sprung_mass, 1460);
  EXPECT_DOUBLE_EQ(v.pitch_inertia, 2460);
  EXPECT_DOUBLE_EQ(v.roll_inertia, 460);
  EXPECT_DOUBLE_EQ(v.wheelbase(), 1.011 + 1.803);
  EXPECT_DOUBLE_EQ(v.corner(Corner::kFL).spring_stiffness, 19960);
  EXPECT_DOUBLE_EQ(v.corner(Corner::kRR).damper_coefficient, 1620);
  EXPECT_DOUBLE_EQ(v.corner(Corner::kRL).unsprung_mass, 35.5);
  EXPECT_EQ(ReadVehicle("reference_sedan").name, "reference_sedan");
}

TEST(Vehicle, ShipsASecondVehicleOfAnotherClass) {
  const std::vector<std::string> names = ShippedVehicleNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "midsize_suv"), names.end());
  const Vehicle suv = ReadVehicle("midsize_suv");
  EXPECT_GT(suv.sprung_mass, ReadVehicle("reference").sprung_mass * 1.2);
}

TEST(Vehicle, CornerPositionsFollowTheConvention) {
  const Vehicle v = ReadVehicle("reference");
  EXPECT_DOUBLE_EQ(v.CornerPosition(Corner::kFL).x, 1.011);
  EXPECT_DOUBLE_EQ(v.CornerPosition(Corner::kFL).y, 0.761);
  EXPECT_DOUBLE_EQ(v.CornerPosition(Corner::kRR).x, -1.803);
  EXPECT_DOUBLE_EQ(v.CornerPosition(Corner::kRR).y, -0.761);
}

TEST(Vehicle, JsonRoundTrip) {
  const Vehicle v = ReadVehicle("midsize_suv");
  const Vehicle back = ParseVehicleJson(VehicleToJson(v), "round trip");
  EXPECT_EQ(back.name, v.name);
  EXPECT_DOUBLE_EQ(back.rear_track, v.rear_track);
  EXPECT_DOUBLE_EQ(back.corner(Corner::kRL).tyre_damping,
                   v.corner(Corner::kRL).tyre_damping);
}

TEST(Vehicle, RefusesEveryInvalidBodyFieldByName) {
  for (const char* field :
       {"sprung_mass", "pitch_inertia", "roll_inertia", "cg_to_front_axle",
        "cg_to_rear_axle", "front_track", "rear_track"}) {
    SCOPED_TRACE(field);
    nlohmann::json doc = ReferenceDoc();
    doc[field] = -5;
    ExpectRefused(doc, std::string(field) + " must be > 0, got -5");
    doc[field] = 0;
    ExpectRefused(doc, std::string(field) + " must be > 0, got 0");
    doc[field] = "heavy";
    ExpectRefused(doc, std::string(field) + " must be a number");
    doc.erase(field);
    ExpectRefused(doc, std::string(field) + " is missing");
  }
}

TEST(Vehicle, RefusesEveryInvalidCornerFieldByName) {
  for (const char* corner : {"FL", "FR", "RL", "RR"}) {
    for (const char* field : {"unsprung_mass", "spring_stiffness", "damper_coefficient",
                              "tyre_stiffness", "tyre_damping"}) {
      const std::string path = std::string("corners.") + corner + "." + field;
      SCOPED_TRACE(path);
      nlohmann::json doc = ReferenceDoc();
      doc["corners"][corner][field] = -5;
      ExpectRefused(doc, path + " must be > 0, got -5");
      doc["corners"][corner][field] = nullptr;
      ExpectRefused(doc, path + " must be a number");
      doc["corners"][corner].erase(field);
      ExpectRefused(doc, path + " is missing");
    }
  }
}

TEST(Vehicle, RefusesNonFiniteNumbers) {
  std::string text = ReferenceDoc().dump();
  const std::string key = "\"sprung_mass\":1460.0";
  const auto at = text.find(key);
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, key.size(), "\"sprung_mass\":1e999");
  try {
    ParseVehicleJson(text, "car.json");
    ADD_FAILURE() << "accepted an infinite sprung_mass";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("car.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1e999"), std::string::npos) << e.what();
  }
}

TEST(Vehicle, RefusesMissingCornerUnknownFieldAndBadName) {
  nlohmann::json doc = ReferenceDoc();
  doc["corners"].erase("RL");
  ExpectRefused(doc, "corners.RL is missing");
  doc = ReferenceDoc();
  doc["sprung_mas"] = 1;
  ExpectRefused(doc, "unknown field sprung_mas");
  doc = ReferenceDoc();
  doc["corners"]["FL"]["spring_rate"] = 1;
  ExpectRefused(doc, "unknown field corners.FL.spring_rate");
  doc = ReferenceDoc();
  doc["name"] = 3;
  ExpectRefused(doc, "name must be a non-empty string");
}

TEST(Vehicle, RefusesMixedUnits) {
  nlohmann::json doc = ReferenceDoc();
  doc["sprung_mass"] = 1.46;  // tonnes
  ExpectRefused(doc, "sprung_mass must be 10-100000 kg, got 1.46");
  doc["sprung_mass"] = 150;  // in range, but lighter than the wheels (4 x 35.5-40 kg)
  ExpectRefused(doc, "must be lighter than sprung_mass");
  doc = ReferenceDoc();
  doc["corners"]["RR"]["tyre_stiffness"] = 1e12;
  ExpectRefused(doc, "corners.RR.tyre_stiffness must be 1000-1e+09 N/m, got 1e+12");
}

TEST(Vehicle, SyntaxErrorNamesTheLine) {
  try {
    ParseVehicleJson("{\n  \"name\": \"x\",\n  \"sprung_mass\": ,\n}", "car.json");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("car.json:3"), std::string::npos) << e.what();
  }
}

TEST(Vehicle, MissingFileIsBadInput) {
  try {
    ReadVehicle("/nonexistent/car.json");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/car.json"), std::string::npos);
  }
}

// A mistyped shipped name is neither a file nor a shipped vehicle: the message lists
// the names there are.
TEST(Vehicle, UnknownNameListsTheShippedVehicles) {
  try {
    ReadVehicle("midsize_SUV");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    const std::string message = e.what();
    EXPECT_NE(message.find("vehicle midsize_SUV"), std::string::npos) << message;
    for (const char* name : {"reference_sedan", "midsize_suv"})
      EXPECT_NE(message.find(name), std::string::npos) << message;
  }
}


std::string WriteLayout(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/suspcal_layout_" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Layout, ReadsAccelerometersAndGyrosWithTheirUnits) {
  const SensorLayout layout = ReadLayout(WriteLayout(
      "imu.json",
      R"({"sensors": [{"name": "az", "x": 0.6, "y": -0.3, "unit": "mg", "sign": -1},
                      {"name": "gy", "kind": "angular_rate", "axis": "pitch",
                       "unit": "deg/s", "scale": 1.02},
                      {"name": "gx", "kind": "angular_rate", "axis": "roll"},
                      {"name": "hub", "kind": "wheel_acceleration", "corner": "RR",
                       "unit": "g"}]})"));
  ASSERT_EQ(layout.size(), 4);
  EXPECT_EQ(layout.sensors[0].kind, SensorKind::kBodyAcceleration);
  EXPECT_EQ(layout.sensors[0].sign, -1);
  EXPECT_EQ(layout.sensors[0].unit, "mg");
  EXPECT_EQ(layout.sensors[1].kind, SensorKind::kPitchRate);
  EXPECT_DOUBLE_EQ(layout.sensors[1].scale, 1.02);
  EXPECT_EQ(layout.sensors[2].kind, SensorKind::kRollRate);
  EXPECT_EQ(layout.sensors[3].kind, SensorKind::kWheelAcceleration);
  EXPECT_EQ(layout.sensors[3].corner, Corner::kRR);
  EXPECT_TRUE(layout.HasWheelSensor());
  // Written and read back, the layout is the same.
  const nlohmann::ordered_json written = {{"sensors", internal::LayoutJson(layout)}};
  const SensorLayout again = ReadLayout(WriteLayout("again.json", written.dump()));
  ASSERT_EQ(again.size(), 4);
  EXPECT_EQ(again.sensors[3].kind, SensorKind::kWheelAcceleration);
  EXPECT_EQ(again.sensors[3].corner, Corner::kRR);
  EXPECT_EQ(again.sensors[3].unit, "g");
}

TEST(Layout, RefusesEachBadEntryByName) {
  const std::vector<std::pair<std::string, std::string>> refused = {
      {R"({"name": "a", "kind": "strain", "x": 0, "y": 0})", "sensors[0].kind must be"},
      {R"({"name": "a", "x": 0})", "sensors[0].y is missing"},
      {R"({"name": "a", "kind": "angular_rate"})", "sensors[0].axis is missing"},
      {R"({"name": "a", "kind": "angular_rate", "axis": "yaw"})",
       "sensors[0].axis must be pitch or roll"},
      {R"({"name": "a", "kind": "wheel_acceleration"})", "sensors[0].corner is missing"},
      {R"({"name": "a", "kind": "wheel_acceleration", "corner": "front"})",
       "sensors[0].corner must be FL, FR, RL or RR"},
      {R"({"name": "a", "x": 0, "y": 0, "sign": 2})", "sensors[0].sign must be 1 or -1"},
      {R"({"name": "a", "x": 0, "y": 0, "scale": -1})", "sensors[0].scale"},
      {R"({"name": "a", "x": 0, "y": 0, "place": "roof"})", "place"}};
  for (const auto& [entry, expected] : refused) {
    const std::string path = WriteLayout("bad.json", R"({"sensors": [)" + entry + "]}");
    try {
      ReadLayout(path);
      ADD_FAILURE() << entry << ": accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
          << entry << ": " << e.what();
    }
  }
}

// Every JSON output goes through DumpFinite: a NaN that a computation left is refused
// by its place in the file, never written as a silent null.
TEST(JsonOutput, ANumberThatIsNotFiniteIsRefusedByItsPlace) {
  nlohmann::ordered_json doc = {{"modes", {{{"f", 1.0}}, {{"f", std::nan("")}}}}};
  try {
    internal::DumpFinite(doc, 2, "modes.json");
    ADD_FAILURE() << "a NaN was written";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kComputation);
    EXPECT_NE(std::string(e.what()).find("modes.json: its value at /modes/1/f is not finite"),
              std::string::npos)
        << e.what();
  }
  doc["modes"][1]["f"] = nullptr;  // "not known", said on purpose
  EXPECT_EQ(internal::DumpFinite(doc, -1, "modes.json"),
            "{\"modes\":[{\"f\":1.0},{\"f\":null}]}\n");
}

}  // namespace
}  // namespace suspcal
