// What reading did to a record, for the user: the clock, the offsets, the columns left
// aside, the stretches left out.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "suspcal/recording/recording.h"

namespace suspcal {
namespace {

constexpr double kStandardGravity = 9.80665;  // m/s²

}  // namespace

std::string ClockReport::Report() const {
  if (!resampled) return "";
  std::string out = fmt::format(
      "Clock: {} stamps, median step {:.4g} ms (robust spread {:.2g} ms, {:.4g} to "
      "{:.4g} ms): resampled at {:.6g} Hz by 8-point Lagrange interpolation.\n",
      stamps, 1e3 * median_step_s, 1e3 * step_spread_s, 1e3 * min_step_s,
      1e3 * max_step_s, 1.0 / median_step_s);
  for (const ClockGap& g : gaps) {
    out += fmt::format(
        "Gap of {:.4g} s before row {} of the file ({:.3f} to {:.3f} s), longer than the "
        "{:.3g} s bridged: not bridged, the record is split there.\n",
        g.to_s - g.from_s, g.line, g.from_s, g.to_s, bridged_limit_s);
  }
  return out;
}

std::vector<SampleRange> RecordingInfo::excluded() const {
  std::vector<SampleRange> all = transients.excluded;
  for (const ClockGap& g : clock.gaps) {
    if (g.samples.end > g.samples.first) all.push_back(g.samples);
  }
  std::sort(all.begin(), all.end(),
            [](const SampleRange& a, const SampleRange& b) { return a.first < b.first; });
  return MergeRanges(all);
}

std::int64_t RecordingInfo::used_samples() const {
  std::int64_t used = samples;
  for (const SampleRange& r : excluded()) used -= r.end - r.first;
  return used;
}

std::string RecordingInfo::Report() const {
  std::string out = clock.Report();
  std::string offsets;
  for (size_t c = 0; c < channels.size(); ++c) {
    const double m = mean(static_cast<Eigen::Index>(c));
    if (!(std::abs(m) > rms(static_cast<Eigen::Index>(c)))) continue;
    const bool rate = c < specs.size() && specs[c].quantity == Quantity::kAngularRate;
    const bool gravity =
        !rate && std::abs(std::abs(m) - kStandardGravity) < 0.1 * kStandardGravity;
    offsets += fmt::format("{}{} {:+.4g} {}{}", offsets.empty() ? "" : ", ", channels[c],
                           m, rate ? "rad/s" : "m/s²",
                           gravity ? " (1 g: the axis is vertical)" : "");
  }
  if (!offsets.empty()) out += "Offsets removed: " + offsets + ".\n";
  if (speed.present()) {
    out += fmt::format("Speed column {}: {:.3g} m/s median, {:.3g} to {:.3g} m/s{}.\n",
                       speed.name, speed.median_m_s, speed.min_m_s, speed.max_m_s,
                       speed.standing ? " (standing)" : speed.steady ? "" : " (not steady)");
  }
  if (!ignored_columns.empty()) {
    std::string names;
    for (const std::string& n : ignored_columns) names += (names.empty() ? "" : ", ") + n;
    out += fmt::format("Columns not in the layout, ignored: {}.\n", names);
  }
  return out + transients.Report();
}

}  // namespace suspcal
