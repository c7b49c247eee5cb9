// Reading CSV recordings (docs/identification.md §1): two passes, bounded memory.
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>

#include "suspcal/error.h"
#include "suspcal/recording/recording.h"

namespace suspcal {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    fields.push_back(Trim(line.substr(start, comma - start)));
    if (comma == std::string_view::npos) return fields;
    start = comma + 1;
  }
}

std::vector<std::string> DefaultChannels() { return {"FL", "FR", "RL", "RR"}; }

// Reads the rows of one recording file: comments skipped, header mapped to the wanted
// channels, every cell checked.
class CsvRows {
 public:
  CsvRows(const std::string& path, const std::vector<std::string>& wanted) : path_(path) {
    in_.open(path, std::ios::binary);
    if (!in_) ThrowBadInput(fmt::format("cannot open recording {}", path));
    ReadHeader(wanted.empty() ? DefaultChannels() : wanted);
  }

  bool has_time() const { return time_column_ >= 0; }
  const std::vector<std::string>& channels() const { return channels_; }
  long line() const { return line_number_; }

  // Reads the next sample; false at the end of the file.
  bool Next(double* time, Eigen::Ref<Eigen::VectorXd> values) {
    while (std::getline(in_, line_)) {
      ++line_number_;
      const std::string_view text = Trim(line_);
      if (text.empty() || text.front() == '#') continue;
      fields_ = SplitFields(text);
      if (fields_.size() != columns_) {
        ThrowBadInput(
            fmt::format("{}:{}: expected {} comma-separated fields as in the "
                        "header, got {}",
                        path_, line_number_, columns_, fields_.size()));
      }
      if (has_time()) *time = Cell(time_column_, "time");
      for (size_t c = 0; c < channel_columns_.size(); ++c) {
        values(c) = Cell(channel_columns_[c], channels_[c]);
      }
      return true;
    }
    return false;
  }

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
    const std::vector<std::string_view> names = SplitFields(text);
    columns_ = names.size();
    std::set<std::string_view> seen;
    for (size_t c = 0; c < names.size(); ++c) {
      if (names[c].empty()) {
        ThrowBadInput(fmt::format("{}:{}: column {} of the header has no name", path_,
                                  line_number_, c + 1));
      }
      double number;
      if (std::from_chars(names[c].data(), names[c].data() + names[c].size(), number)
              .ec == std::errc()) {
        ThrowBadInput(
            fmt::format("{}:{}: expected a header (time,FL,FR,RL,RR), got a "
                        "number in column {}",
                        path_, line_number_, c + 1));
      }
      if (!seen.insert(names[c]).second) {
        ThrowBadInput(fmt::format("{}:{}: channel name {} appears twice in the header",
                                  path_, line_number_, names[c]));
      }
      if (names[c] == "time") time_column_ = static_cast<int>(c);
    }
    for (const std::string& channel : wanted) {
      const auto at = std::find(names.begin(), names.end(), channel);
      if (at == names.end()) {
        ThrowBadInput(
            fmt::format("{}:{}: no channel {} in the header (have: {}); use "
                        "--layout to name other channels",
                        path_, line_number_, channel, text));
      }
      channel_columns_.push_back(static_cast<int>(at - names.begin()));
      channels_.push_back(channel);
    }
  }

  double Cell(int column, const std::string& name) const {
    const std::string_view cell = fields_[column];
    double value = 0;
    const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), value);
    if (cell.empty() || ec != std::errc() || end != cell.data() + cell.size()) {
      ThrowBadInput(fmt::format("{}:{}: column {} ({}): '{}' is not a number", path_,
                                line_number_, column + 1, name, cell));
    }
    if (!std::isfinite(value)) {
      ThrowBadInput(fmt::format("{}:{}: column {} ({}): {} is not a finite number", path_,
                                line_number_, column + 1, name, cell));
    }
    return value;
  }

  std::string path_;
  std::ifstream in_;
  std::string line_;
  long line_number_ = 0;
  size_t columns_ = 0;
  int time_column_ = -1;
  std::vector<int> channel_columns_;
  std::vector<std::string> channels_;
  std::vector<std::string_view> fields_;
};

// Running per-channel statistics of the first pass.
struct ChannelStats {
  explicit ChannelStats(int n)
      : sum(Eigen::VectorXd::Zero(n)),
        index_sum(Eigen::VectorXd::Zero(n)),
        square_sum(Eigen::VectorXd::Zero(n)),
        max(Eigen::VectorXd::Constant(n, -INFINITY)),
        min(Eigen::VectorXd::Constant(n, INFINITY)),
        at_max(Eigen::VectorXi::Zero(n)),
        at_min(Eigen::VectorXi::Zero(n)) {}

  void Add(const Eigen::VectorXd& y, std::int64_t k) {
    sum += y;
    index_sum += static_cast<double>(k) * y;
    square_sum += y.cwiseAbs2();
    for (Eigen::Index c = 0; c < y.size(); ++c) {
      Track(y(c), &max(c), &at_max(c), std::greater<double>());
      Track(y(c), &min(c), &at_min(c), std::less<double>());
    }
  }

  template <typename Better>
  static void Track(double value, double* extreme, int* count, Better better) {
    if (better(value, *extreme)) {
      *extreme = value;
      *count = 1;
    } else if (value == *extreme) {
      ++*count;
    }
  }

  Eigen::VectorXd sum, index_sum, square_sum, max, min;
  Eigen::VectorXi at_max, at_min;
};

void CheckChannels(const std::string& path, const RecordingOptions& options,
                   const ChannelStats& stats, RecordingInfo* info) {
  const double n = static_cast<double>(info->samples);
  // Least squares y = mean + slope (k - (n-1)/2): sum of (k - kbar)² = n (n² - 1) / 12.
  const double k_bar = 0.5 * (n - 1);
  const double k_spread = n * (n * n - 1) / 12.0;
  info->mean = stats.sum / n;
  info->slope = (stats.index_sum - k_bar * stats.sum) / k_spread;
  const Eigen::VectorXd variance = (stats.square_sum / n - info->mean.cwiseAbs2() -
                                    info->slope.cwiseAbs2() * k_spread / n)
                                       .cwiseMax(0.0);
  info->rms = variance.cwiseSqrt();
  for (size_t c = 0; c < info->channels.size(); ++c) {
    const std::string& name = info->channels[c];
    if (stats.max(c) == stats.min(c) ||
        !(info->rms(c) > 1e-12 * std::abs(info->mean(c)))) {
      ThrowBadInput(
          fmt::format("{}: channel {} is constant ({} m/s²): a dead or "
                      "disconnected sensor",
                      path, name, stats.max(c)));
    }
    const int limit = std::max(3, static_cast<int>(std::ceil(options.clip_fraction * n)));
    for (const auto& [count, value, which] :
         {std::tuple{stats.at_max(c), stats.max(c), "maximum"},
          std::tuple{stats.at_min(c), stats.min(c), "minimum"}}) {
      if (count >= limit) {
        ThrowBadInput(
            fmt::format("{}: channel {} is clipped: {} samples ({:.2f} %) sit at "
                        "its {} {} m/s²",
                        path, name, count, 100.0 * count / n, which, value));
      }
    }
  }
}

}  // namespace

bool RecordingOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (!std::isfinite(sample_rate_hz) || sample_rate_hz < 0) {
    return fail(
        fmt::format("sampling rate must be > 0 Hz (or 0 = from the time column), "
                    "got {}",
                    sample_rate_hz));
  }
  if (!(time_tolerance > 0 && time_tolerance < 0.5)) {
    return fail(
        fmt::format("time tolerance must be in (0, 0.5), got {}", time_tolerance));
  }
  if (!(clip_fraction > 0 && clip_fraction < 1)) {
    return fail(fmt::format("clip fraction must be in (0, 1), got {}", clip_fraction));
  }
  if (!transients.IsValid(error)) return false;
  std::set<std::string> seen;
  for (const std::string& c : channels) {
    if (c.empty() || !seen.insert(c).second) {
      return fail(fmt::format("channel names must be unique and non-empty, got '{}'", c));
    }
  }
  return true;
}

RecordingInfo ScanRecording(const std::string& path, const RecordingOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("recording options: " + error);
  CsvRows rows(path, options.channels);
  RecordingInfo info;
  info.path = path;
  info.channels = rows.channels();
  const int n = static_cast<int>(info.channels.size());
  ChannelStats stats(n);
  TransientDetector transients(n, options.transients);
  Eigen::VectorXd y(n);
  double time = 0, first_time = 0, previous_time = 0, first_step = 0;
  while (rows.Next(&time, y)) {
    if (rows.has_time()) {
      if (info.samples == 0) first_time = time;
      if (info.samples == 1) first_step = time - first_time;
      if (info.samples >= 1) {
        const double step = time - previous_time;
        if (!(step > 0) ||
            (info.samples >= 2 &&
             std::abs(step - first_step) > options.time_tolerance * first_step)) {
          ThrowBadInput(
              fmt::format("{}:{}: time step {:g} s (from {:g} to {:g}) differs "
                          "from the first step {:g} s: sampling must be uniform",
                          path, rows.line(), step, previous_time, time, first_step));
        }
      }
      previous_time = time;
    }
    stats.Add(y, info.samples);
    transients.Add(y);
    ++info.samples;
  }
  if (info.samples < 2) {
    ThrowBadInput(
        fmt::format("{}: {} samples: a recording needs many more", path, info.samples));
  }
  if (rows.has_time()) {
    const double from_time = (info.samples - 1) / (previous_time - first_time);
    if (options.sample_rate_hz > 0 &&
        std::abs(options.sample_rate_hz - from_time) > options.time_tolerance * from_time) {
      ThrowBadInput(
          fmt::format("{}: --fs {:g} Hz disagrees with the time column ({:g} Hz)", path,
                      options.sample_rate_hz, from_time));
    }
    info.sample_rate_hz = from_time;
  } else if (options.sample_rate_hz > 0) {
    info.sample_rate_hz = options.sample_rate_hz;
  } else {
    ThrowBadInput(
        fmt::format("{}: no time column: give the sampling rate with --fs", path));
  }
  CheckChannels(path, options, stats, &info);
  info.transients = transients.Finish(info.sample_rate_hz, info.channels);
  return info;
}

void StreamMatrix(
    const Eigen::Ref<const Eigen::MatrixXd>& data, int chunk_samples,
    const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>& consume) {
  for (Eigen::Index at = 0; at < data.cols(); at += chunk_samples) {
    consume(data.middleCols(at, std::min<Eigen::Index>(chunk_samples, data.cols() - at)));
  }
}

void StreamRecording(
    const RecordingInfo& info, int chunk_samples,
    const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>& consume) {
  CsvRows rows(info.path, info.channels);
  const int n = static_cast<int>(info.channels.size());
  const double k_bar = 0.5 * (info.samples - 1);
  Eigen::MatrixXd chunk(n, chunk_samples);
  Eigen::VectorXd y(n);
  double time = 0;
  std::int64_t k = 0;
  int filled = 0;
  const bool screened = !info.transients.excluded.empty();
  while (rows.Next(&time, y)) {
    if (screened && info.transients.Excludes(k)) {
      chunk.col(filled++).setZero();
      ++k;
    } else {
      chunk.col(filled++) =
          y - info.mean - info.slope * (static_cast<double>(k++) - k_bar);
    }
    if (filled == chunk_samples) {
      consume(chunk);
      filled = 0;
    }
  }
  if (k != info.samples) {
    ThrowBadInput(fmt::format("{}: changed while it was read ({} samples, then {})",
                              info.path, info.samples, k));
  }
  if (filled > 0) consume(chunk.leftCols(filled));
}

Eigen::MatrixXd ReadRecording(const std::string& path, const RecordingOptions& options,
                              RecordingInfo* info) {
  *info = ScanRecording(path, options);
  Eigen::MatrixXd data(info->channels.size(), info->samples);
  Eigen::Index at = 0;
  StreamRecording(*info, 65536, [&](const Eigen::Ref<const Eigen::MatrixXd>& chunk) {
    data.middleCols(at, chunk.cols()) = chunk;
    at += chunk.cols();
  });
  return data;
}

SensorLayout LayoutInChannelOrder(const SensorLayout& layout,
                                  const RecordingInfo& recording) {
  SensorLayout ordered;
  for (const std::string& channel : recording.channels) {
    const auto at = std::find_if(layout.sensors.begin(), layout.sensors.end(),
                                 [&](const Sensor& s) { return s.name == channel; });
    if (at == layout.sensors.end()) {
      ThrowBadInput(fmt::format("channel {} of {} has no position in the sensor layout",
                                channel, recording.path));
    }
    ordered.sensors.push_back(*at);
  }
  return ordered;
}

}  // namespace suspcal
