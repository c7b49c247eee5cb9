#include "internal/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "suspcal/error.h"

namespace suspcal::internal {
namespace {

// The temporary files being written, removed by the SIGINT/SIGTERM handler: a fixed set
// of slots, as a signal handler may neither allocate nor lock.
constexpr int kSlots = 64;
std::array<std::atomic<const char*>, kSlots> temporaries{};

extern "C" void RemoveTemporariesAndReraise(int signal) {
  for (auto& slot : temporaries) {
    if (const char* path = slot.load()) ::unlink(path);
  }
  std::signal(signal, SIG_DFL);
  std::raise(signal);
}

void InstallHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int s : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old;
      // A handler the program installed itself is left alone.
      if (sigaction(s, nullptr, &old) == 0 && old.sa_handler == SIG_DFL)
        std::signal(s, RemoveTemporariesAndReraise);
    }
  });
}

void Register(const char* path) {
  for (auto& slot : temporaries) {
    const char* empty = nullptr;
    if (slot.compare_exchange_strong(empty, path)) return;
  }
}

void Unregister(const char* path) {
  for (auto& slot : temporaries) {
    const char* mine = path;
    if (slot.compare_exchange_strong(mine, nullptr)) return;
  }
}

// The mode a new file gets: 0666 less the umask.
mode_t NewFileMode() {
  const mode_t mask = ::umask(0);
  ::umask(mask);
  return 0666 & ~mask;
}

}  // namespace

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  if (path_.empty()) ThrowBadInput("an output file's name is empty");
  struct stat target;
  const bool exists = ::stat(path_.c_str(), &target) == 0;
  if (exists && S_ISDIR(target.st_mode))
    ThrowBadInput("cannot write " + path_ + ": it is a directory");
  // A symbolic link is written through: the file it names is replaced.
  if (char* resolved = exists ? ::realpath(path_.c_str(), nullptr) : nullptr) {
    write_path_ = resolved;
    std::free(resolved);
  } else {
    write_path_ = path_;
  }
  if (exists && !S_ISREG(target.st_mode)) {
    // A pipe or a device (/dev/null, /dev/stdout) is written directly.
    file_ = std::fopen(write_path_.c_str(), "w");
    if (file_ == nullptr) ThrowBadInput("cannot write " + path_ + ": " + std::strerror(errno));
    return;
  }
  hard_linked_ = exists && target.st_nlink > 1;
  std::string pattern = write_path_ + ".tmp.XXXXXX";
  const int fd = mkstemp(pattern.data());
  if (fd < 0) ThrowBadInput("cannot write " + path_ + ": " + std::strerror(errno));
  temp_path_ = pattern;
  InstallHandlers();
  Register(temp_path_.c_str());
  // The file keeps the mode of the one it replaces, or a new file's.
  ::fchmod(fd, exists ? (target.st_mode & 07777) : NewFileMode());
  file_ = fdopen(fd, "w");
  if (file_ == nullptr) {
    close(fd);
    Discard();
    ThrowBadInput("cannot write " + path_ + ": " + std::strerror(errno));
  }
}

AtomicFile::~AtomicFile() {
  if (file_ != nullptr) std::fclose(file_);
  if (!temp_path_.empty()) Discard();
}

void AtomicFile::Discard() {
  Unregister(temp_path_.c_str());
  std::remove(temp_path_.c_str());
  temp_path_.clear();
}

void AtomicFile::Write(std::string_view text) {
  if (file_ == nullptr) {  // after Flush
    failed_ = true;
    return;
  }
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) failed_ = true;
}

void AtomicFile::Flush() {
  if (file_ == nullptr) return;
  const bool direct = temp_path_.empty();
  const bool flushed =
      !failed_ && std::fflush(file_) == 0 && (direct || fsync(fileno(file_)) == 0);
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!flushed || !closed) {
    const std::string reason = std::strerror(errno);
    if (!direct) Discard();
    ThrowComputation("could not write " + path_ + ": " + reason);
  }
}

void AtomicFile::Commit() {
  Flush();
  if (hard_linked_ && !temp_path_.empty()) return CopyIntoTarget();
  const bool direct = temp_path_.empty();
  if (!direct && std::rename(temp_path_.c_str(), write_path_.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    Discard();
    ThrowComputation("could not write " + path_ + ": " + reason);
  }
  if (!direct) {
    Unregister(temp_path_.c_str());
    temp_path_.clear();
  }
}

void AtomicFile::CopyIntoTarget() {
  // Kept on a failure or a signal from here on: it holds the whole new content.
  Unregister(temp_path_.c_str());
  const std::string temp = temp_path_;
  temp_path_.clear();
  const int in = ::open(temp.c_str(), O_RDONLY);
  const int out = ::open(write_path_.c_str(), O_WRONLY | O_TRUNC);
  bool ok = in >= 0 && out >= 0;
  std::array<char, 1 << 16> buffer;
  for (ssize_t n = 1; ok && n > 0;) {
    n = ::read(in, buffer.data(), buffer.size());
    ok = n >= 0;
    for (ssize_t done = 0; ok && done < n;) {
      const ssize_t w = ::write(out, buffer.data() + done, n - done);
      ok = w > 0;
      done += w;
    }
  }
  ok = ok && ::fsync(out) == 0;
  const std::string reason = std::strerror(errno);
  if (in >= 0) ::close(in);
  if (out >= 0 && ::close(out) != 0) ok = false;
  if (!ok) {
    ThrowComputation("could not write " + path_ + ": " + reason +
                     "; its new content is in " + temp);
  }
  std::remove(temp.c_str());
}

}  // namespace suspcal::internal
