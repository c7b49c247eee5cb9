#include "internal/atomic_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "suspcal/error.h"

namespace suspcal::internal {

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  std::string pattern = path_ + ".tmp.XXXXXX";
  const int fd = mkstemp(pattern.data());
  if (fd < 0) {
    ThrowBadInput("cannot write " + path_ + ": " + std::strerror(errno));
  }
  temp_path_ = pattern;
  file_ = fdopen(fd, "w");
  if (file_ == nullptr) {
    close(fd);
    std::remove(temp_path_.c_str());
    ThrowBadInput("cannot write " + path_ + ": " + std::strerror(errno));
  }
}

AtomicFile::~AtomicFile() {
  if (file_ != nullptr) {
    std::fclose(file_);
    std::remove(temp_path_.c_str());
  }
}

void AtomicFile::Write(std::string_view text) {
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) failed_ = true;
}

void AtomicFile::Commit() {
  const bool flushed = std::fflush(file_) == 0 && fsync(fileno(file_)) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (failed_ || !flushed || !closed ||
      std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(temp_path_.c_str());
    ThrowComputation("could not write " + path_ + ": " + reason);
  }
}

}  // namespace suspcal::internal
