// A fleet baseline file as `calibrate --baseline FILE` reads it.
#include "fuzz/fuzz_input.h"
#include "suspcal/health/baseline_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  suspcal::fuzz::ReadOrRefuse(
      suspcal::fuzz::InputFile(data, size, ".json"),
      [](const std::string& path) { suspcal::ReadBaseline(path); });
  return 0;
}
