// A monitor reference file as `monitor --reference FILE` reads it (one reference or
// several orders').
#include "fuzz/fuzz_input.h"
#include "suspcal/monitor/monitor_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  suspcal::fuzz::ReadOrRefuse(
      suspcal::fuzz::InputFile(data, size, ".json"),
      [](const std::string& path) { suspcal::ReadMonitorReferences(path); });
  return 0;
}
