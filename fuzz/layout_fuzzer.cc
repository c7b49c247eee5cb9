// A sensor layout file as `--layout FILE` reads it; a layout it accepts is valid.
#include "fuzz/fuzz_input.h"
#include "suspcal/vehicle/vehicle_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  suspcal::fuzz::ReadOrRefuse(
      suspcal::fuzz::InputFile(data, size, ".json"), [](const std::string& path) {
        suspcal::fuzz::Require(suspcal::ReadLayout(path).IsValid(nullptr),
                               "a layout read is valid");
      });
  return 0;
}
