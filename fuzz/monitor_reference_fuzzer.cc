// A monitor reference file as `monitor --reference FILE` reads it (one reference or
// several orders').
#include "fuzz/fuzz_input.h"
#include "suspcal/error.h"
#include "suspcal/monitor/monitor_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = suspcal::fuzz::InputFile(data, size, ".json");
  try {
    suspcal::ReadMonitorReferences(path);
  } catch (const suspcal::Error&) {
  }
  return 0;
}
