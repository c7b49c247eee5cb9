// A fleet baseline file as `calibrate --baseline FILE` reads it.
#include "fuzz/fuzz_input.h"
#include "suspcal/error.h"
#include "suspcal/health/baseline_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = suspcal::fuzz::InputFile(data, size, ".json");
  try {
    suspcal::ReadBaseline(path);
  } catch (const suspcal::Error&) {
  }
  return 0;
}
