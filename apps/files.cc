// The checks of a command's input and output files made before it computes anything.
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "apps/commands.h"
#include "suspcal/error.h"

namespace suspcal::apps {
namespace {

// The directory a path's file goes into.
std::string DirectoryOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

bool SameFile(const struct stat& a, const struct stat& b) {
  return a.st_dev == b.st_dev && a.st_ino == b.st_ino;
}

}  // namespace

void CheckFiles(const std::vector<std::string>& inputs, const std::vector<NamedPath>& outputs) {
  std::vector<struct stat> input_files;
  for (const std::string& input : inputs) {
    struct stat s;
    if (!input.empty() && ::stat(input.c_str(), &s) == 0) input_files.push_back(s);
  }
  std::vector<std::pair<const NamedPath*, struct stat>> existing;
  for (const NamedPath& output : outputs) {
    if (output.path.empty()) continue;
    struct stat s;
    if (::stat(output.path.c_str(), &s) == 0) {
      if (S_ISDIR(s.st_mode))
        ThrowBadInput(fmt::format("{} {} is a directory, not a file", output.flag, output.path));
      for (const struct stat& input : input_files) {
        if (SameFile(s, input)) {
          ThrowBadInput(fmt::format("{} {} is one of the command's inputs: it would be "
                                    "overwritten",
                                    output.flag, output.path));
        }
      }
      for (const auto& [other, file] : existing) {
        if (SameFile(s, file) && S_ISREG(s.st_mode)) {
          ThrowBadInput(fmt::format("{} and {} name the same file {}", other->flag,
                                    output.flag, output.path));
        }
      }
      existing.push_back({&output, s});
    }
    const std::string directory = DirectoryOf(output.path);
    struct stat d;
    if (::stat(directory.c_str(), &d) != 0 || !S_ISDIR(d.st_mode)) {
      ThrowBadInput(fmt::format("{} {}: the directory {} does not exist", output.flag,
                                output.path, directory));
    }
    if (::access(directory.c_str(), W_OK) != 0) {
      ThrowBadInput(fmt::format("{} {}: the directory {} is not writable", output.flag,
                                output.path, directory));
    }
  }
  for (size_t a = 0; a < outputs.size(); ++a) {
    for (size_t b = a + 1; b < outputs.size(); ++b) {
      if (!outputs[a].path.empty() && outputs[a].path == outputs[b].path) {
        ThrowBadInput(fmt::format("{} and {} name the same file {}", outputs[a].flag,
                                  outputs[b].flag, outputs[a].path));
      }
    }
  }
}

}  // namespace suspcal::apps
