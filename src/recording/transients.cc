#include "suspcal/recording/transients.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "internal/statistics.h"

namespace suspcal {
namespace {

constexpr int kBlock = 64;  // samples per accumulated block

}  // namespace

std::vector<SampleRange> MergeRanges(const std::vector<SampleRange>& sorted) {
  std::vector<SampleRange> out;
  for (const SampleRange& r : sorted) {
    if (!out.empty() && r.first <= out.back().end) {
      out.back().end = std::max(out.back().end, r.end);
    } else {
      out.push_back(r);
    }
  }
  return out;
}

bool TransientOptions::IsValid(std::string* error) const {
  if (window_s > 0 && std::isfinite(window_s) && threshold > 0 && guard_s >= 0 &&
      std::isfinite(guard_s) && max_fraction > 0 && max_fraction < 1) {
    return true;
  }
  if (error != nullptr) {
    *error = fmt::format(
        "transients: window must be > 0 s, threshold > 0, guard >= 0 s and the largest "
        "fraction in (0, 1); got {:g} s, {:g}, {:g} s, {:g}",
        window_s, threshold, guard_s, max_fraction);
  }
  return false;
}

std::int64_t TransientScreen::excluded_samples() const {
  std::int64_t n = 0;
  for (const SampleRange& r : excluded) n += r.end - r.first;
  return n;
}

bool TransientScreen::Excludes(std::int64_t sample) const {
  const auto after = std::upper_bound(
      excluded.begin(), excluded.end(), sample,
      [](std::int64_t s, const SampleRange& r) { return s < r.first; });
  return after != excluded.begin() && sample < std::prev(after)->end;
}

std::string TransientScreen::Report() const {
  if (non_stationary) {
    return fmt::format(
        "The record is not stationary: {:.0f} % of it lies far from its typical level, "
        "too much to leave out as transients; it is analysed whole.\n",
        100 * transient_fraction);
  }
  std::string out;
  for (size_t k = 0; k < excluded.size(); ++k) {
    out += fmt::format(
        "Left out {:.1f}-{:.1f} s as a transient ({} at {:.1f} times its typical RMS): "
        "the correlations and spectra assume a stationary response.\n",
        excluded[k].first / sample_rate_hz, excluded[k].end / sample_rate_hz,
        channels[k], level_ratios[k]);
  }
  return out;
}

TransientDetector::TransientDetector(int channels, const TransientOptions& options)
    : options_(options), channels_(channels) {}

void TransientDetector::Add(const Eigen::Ref<const Eigen::VectorXd>& sample) {
  if (!options_.enabled) return;
  if (samples_ % kBlock == 0) {
    sums_.resize(sums_.size() + channels_, 0.0);
    squares_.resize(squares_.size() + channels_, 0.0);
  }
  double* sum = sums_.data() + sums_.size() - channels_;
  double* square = squares_.data() + squares_.size() - channels_;
  for (int c = 0; c < channels_; ++c) {
    sum[c] += sample(c);
    square[c] += sample(c) * sample(c);
  }
  ++samples_;
}

TransientScreen TransientDetector::Finish(double sample_rate_hz,
                                          const std::vector<std::string>& channels) const {
  TransientScreen screen;
  screen.samples = samples_;
  screen.sample_rate_hz = sample_rate_hz;
  const std::int64_t blocks = static_cast<std::int64_t>(sums_.size()) / channels_;
  const std::int64_t per_window = std::max<std::int64_t>(
      1, std::llround(options_.window_s * sample_rate_hz / kBlock));
  const std::int64_t windows = blocks / per_window;  // whole windows only
  constexpr std::int64_t kFewestWindows = 8;
  if (!options_.enabled || windows < kFewestWindows) return screen;
  // Per channel, the log mean square of each window about its own mean.
  std::vector<std::vector<double>> level(channels_, std::vector<double>(windows));
  const double n = static_cast<double>(per_window * kBlock);
  for (std::int64_t w = 0; w < windows; ++w) {
    for (int c = 0; c < channels_; ++c) {
      double sum = 0, square = 0;
      for (std::int64_t b = w * per_window; b < (w + 1) * per_window; ++b) {
        sum += sums_[b * channels_ + c];
        square += squares_[b * channels_ + c];
      }
      level[c][w] = std::log(std::max(square / n - (sum / n) * (sum / n), 1e-300));
    }
  }
  std::vector<SampleRange> ranges;
  std::vector<std::pair<int, double>> worst;  // per range: channel, log excess
  const std::int64_t guard = std::llround(options_.guard_s * sample_rate_hz);
  std::vector<double> median(channels_), spread(channels_);
  for (int c = 0; c < channels_; ++c) {
    median[c] = internal::Median(level[c]);
    spread[c] = internal::RobustStd(level[c], median[c]);
  }
  std::int64_t flagged = 0;
  for (std::int64_t w = 0; w < windows; ++w) {
    int channel = -1;
    double excess = 0;
    for (int c = 0; c < channels_; ++c) {
      if (!(spread[c] > 0)) continue;  // a level that never moves has no outliers
      const double z = (level[c][w] - median[c]) / spread[c];
      if (z > options_.threshold && level[c][w] - median[c] > excess) {
        channel = c;
        excess = level[c][w] - median[c];
      }
    }
    if (channel < 0) continue;
    ++flagged;
    const std::int64_t first = w * per_window * kBlock;
    ranges.push_back({std::max<std::int64_t>(0, first - guard),
                      std::min(samples_, first + per_window * kBlock + guard)});
    worst.push_back({channel, excess});
  }
  screen.transient_fraction = static_cast<double>(flagged) / windows;
  if (ranges.empty()) return screen;
  const std::vector<SampleRange> merged = MergeRanges(ranges);
  std::int64_t excluded = 0;
  for (const SampleRange& r : merged) excluded += r.end - r.first;
  if (excluded > options_.max_fraction * samples_) {
    screen.non_stationary = true;
    return screen;
  }
  screen.excluded = merged;
  // Each merged range's worst window.
  for (const SampleRange& r : merged) {
    int channel = 0;
    double excess = -1;
    for (size_t k = 0; k < ranges.size(); ++k) {
      if (ranges[k].first >= r.first && ranges[k].end <= r.end &&
          worst[k].second > excess) {
        channel = worst[k].first;
        excess = worst[k].second;
      }
    }
    screen.channels.push_back(channels[channel]);
    screen.level_ratios.push_back(std::exp(excess / 2));
  }
  return screen;
}

TransientScreen ScreenTransients(const Eigen::Ref<const Eigen::MatrixXd>& data,
                                 double sample_rate_hz,
                                 const std::vector<std::string>& channels,
                                 const TransientOptions& options) {
  TransientDetector detector(static_cast<int>(data.rows()), options);
  for (Eigen::Index i = 0; i < data.cols(); ++i) detector.Add(data.col(i));
  return detector.Finish(sample_rate_hz, channels);
}

}  // namespace suspcal
