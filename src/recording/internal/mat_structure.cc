#include "recording/internal/mat_structure.h"

#include <fmt/format.h>
#include <sys/stat.h>
#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <memory>
#include <vector>

#include "suspcal/error.h"

namespace suspcal::internal {
namespace {

// Data types and array classes of the format.
enum : std::uint32_t { kInt32 = 5, kUint32 = 6, kMatrix = 14, kCompressed = 15 };
enum : std::uint32_t { kCellClass = 1, kStructClass = 2, kObjectClass = 3 };
constexpr std::uint32_t kComplexFlag = 0x800;
constexpr int kHeaderBytes = 128;
constexpr int kDeepest = 16;
// Deflate's largest ratio of inflated to deflated size, about 1032:1 (zlib's
// technical details), with room for the stream's header.
constexpr double kLargestInflation = 1100;
constexpr std::size_t kInflatedHead = 64 << 10;

// Bytes of one element of each data type (1 int8 ... 18 utf32); 0 for the types
// numeric data cannot have (reserved, matrix, compressed).
constexpr int kTypeBytes[] = {0, 1, 1, 2, 2, 4, 4, 4, 0, 8, 0, 0, 8, 8, 0, 0, 1, 2, 4};

int TypeBytes(std::uint32_t type) {
  return type < std::size(kTypeBytes) ? kTypeBytes[type] : 0;
}

bool NumericClass(std::uint32_t c) { return c >= 6 && c <= 15; }

// Bytes read at an offset: the file, or the inflated head of a compressed element.
class Bytes {
 public:
  virtual ~Bytes() = default;
  // False when [at, at + n) is not available.
  virtual bool Read(std::uint64_t at, void* out, std::size_t n) const = 0;
};

class FileBytes : public Bytes {
 public:
  explicit FileBytes(std::FILE* file) : file_(file) {}
  bool Read(std::uint64_t at, void* out, std::size_t n) const override {
    return ::fseeko(file_, static_cast<off_t>(at), SEEK_SET) == 0 &&
           std::fread(out, 1, n, file_) == n;
  }

 private:
  std::FILE* file_;
};

class MemoryBytes : public Bytes {
 public:
  explicit MemoryBytes(std::vector<unsigned char> data) : data_(std::move(data)) {}
  bool Read(std::uint64_t at, void* out, std::size_t n) const override {
    if (at > data_.size() || n > data_.size() - at) return false;
    std::memcpy(out, data_.data() + at, n);
    return true;
  }

 private:
  std::vector<unsigned char> data_;
};

struct Tag {
  std::uint32_t type = 0;
  std::uint64_t begin = 0, size = 0, next = 0;  // its data, and the next element
};

class Walker {
 public:
  Walker(const Bytes& bytes, bool swap, std::string where)
      : bytes_(bytes), swap_(swap), where_(std::move(where)) {}

  // The tag at `at`, whose data must end by `end`; false when the bytes are not
  // available (past an inflated head).
  bool ReadTag(std::uint64_t at, std::uint64_t end, bool padded, Tag* tag) const {
    std::uint32_t w[2];
    if (!ReadWords(at, w, 2)) return false;
    if (w[0] >> 16) {  // the small element form: type and size in one word
      tag->type = w[0] & 0xffff;
      tag->size = w[0] >> 16;
      tag->begin = at + 4;
      tag->next = at + 8;
      if (tag->size > 4) Fail(at, fmt::format("a small element of {} bytes", tag->size));
    } else {
      tag->type = w[0];
      tag->size = w[1];
      tag->begin = at + 8;
      tag->next = tag->begin + (padded ? (tag->size + 7) / 8 * 8 : tag->size);
    }
    if (tag->begin + tag->size > end) {
      Fail(at, fmt::format("an element of {} bytes, past its end at byte {}", tag->size,
                           end));
    }
    return true;
  }

  // The sub-elements of an array whose data is [begin, end).
  void Array(std::uint64_t begin, std::uint64_t end, int depth) const {
    if (depth > kDeepest)
      Fail(begin, fmt::format("arrays nested deeper than {}", kDeepest));
    Tag flags, dims, name;
    std::uint32_t f[2];
    if (!ReadTag(begin, end, true, &flags)) return;
    if (flags.type != kUint32 || flags.size != 8)
      Fail(begin, "an array without its flags");
    if (!ReadWords(flags.begin, f, 2) || !ReadTag(flags.next, end, true, &dims)) return;
    const std::uint32_t array_class = f[0] & 0xff;
    if (dims.type != kInt32 || dims.size % 4 != 0 || dims.size < 8 || dims.size > 128)
      Fail(flags.next, "an array without dimensions");
    std::uint32_t d[32];
    if (!ReadWords(dims.begin, d, dims.size / 4)) return;
    double elements = 1;
    for (std::uint64_t k = 0; k < dims.size / 4; ++k)
      elements *= static_cast<double>(d[k]);
    if (!ReadTag(dims.next, end, true, &name)) return;
    std::uint64_t at = name.next;
    if (NumericClass(array_class)) {
      const int parts = (f[0] & kComplexFlag) ? 2 : 1;
      for (int part = 0; part < parts && at < end; ++part) {
        Tag data;
        if (!ReadTag(at, end, true, &data)) return;
        const int bytes = TypeBytes(data.type);
        if (bytes == 0 || elements * bytes > static_cast<double>(data.size)) {
          Fail(flags.next,
               fmt::format("an array of {:.0f} elements with {} bytes of data", elements,
                           data.size));
        }
        at = data.next;
      }
      return;
    }
    // Cells, structures and objects hold arrays; other classes (characters, sparse
    // matrices) plain elements. Either way each must lie inside this one.
    const bool holds_arrays = array_class == kCellClass || array_class == kStructClass ||
                              array_class == kObjectClass;
    for (Tag e; at < end; at = e.next) {
      if (!ReadTag(at, end, true, &e)) return;
      if (holds_arrays && e.type == kMatrix) Array(e.begin, e.begin + e.size, depth + 1);
    }
  }

  [[noreturn]] void Fail(std::uint64_t at, const std::string& what) const {
    ThrowBadInput(
        fmt::format("{} at byte {}: {}: a damaged MATLAB file", where_, at, what));
  }

 private:
  bool ReadWords(std::uint64_t at, std::uint32_t* w, std::size_t n) const {
    if (!bytes_.Read(at, w, 4 * n)) return false;
    for (std::size_t k = 0; k < n && swap_; ++k) w[k] = __builtin_bswap32(w[k]);
    return true;
  }

  const Bytes& bytes_;
  bool swap_;
  std::string where_;
};

// Up to kInflatedHead bytes of the zlib stream of `size` bytes at `at`.
std::vector<unsigned char> InflatedHead(const Bytes& file, std::uint64_t at,
                                        std::uint64_t size) {
  std::vector<unsigned char> in(std::min<std::uint64_t>(size, 1 << 20));
  std::vector<unsigned char> out(kInflatedHead);
  if (!file.Read(at, in.data(), in.size())) return {};
  z_stream z{};
  if (inflateInit(&z) != Z_OK) return {};
  z.next_in = in.data();
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = out.data();
  z.avail_out = static_cast<uInt>(out.size());
  inflate(&z, Z_SYNC_FLUSH);
  out.resize(out.size() - z.avail_out);
  inflateEnd(&z);
  return out;
}

}  // namespace

void CheckMatStructure(const std::string& path) {
  struct stat status;
  if (::stat(path.c_str(), &status) != 0) return;  // libmatio says why
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"),
                                                       &std::fclose);
  if (!file) return;
  const FileBytes bytes(file.get());
  unsigned char header[kHeaderBytes];
  if (!bytes.Read(0, header, kHeaderBytes)) return;
  std::uint16_t version, endian;
  std::memcpy(&version, header + 124, 2);
  std::memcpy(&endian, header + 126, 2);
  const bool swap = endian == 0x494d;  // 'I' 'M' read the other way round
  if (!swap && endian != 0x4d49) return;
  if ((swap ? __builtin_bswap16(version) : version) != 0x0100) return;  // not v5
  const std::uint64_t end = static_cast<std::uint64_t>(status.st_size);
  const Walker walker(bytes, swap, path);
  Tag e;
  for (std::uint64_t at = kHeaderBytes; at + 8 <= end; at = e.next) {
    std::uint32_t type;
    if (!bytes.Read(at, &type, 4)) return;
    const bool compressed = (swap ? __builtin_bswap32(type) : type) == kCompressed;
    walker.ReadTag(at, end, !compressed, &e);
    if (e.type == kMatrix) walker.Array(e.begin, e.begin + e.size, 0);
    if (!compressed) continue;
    const MemoryBytes head(InflatedHead(bytes, e.begin, e.size));
    const Walker inner(
        head, swap, fmt::format("{}, in the compressed element at byte {},", path, at));
    Tag matrix;
    const double largest = kLargestInflation * static_cast<double>(e.size);
    if (!inner.ReadTag(0, static_cast<std::uint64_t>(largest) + 8, true, &matrix))
      continue;
    if (matrix.type == kMatrix) inner.Array(matrix.begin, matrix.begin + matrix.size, 0);
  }
}

}  // namespace suspcal::internal
