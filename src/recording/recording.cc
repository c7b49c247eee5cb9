#include "suspcal/recording/recording.h"

#include <fmt/format.h>

#include <cassert>
#include <charconv>

#include "internal/atomic_file.h"

namespace suspcal {
namespace {

constexpr size_t kFlushBytes = 1 << 20;
constexpr int kSignificantDigits = 9;
constexpr int kTimeDigits = 15;  // integer µs stamps of a day's record stay exact

void AppendNumber(double value, std::string* out, int digits = kSignificantDigits) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value,
                                    std::chars_format::general, digits);
  assert(result.ec == std::errc());
  out->append(buffer, result.ptr);
}

}  // namespace

class CsvRecordingWriter::Impl {
 public:
  explicit Impl(const std::string& path) : file(path) {}
  internal::AtomicFile file;
  std::string buffer;
  size_t channels = 0;
};

CsvRecordingWriter::CsvRecordingWriter(const std::string& path,
                                       const std::vector<std::string>& channels,
                                       const std::vector<std::string>& comments,
                                       const std::string& time_column)
    : impl_(std::make_unique<Impl>(path)) {
  impl_->channels = channels.size();
  for (const std::string& comment : comments) impl_->buffer += "# " + comment + "\n";
  impl_->buffer += time_column;
  for (const std::string& channel : channels) impl_->buffer += "," + channel;
  impl_->buffer += "\n";
}

CsvRecordingWriter::~CsvRecordingWriter() = default;

void CsvRecordingWriter::Consume(double time,
                                 const Eigen::Ref<const Eigen::VectorXd>& accelerations) {
  assert(static_cast<size_t>(accelerations.size()) == impl_->channels);
  std::string& out = impl_->buffer;
  AppendNumber(time, &out, kTimeDigits);
  for (Eigen::Index i = 0; i < accelerations.size(); ++i) {
    out += ',';
    AppendNumber(accelerations(i), &out);
  }
  out += '\n';
  if (out.size() >= kFlushBytes) {
    impl_->file.Write(out);
    out.clear();
  }
}

void CsvRecordingWriter::Commit() {
  impl_->file.Write(impl_->buffer);
  impl_->buffer.clear();
  impl_->file.Commit();
}

}  // namespace suspcal
