// CSV recordings: "# ..." comment lines, a header, one comma-separated row per sample.
#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <fstream>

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
    while (std::getline(in_, line_)) {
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
    while (!found && std::getline(in_, line_)) {
      ++line_number_;
      text = Trim(line_);
      found = !text.empty() && text.front() != '#';
    }
    if (!found) {
      ThrowBadInput(fmt::format("{}: empty recording: no header line", path_));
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
      ThrowBadInput(fmt::format("{}:{}: column {} ({}): '{}' is not a number", path_,
                                line_number_, column + 1, names_[column], cell));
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
  if (EndsWith(path, ".mat") || EndsWith(path, ".MAT")) return OpenMatSource(path, wanted);
  return OpenCsvSource(path, wanted);
}

}  // namespace suspcal::internal
