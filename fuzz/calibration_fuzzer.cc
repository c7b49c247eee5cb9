// A calibration file as `baseline`, `joint` and `fleet` read it.
#include "fuzz/fuzz_input.h"
#include "suspcal/health/calibration_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  suspcal::fuzz::ReadOrRefuse(
      suspcal::fuzz::InputFile(data, size, ".json"),
      [](const std::string& path) { suspcal::ReadCalibration(path); });
  return 0;
}
