// CSV recordings: "# ..." comment lines, a header, one comma-separated row per sample.
#include <fmt/format.h>

#include <sys/stat.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <string>

#include "recording/internal/row_source.h"
#include "suspcal/error.h"

namespace suspcal::internal {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

// The longest line read: a recording's rows are some hundred bytes.
constexpr std::size_t kMaxLineBytes = 1u << 20;
// The longest cell a message quotes.
constexpr std::size_t kQuotedCell = 40;

std::string_view Excerpt(std::string_view s) {
  return s.size() <= kQuotedCell ? s : s.substr(0, kQuotedCell);
}

// The next line of `in` without its '\n' into `line`; false at the end of the file.
// Throws Error (bad input) for a line longer than kMaxLineBytes.
bool ReadLine(std::istream& in, std::string* line, const std::string& path, long number) {
  line->clear();
  std::streambuf* buffer = in.rdbuf();
  for (int c = buffer->sbumpc(); c != std::char_traits<char>::eof(); c = buffer->sbumpc()) {
    if (c == '\n') return true;
    if (line->size() == kMaxLineBytes) {
      ThrowBadInput(fmt::format("{}:{}: a line longer than {} bytes: not a recording's",
                                path, number, kMaxLineBytes));
    }
    line->push_back(static_cast<char>(c));
  }
  return !line->empty();
}

void SplitFields(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    fields->push_back(Trim(line.substr(start, comma - start)));
    if (comma == std::string_view::npos) return;
    start = comma + 1;
  }
}

class CsvSource : public RowSource {
 public:
  CsvSource(const std::string& path, const std::vector<std::string>& wanted)
      : path_(path) {
    in_.open(path, std::ios::binary);
    if (!in_) ThrowBadInput(fmt::format("cannot open recording {}", path));
    ReadHeader(wanted);
  }

  bool Next(double* time, Eigen::Ref<Eigen::VectorXd> values) override {
    while (ReadLine(in_, &line_, path_, line_number_ + 1)) {
      ++line_number_;
      const std::string_view text = Trim(line_);
      if (text.empty() || text.front() == '#') continue;
      SplitFields(text, &fields_);
      if (fields_.size() != names_.size()) {
        ThrowBadInput(
            fmt::format("{}:{}: expected {} comma-separated fields as in the "
                        "header, got {}",
                        path_, line_number_, names_.size(), fields_.size()));
      }
      if (has_time()) *time = Cell(columns_.time_column);
      if (has_speed()) speed_ = Cell(columns_.speed_column);
      for (size_t c = 0; c < columns_.channel_columns.size(); ++c) {
        values(c) = Cell(columns_.channel_columns[c]);
      }
      return true;
    }
    return false;
  }

  double speed() const override { return speed_; }
  long position() const override { return line_number_; }
  std::string Where(long position) const override {
    return fmt::format("{}:{}", path_, position);
  }
  const char* row_noun() const override { return "line"; }

 private:
  void ReadHeader(const std::vector<std::string>& wanted) {
    std::string_view text;
    bool found = false;
    while (!found && ReadLine(in_, &line_, path_, line_number_ + 1)) {
      ++line_number_;
      // A byte order mark (some editors write one) before the first line.
      if (line_number_ == 1 && line_.rfind("\xEF\xBB\xBF", 0) == 0) line_.erase(0, 3);
      text = Trim(line_);
      found = !text.empty() && text.front() != '#';
    }
    if (!found) {
      ThrowBadInput(fmt::format("{}: empty recording: no header line", path_));
    }
    if (text.find('\r') != std::string_view::npos) {
      ThrowBadInput(fmt::format("{}: its lines end in a carriage return alone; convert "
                                "them to LF or CR LF line ends",
                                path_));
    }
    SplitFields(text, &fields_);
    for (size_t c = 0; c < fields_.size(); ++c) {
      double number;
      const std::string_view f = fields_[c];
      if (!f.empty() && std::from_chars(f.data(), f.data() + f.size(), number).ec ==
                            std::errc()) {
        ThrowBadInput(
            fmt::format("{}:{}: expected a header (time,FL,FR,RL,RR), got a "
                        "number in column {}",
                        path_, line_number_, c + 1));
      }
      names_.emplace_back(f);
    }
    columns_ = MapColumns(names_, wanted, Where(line_number_), "column", "the header");
  }

  double Cell(int column) const {
    const std::string_view cell = fields_[column];
    double value = 0;
    const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), value);
    if (cell.empty() || ec != std::errc() || end != cell.data() + cell.size()) {
      ThrowBadInput(fmt::format("{}:{}: column {} ({}): '{}'{} is not a number", path_,
                                line_number_, column + 1, Excerpt(names_[column]),
                                Excerpt(cell), cell.size() > kQuotedCell ? "..." : ""));
    }
    if (!std::isfinite(value)) {
      ThrowBadInput(fmt::format("{}:{}: column {} ({}): {} is not a finite number", path_,
                                line_number_, column + 1, names_[column], cell));
    }
    return value;
  }

  std::string path_;
  std::ifstream in_;
  std::string line_;
  long line_number_ = 0;
  std::vector<std::string> names_;
  std::vector<std::string_view> fields_;
  double speed_ = 0;
};

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

std::unique_ptr<RowSource> OpenCsvSource(const std::string& path,
                                         const std::vector<std::string>& wanted) {
  return std::make_unique<CsvSource>(path, wanted);
}

std::unique_ptr<RowSource> OpenRowSource(const std::string& path,
                                         const std::vector<std::string>& wanted) {
  // The reader scans a recording, then streams it: it must be a file it can read twice.
  struct stat status;
  if (::stat(path.c_str(), &status) != 0)
    ThrowBadInput(fmt::format("cannot open recording {}", path));
  if (S_ISDIR(status.st_mode))
    ThrowBadInput(fmt::format("recording {} is a directory, not a file", path));
  if (!S_ISREG(status.st_mode)) {
    ThrowBadInput(fmt::format("recording {} is not a regular file (a pipe or a device): "
                              "it is read twice, so save it to a file first",
                              path));
  }
  if (EndsWith(path, ".mat") || EndsWith(path, ".MAT")) return OpenMatSource(path, wanted);
  return OpenCsvSource(path, wanted);
}

}  // namespace suspcal::internal
