// A sensor layout file as `--layout FILE` reads it; a layout it accepts is valid.
#include "fuzz/fuzz_input.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/vehicle_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = suspcal::fuzz::InputFile(data, size, ".json");
  try {
    const suspcal::SensorLayout layout = suspcal::ReadLayout(path);
    suspcal::fuzz::Require(layout.IsValid(nullptr), "a layout read is valid");
  } catch (const suspcal::Error&) {
  }
  return 0;
}
