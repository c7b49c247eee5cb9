// Output files that are written whole or not at all.
#ifndef SUSPCAL_INTERNAL_ATOMIC_FILE_H_
#define SUSPCAL_INTERNAL_ATOMIC_FILE_H_

#include <cstdio>
#include <string>
#include <string_view>

namespace suspcal::internal {

// Writes to a temporary file beside `path`; Commit() flushes it and renames it onto
// `path`. If the object is destroyed without Commit() (an error, an exception), the
// temporary file is removed and `path` is left untouched.
class AtomicFile {
 public:
  // Throws Error (bad input) naming `path` if the temporary file cannot be created.
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void Write(std::string_view text);
  // Throws Error (computation) if the data cannot be flushed or the rename fails.
  void Commit();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string temp_path_;
  std::FILE* file_ = nullptr;
  bool failed_ = false;
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_INTERNAL_ATOMIC_FILE_H_
