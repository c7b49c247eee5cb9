// A calibration file as `baseline`, `joint` and `fleet` read it.
#include "fuzz/fuzz_input.h"
#include "suspcal/error.h"
#include "suspcal/health/calibration_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = suspcal::fuzz::InputFile(data, size, ".json");
  try {
    suspcal::ReadCalibration(path);
  } catch (const suspcal::Error&) {
  }
  return 0;
}
