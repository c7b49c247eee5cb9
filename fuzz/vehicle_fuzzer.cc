// A vehicle file as `--vehicle FILE` reads it. A vehicle it accepts is valid, writes
// back to the same text, and has finite modes or a computation error.
#include "fuzz/fuzz_input.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using suspcal::fuzz::Require;
  const std::string path = suspcal::fuzz::InputFile(data, size, ".json");
  suspcal::Vehicle vehicle;
  try {
    vehicle = suspcal::ReadVehicle(path);
  } catch (const suspcal::Error&) {
    return 0;
  }
  Require(vehicle.IsValid(nullptr), "a vehicle read is valid");
  const std::string text = suspcal::VehicleToJson(vehicle);
  Require(suspcal::VehicleToJson(suspcal::ParseVehicleJson(text, "written")) == text,
          "a vehicle written reads back the same");
  try {
    for (const suspcal::Mode& mode :
         suspcal::ComputeModes(vehicle, suspcal::CornerLayout(vehicle))) {
      Require(mode.shape.allFinite(), "finite mode shapes");
    }
  } catch (const suspcal::Error& e) {
    Require(e.kind() == suspcal::ErrorKind::kComputation,
            "a valid vehicle's modes fail only as a computation");
  }
  return 0;
}
