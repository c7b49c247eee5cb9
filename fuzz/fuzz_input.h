// The shared part of suspcal's fuzz targets: each takes the fuzzer's bytes as the
// content of a file and calls a reader on its path, as the command line would. A reader
// may refuse the file with suspcal::Error; any other exception, a crash, a sanitizer
// report, a hang or a result that breaks the reader's promises is a finding.
#ifndef SUSPCAL_FUZZ_FUZZ_INPUT_H_
#define SUSPCAL_FUZZ_FUZZ_INPUT_H_

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "suspcal/error.h"

namespace suspcal::fuzz {

// Writes `size` bytes to one file per process under $TMPDIR (or /tmp), named with
// `extension`, and returns its path; the file is overwritten by the next input.
inline std::string InputFile(const std::uint8_t* data, std::size_t size,
                             const char* extension) {
  const char* dir = std::getenv("TMPDIR");
  const std::string path = std::string(dir != nullptr && *dir ? dir : "/tmp") +
                           "/suspcal_fuzz_" + std::to_string(::getpid()) + extension;
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr || std::fwrite(data, 1, size, file) != size || std::fclose(file)) {
    std::perror(path.c_str());
    std::abort();  // the machine, not the input: stop the run
  }
  return path;
}

// Stops the run with a message when a reader's promise is broken.
inline void Require(bool condition, const char* promise) {
  if (!condition) {
    std::fprintf(stderr, "broken promise: %s\n", promise);
    std::abort();
  }
}

// Calls `read(path)`: a suspcal::Error is the reader's refusal; anything else escapes
// to the fuzzer as a finding.
template <typename Read>
void ReadOrRefuse(const std::string& path, const Read& read) {
  try {
    read(path);
  } catch (const suspcal::Error&) {
  }
}

}  // namespace suspcal::fuzz

#endif  // SUSPCAL_FUZZ_FUZZ_INPUT_H_
