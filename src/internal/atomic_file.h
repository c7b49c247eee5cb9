// Output files that are written whole or not at all.
#ifndef SUSPCAL_INTERNAL_ATOMIC_FILE_H_
#define SUSPCAL_INTERNAL_ATOMIC_FILE_H_

#include <cstdio>
#include <string>
#include <string_view>

namespace suspcal::internal {

// Writes to a temporary file beside `path`; Commit() flushes it and renames it onto
// `path`. If the object is destroyed without Commit() (an error, an exception, SIGINT,
// SIGTERM or SIGHUP), the temporary file is removed and `path` is left untouched. A
// symbolic link is written through to its target; an existing pipe or device is
// written directly. The file keeps the mode of the one it replaces, or gets 0666 less
// the umask. A file with further hard links is not replaced but rewritten in place
// from the finished temporary file, so that every link sees the new content; should
// that copy fail, the message names the temporary file, which is kept.
class AtomicFile {
 public:
  // Throws Error (bad input) naming `path` if it is empty or a directory, or the
  // temporary file cannot be created.
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void Write(std::string_view text);
  // Puts what was written on the disk, so that Commit() has only the rename left: with
  // several outputs, flush each before committing any. Throws Error (computation) when
  // the data cannot be written (a full disk), removing the temporary file.
  void Flush();
  // Throws Error (computation) if the data cannot be flushed or the rename fails.
  void Commit();
  const std::string& path() const { return path_; }

 private:
  void Discard();  // removes the temporary file
  void CopyIntoTarget();  // the hard-linked case of Commit()

  std::string path_;
  std::string write_path_;  // path_, or the file its symbolic link names
  std::string temp_path_;   // empty when writing directly or once committed
  std::FILE* file_ = nullptr;
  bool failed_ = false;
  bool hard_linked_ = false;  // the target has other hard links
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_INTERNAL_ATOMIC_FILE_H_
