// Reading recordings (docs/identification.md §1, docs/model.md §8): a pass over the
// clock, a pass over the uniform record for its statistics, then the streaming pass;
// memory is bounded by the chunk size and one stamp per row.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "internal/statistics.h"
#include "recording/internal/resampler.h"
#include "recording/internal/row_source.h"
#include "suspcal/error.h"
#include "suspcal/recording/recording.h"

namespace suspcal {
namespace {

using internal::ClockPlan;
using internal::Resampler;
using internal::RowSource;

std::vector<std::string> Names(const std::vector<ChannelSpec>& specs) {
  std::vector<std::string> names;
  for (const ChannelSpec& s : specs) names.push_back(s.name);
  if (names.empty()) names = {"FL", "FR", "RL", "RR"};
  return names;
}

// Per channel, the factor from the file's numbers to SI: sign x scale x unit.
Eigen::VectorXd SiFactors(const std::vector<ChannelSpec>& specs) {
  Eigen::VectorXd factors(static_cast<Eigen::Index>(specs.size()));
  for (size_t c = 0; c < specs.size(); ++c) {
    double unit = 1;
    internal::UnitFactor(specs[c].quantity, specs[c].unit, &unit);
    factors(static_cast<Eigen::Index>(c)) = specs[c].sign * specs[c].scale * unit;
  }
  return factors;
}

// The channels with their units resolved against the header and the options, and the
// factors from the file's numbers to SI.
std::vector<ChannelSpec> ResolveUnits(const RowSource& source, const std::string& path,
                                      const RecordingOptions& options,
                                      Eigen::VectorXd* factors) {
  const std::vector<std::string> names = Names(options.channels);
  std::vector<ChannelSpec> specs;
  factors->resize(static_cast<Eigen::Index>(names.size()));
  for (size_t c = 0; c < names.size(); ++c) {
    ChannelSpec spec = c < options.channels.size() ? options.channels[c] : names[c];
    const std::string& header = source.columns().header_units[c];
    const bool rate = spec.quantity == Quantity::kAngularRate;
    const std::string given = !spec.unit.empty() ? spec.unit : rate ? "" : options.units;
    double header_factor = 0, given_factor = 0;
    if (!header.empty() && !internal::UnitFactor(spec.quantity, header, &header_factor)) {
      ThrowBadInput(fmt::format("{}: channel {} is in {} by the header: it must be in {}",
                                path, spec.name, header,
                                internal::KnownUnits(spec.quantity)));
    }
    if (!given.empty() && !internal::UnitFactor(spec.quantity, given, &given_factor)) {
      ThrowBadInput(fmt::format("{}: channel {}: unknown unit {} (known: {})", path,
                                spec.name, given, internal::KnownUnits(spec.quantity)));
    }
    if (!header.empty() && !given.empty() && header_factor != given_factor) {
      ThrowBadInput(fmt::format("{}: channel {} is given in {}, but its header says {}",
                                path, spec.name, given, header));
    }
    spec.unit = !given.empty() ? given : !header.empty() ? header : rate ? "rad/s" : "m/s2";
    specs.push_back(spec);
  }
  *factors = SiFactors(specs);
  return specs;
}

TimeUnit ResolveTimeUnit(const RowSource& source, const std::string& path,
                         const RecordingOptions& options) {
  const TimeUnit header = source.columns().header_time_unit;
  if (options.time_unit != TimeUnit::kFromHeader && header != TimeUnit::kFromHeader &&
      options.time_unit != header) {
    ThrowBadInput(fmt::format("{}: --time-unit {} contradicts the time column's unit {}",
                              path, TimeUnitName(options.time_unit), TimeUnitName(header)));
  }
  if (options.time_unit != TimeUnit::kFromHeader) return options.time_unit;
  return header == TimeUnit::kFromHeader ? TimeUnit::kSeconds : header;
}

// Per channel: the extremes of the raw record and how many samples sit at them.
struct Extremes {
  explicit Extremes(int n)
      : max(Eigen::VectorXd::Constant(n, -INFINITY)),
        min(Eigen::VectorXd::Constant(n, INFINITY)),
        at_max(Eigen::VectorXi::Zero(n)),
        at_min(Eigen::VectorXi::Zero(n)) {}

  void Add(const Eigen::VectorXd& y) {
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

  Eigen::VectorXd max, min;
  Eigen::VectorXi at_max, at_min;
};

// The first pass: every row checked, the stamps and their lines kept. The stamps are in
// the file's unit from the first, so that integer stamps give exact steps.
struct RawPass {
  std::vector<double> times;
  std::vector<long> lines;
  std::vector<double> speeds;  // m/s, when the file has a speed column
  std::int64_t rows = 0;
};

constexpr double kFastestSpeed = 100;  // m/s: 360 km/h, no road test's

double ReadSpeed(const RowSource& source) {
  const double v = source.speed() * source.columns().speed_factor;
  if (v < 0 || v > kFastestSpeed) {
    ThrowBadInput(fmt::format("{}: speed {:g} m/s: a car's speed must be in [0, {:g}] m/s",
                              source.Where(source.position()), v, kFastestSpeed));
  }
  return v;
}

// The largest value one sample may read, SI, per channel: 1000 times the largest RMS
// the level check accepts, beyond what a unit mistake of milli-g read as g gives (which
// the level check names). Beyond it a cell is corrupt: a logger's overflow, a stray
// digit.
constexpr double kGrossFactor = 1000;

// Fewer rows than this are refused as too short before a channel's level is judged: a
// trend through two samples leaves no variance to call a channel constant by.
constexpr std::int64_t kFewestRows = 16;

Eigen::VectorXd GrossLimits(const std::vector<ChannelSpec>& specs,
                            const LevelLimits& limits) {
  Eigen::VectorXd out(specs.size());
  for (size_t c = 0; c < specs.size(); ++c) {
    const Quantity q = specs[c].quantity;
    out(c) = kGrossFactor * (q == Quantity::kAngularRate         ? limits.angular_rate_max
                             : q == Quantity::kWheelAcceleration ? limits.wheel_acceleration_max
                                                                 : limits.acceleration_max);
  }
  return out;
}

void CheckGross(const RowSource& source, const std::vector<ChannelSpec>& specs,
                const Eigen::VectorXd& gross, const Eigen::VectorXd& y) {
  for (Eigen::Index c = 0; c < y.size(); ++c) {
    if (std::abs(y(c)) <= gross(c)) continue;
    const char* si = internal::SiUnit(specs[c].quantity);
    ThrowBadInput(fmt::format("{}: channel {} reads {:.4g} {}, beyond any car's ({:g} {}, "
                              "1000 times the largest RMS accepted): a corrupt cell",
                              source.Where(source.position()), specs[c].name, y(c), si,
                              gross(c), si));
  }
}

RawPass ReadRaw(RowSource* source, const std::string& path, const Eigen::VectorXd& factors,
                const std::vector<ChannelSpec>& specs, const LevelLimits& limits,
                Extremes* extremes) {
  RawPass pass;
  const Eigen::VectorXd gross = GrossLimits(specs, limits);
  Eigen::VectorXd y(factors.size());
  double time = 0, first = 0;
  while (source->Next(&time, y)) {
    if (source->has_time()) {
      if (pass.rows == 0) first = time;
      const double t = time - first;
      if (pass.rows > 0 && !(t > pass.times.back())) {
        ThrowBadInput(fmt::format("{}: time step {:g} (from {:g} to {:g}): the time "
                                  "must increase",
                                  source->Where(source->position()), t - pass.times.back(),
                                  pass.times.back(), t));
      }
      pass.times.push_back(t);
      pass.lines.push_back(source->position());
    }
    if (source->has_speed()) pass.speeds.push_back(ReadSpeed(*source));
    const Eigen::VectorXd si = y.cwiseProduct(factors);
    CheckGross(*source, specs, gross, si);
    extremes->Add(si);
    ++pass.rows;
  }
  if (pass.rows < kFewestRows) {
    ThrowBadInput(fmt::format("{}: {} samples: too short for any analysis (the analyses "
                              "need tens of seconds of record)",
                              path, pass.rows));
  }
  return pass;
}

std::string Seconds(double s) { return fmt::format("{:.4g} s", s); }

// Each piece between gaps must be long enough to analyse; `end_s` is the last stamp's
// time.
void CheckPieces(const ClockReport& clock, double end_s, const RowSource& source,
                 const RecordingOptions& options) {
  for (size_t g = 0; g <= clock.gaps.size() && !clock.gaps.empty(); ++g) {
    const bool last = g == clock.gaps.size();
    const double from = g == 0 ? 0.0 : clock.gaps[g - 1].to_s;
    const double to = last ? end_s : clock.gaps[g].from_s;
    if (to - from >= options.min_piece_s) continue;
    const ClockGap& gap = clock.gaps[last ? g - 1 : g];
    ThrowBadInput(fmt::format(
        "{}: a gap of {} in the time column (from {} to {}) leaves a piece of {} {} "
        "it, shorter than the {} each piece must last: bridge the gap with "
        "--max-gap {:.3g} or cut the record there",
        source.Where(gap.line), Seconds(gap.to_s - gap.from_s), Seconds(gap.from_s),
        Seconds(gap.to_s), Seconds(to - from), last ? "after" : "before",
        Seconds(options.min_piece_s), 1.01 * (gap.to_s - gap.from_s)));
  }
}

// The clock of a time column: its steps, whether it is uniform, and where it has gaps.
ClockReport ReadClock(const RawPass& raw, const RowSource& source,
                      const RecordingOptions& options, TimeUnit unit) {
  ClockReport clock;
  clock.has_time = true;
  clock.time_unit = TimeUnitName(unit);
  clock.stamps = raw.rows;
  const double seconds = internal::SecondsPer(unit);
  std::vector<double> steps(raw.times.size() - 1);
  for (size_t k = 1; k < raw.times.size(); ++k) {
    steps[k - 1] = (raw.times[k] - raw.times[k - 1]) * seconds;
  }
  clock.median_step_s = internal::Median(steps);
  clock.step_spread_s = internal::RobustStd(steps, clock.median_step_s);
  clock.min_step_s = *std::min_element(steps.begin(), steps.end());
  clock.max_step_s = *std::max_element(steps.begin(), steps.end());
  clock.bridged_limit_s =
      options.max_gap_s > 0 ? options.max_gap_s : 2.5 * clock.median_step_s;
  const double tolerance = options.time_tolerance * clock.median_step_s;
  const bool jittered = clock.max_step_s - clock.median_step_s > tolerance ||
                        clock.median_step_s - clock.min_step_s > tolerance;
  for (size_t k = 0; k < steps.size(); ++k) {
    if (steps[k] > clock.bridged_limit_s) {
      clock.gaps.push_back({raw.lines[k + 1], static_cast<std::int64_t>(k + 1),
                            raw.times[k] * seconds, raw.times[k + 1] * seconds, {}});
    }
  }
  // A record with gaps is resampled too: at a uniform clock's own stamps the
  // interpolation returns the samples.
  clock.resampled = jittered || !clock.gaps.empty();
  CheckPieces(clock, raw.times.back() * seconds, source, options);
  return clock;
}

double RateFromClock(const RawPass& raw, const ClockReport& clock, const std::string& path,
                     const RecordingOptions& options, double seconds_per_unit) {
  const double rate = clock.resampled
                          ? 1.0 / clock.median_step_s
                          : (raw.rows - 1) / (raw.times.back() * seconds_per_unit);

  if (rate < 5 || rate > 1e5) {
    ThrowBadInput(fmt::format("{}: the time column, read in {}, gives {:.4g} Hz: no "
                              "vibration logger samples so; is the time in another "
                              "unit? (--time-unit s|ms|us)",
                              path, clock.time_unit, rate));
  }
  if (options.sample_rate_hz > 0 &&
      std::abs(options.sample_rate_hz - rate) > options.time_tolerance * rate) {
    ThrowBadInput(fmt::format("{}: --fs {:g} Hz disagrees with the time column ({:g} Hz)",
                              path, options.sample_rate_hz, rate));
  }
  return rate;
}

ClockPlan PlanOf(const ClockReport& clock) {
  ClockPlan plan;
  plan.resample = clock.resampled;
  plan.step_s = clock.median_step_s;
  for (const ClockGap& g : clock.gaps) plan.piece_starts.push_back(g.row);
  return plan;
}

SpeedColumn SummariseSpeed(const RawPass& raw, const std::string& name,
                           const RecordingOptions& options) {
  SpeedColumn speed;
  speed.name = name;
  std::vector<double> v = raw.speeds;
  speed.min_m_s = *std::min_element(v.begin(), v.end());
  speed.max_m_s = *std::max_element(v.begin(), v.end());
  speed.median_m_s = internal::Median(v);
  const double standing = static_cast<double>(std::count_if(
      v.begin(), v.end(), [&](double s) { return s < options.standing_speed_m_s; }));
  speed.standing_fraction = standing / static_cast<double>(v.size());
  speed.standing = speed.max_m_s < options.standing_speed_m_s;
  const double band = options.speed_tolerance * speed.median_m_s;
  speed.steady = speed.standing || (speed.max_m_s - speed.median_m_s <= band &&
                                    speed.median_m_s - speed.min_m_s <= band);
  return speed;
}

// The stretches of steady speed (SpeedColumn::stretches): a stretch goes on while each
// row's speed stays within the tolerance of the stretch's mean so far, on the same side
// of the standing speed. Rows map to grid samples by their time over the grid's step
// (by their index without a time column).
std::vector<SpeedStretch> SpeedStretches(const RawPass& raw, const RecordingInfo& info,
                                         const RecordingOptions& options,
                                         double seconds_per_unit) {
  const std::vector<double>& v = raw.speeds;
  const auto sample = [&](size_t row) -> std::int64_t {
    if (raw.times.empty() || row == 0) return static_cast<std::int64_t>(row);
    if (row >= raw.times.size()) return info.samples;
    return std::min<std::int64_t>(
        info.samples,
        std::llround(raw.times[row] * seconds_per_unit * info.sample_rate_hz));
  };
  const auto standing = [&](double speed) { return speed < options.standing_speed_m_s; };
  std::vector<SpeedStretch> stretches;
  const auto close = [&](size_t first, size_t end, std::vector<double> speeds) {
    SpeedStretch s;
    s.samples = {sample(first), sample(end)};
    s.speed_m_s = standing(speeds.front()) ? 0.0 : internal::Median(speeds);
    const double length = (s.samples.end - s.samples.first) / info.sample_rate_hz;
    if (length >= options.min_stretch_s) stretches.push_back(s);
  };
  size_t first = 0;
  double sum = 0;
  for (size_t row = 0; row < v.size(); ++row) {
    const double mean = row > first ? sum / static_cast<double>(row - first) : v[row];
    const bool same = row == first ||
                      (standing(mean) ? standing(v[row])
                                      : !standing(v[row]) &&
                                            std::abs(v[row] - mean) <=
                                                options.speed_tolerance * mean);
    if (!same) {
      close(first, row, {v.begin() + static_cast<std::ptrdiff_t>(first),
                         v.begin() + static_cast<std::ptrdiff_t>(row)});
      first = row;
      sum = 0;
    }
    sum += v[row];
  }
  close(first, v.size(), {v.begin() + static_cast<std::ptrdiff_t>(first), v.end()});
  return stretches;
}

// Feeds the uniform record, in SI units, to `emit`: the rows of `source` through the
// resampler of `plan`.
void ReadUniform(RowSource* source, const RecordingInfo& info, const Eigen::VectorXd& factors,
                 double seconds_per_unit, const Resampler::Emit& emit) {
  Resampler resampler(PlanOf(info.clock), static_cast<int>(factors.size()));
  Eigen::VectorXd y(factors.size());
  double time = 0, first = 0;
  std::int64_t row = 0;
  while (source->Next(&time, y)) {
    if (row == 0) first = time;
    resampler.Add(row++, (time - first) * seconds_per_unit, y.cwiseProduct(factors), emit);
  }
  resampler.Finish(emit);
}

// Least-squares mean and trend of the grid samples outside the gaps. The sums are of
// each sample less the channel's first (shifted data), so that a channel's offset does
// not cancel its variance away.
struct ChannelStats {
  explicit ChannelStats(int n)
      : shift(Eigen::VectorXd::Zero(n)),
        sum(Eigen::VectorXd::Zero(n)),
        index_sum(Eigen::VectorXd::Zero(n)),
        square_sum(Eigen::VectorXd::Zero(n)) {}

  void Add(const Eigen::VectorXd& y, std::int64_t k) {
    if (count == 0) shift = y;
    const Eigen::VectorXd d = y - shift;
    const double kd = static_cast<double>(k);
    ++count;
    k_sum += kd;
    k_square_sum += kd * kd;
    sum += d;
    index_sum += kd * d;
    square_sum += d.cwiseAbs2();
  }

  // Mean at the record's centre (n - 1) / 2, slope per sample, RMS about the trend.
  void Finish(std::int64_t samples, RecordingInfo* info) const {
    const double n = static_cast<double>(count);
    const double k_mean = k_sum / n;
    const double k_spread = k_square_sum - n * k_mean * k_mean;
    const Eigen::VectorXd d_mean = sum / n;
    info->slope = (index_sum - k_mean * sum) / k_spread;
    info->mean = shift + d_mean + info->slope * (0.5 * (samples - 1) - k_mean);
    const Eigen::VectorXd variance =
        ((square_sum - n * d_mean.cwiseAbs2() - info->slope.cwiseAbs2() * k_spread) / n)
            .cwiseMax(0.0);
    info->rms = variance.cwiseSqrt();
  }

  std::int64_t count = 0;
  double k_sum = 0, k_square_sum = 0;
  Eigen::VectorXd shift, sum, index_sum, square_sum;
};

void CheckConstantAndClipped(const std::string& path, const RecordingOptions& options,
                             const Extremes& e, std::int64_t rows, const RecordingInfo& info) {
  const double n = static_cast<double>(rows);
  for (size_t c = 0; c < info.channels.size(); ++c) {
    const std::string& name = info.channels[c];
    if (e.max(c) == e.min(c) || !(info.rms(c) > 1e-12 * std::abs(info.mean(c)))) {
      ThrowBadInput(fmt::format("{}: channel {} is constant ({} SI): a dead or "
                                "disconnected sensor",
                                path, name, e.max(c)));
    }
    const int limit = std::max(3, static_cast<int>(std::ceil(options.clip_fraction * n)));
    for (const auto& [count, value, which] :
         {std::tuple{e.at_max(c), e.max(c), "maximum"},
          std::tuple{e.at_min(c), e.min(c), "minimum"}}) {
      if (count >= limit) {
        ThrowBadInput(fmt::format("{}: channel {} is clipped: {} samples ({:.2f} %) sit at "
                                  "its {} {} SI",
                                  path, name, count, 100.0 * count / n, which, value));
      }
    }
  }
}

// A level no car body has is most often a unit mistake: the message names the unit
// that would put it in range.
void CheckLevels(const std::string& path, const LevelLimits& limits,
                 const RecordingInfo& info) {
  for (size_t c = 0; c < info.channels.size(); ++c) {
    const ChannelSpec& spec = info.specs[c];
    const double rms = info.rms(static_cast<Eigen::Index>(c));
    const bool rate = spec.quantity == Quantity::kAngularRate;
    const double low = rate ? limits.angular_rate_min : limits.acceleration_min;
    const bool wheel = spec.quantity == Quantity::kWheelAcceleration;
    const double high = rate    ? limits.angular_rate_max
                        : wheel ? limits.wheel_acceleration_max
                                : limits.acceleration_max;
    if (rms >= low && rms <= high) continue;
    double factor = 1;
    internal::UnitFactor(spec.quantity, spec.unit, &factor);
    const double raw = rms / (factor * spec.scale);
    std::string likely;
    double best = INFINITY;
    for (const std::string& unit : internal::UnitNames(spec.quantity)) {
      double f = 1;
      internal::UnitFactor(spec.quantity, unit, &f);
      const double level = raw * f * spec.scale;
      const double distance = std::abs(std::log(level / std::sqrt(low * high)));
      if (level >= low && level <= high && distance < best) {
        best = distance;
        likely = unit;
      }
    }
    const std::string advice =
        likely.empty()
            ? "check the sensor, its unit and its scale"
            : fmt::format("the numbers look like {}: give the unit (--units {}, or "
                          "\"unit\": \"{}\" in the layout)",
                          likely, likely, likely);
    const char* si = internal::SiUnit(spec.quantity);
    ThrowBadInput(fmt::format(
        "{}: channel {} read in {} has an RMS of {:.3g} {}, {} ({:g} {}): {}", path,
        spec.name, spec.unit, rms, si,
        rms > high ? (wheel ? "more than any car wheel's" : "more than any car body's")
                   : rate ? "below any gyro's noise" : "below any accelerometer's noise",
        rms > high ? high : low, si, advice));
  }
}

}  // namespace

double RecordSpeed(const RecordingInfo& info, const RecordingOptions& options,
                   const double* given) {
  const SpeedColumn& s = info.speed;
  if (!s.present()) return given != nullptr ? *given : 0.0;
  if (!s.steady) {
    ThrowBadInput(fmt::format(
        "{}: the speed column {} runs from {:.3g} to {:.3g} m/s (median {:.3g}), more "
        "than {:g} % either side: this takes one speed per record, so give --speed, or "
        "calibrate it, which fits each stretch of steady speed at its own",
        info.path, s.name, s.min_m_s, s.max_m_s, s.median_m_s,
        100 * options.speed_tolerance));
  }
  const double column = s.standing ? 0.0 : s.median_m_s;
  if (given != nullptr &&
      std::abs(*given - column) > std::max(options.speed_tolerance * column,
                                           options.standing_speed_m_s)) {
    ThrowBadInput(fmt::format("{}: --speed {:g} m/s disagrees with the speed column {} "
                              "({:.3g} m/s)",
                              info.path, *given, s.name, column));
  }
  return given != nullptr ? *given : column;
}

std::vector<ChannelSpec> ChannelSpecs(const SensorLayout& layout) {
  std::vector<ChannelSpec> specs;
  for (const Sensor& s : layout.sensors) {
    ChannelSpec spec(s.name);
    if (IsAngularRate(s.kind)) spec.quantity = Quantity::kAngularRate;
    if (s.kind == SensorKind::kWheelAcceleration) spec.quantity = Quantity::kWheelAcceleration;
    spec.unit = s.unit;
    spec.scale = s.scale;
    spec.sign = s.sign;
    specs.push_back(spec);
  }
  return specs;
}

const char* TimeUnitName(TimeUnit unit) {
  switch (unit) {
    case TimeUnit::kSeconds:
      return "s";
    case TimeUnit::kMilliseconds:
      return "ms";
    case TimeUnit::kMicroseconds:
      return "us";
    default:
      return "";
  }
}

bool ParseTimeUnit(const std::string& text, TimeUnit* unit) {
  for (TimeUnit u : {TimeUnit::kSeconds, TimeUnit::kMilliseconds, TimeUnit::kMicroseconds}) {
    if (text == TimeUnitName(u)) {
      *unit = u;
      return true;
    }
  }
  if (text == "µs") {
    *unit = TimeUnit::kMicroseconds;
    return true;
  }
  return false;
}

bool RecordingOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  // The rates a time column may give (RateFromClock): no vibration logger samples
  // outside them.
  if (!(sample_rate_hz == 0 || (sample_rate_hz >= 5 && sample_rate_hz <= 1e5))) {
    return fail(
        fmt::format("sampling rate must be 5 Hz - 100 kHz (or 0 = from the time column), "
                    "got {:g}",
                    sample_rate_hz));
  }
  if (!(min_stretch_s >= 0 && std::isfinite(min_stretch_s))) {
    return fail(fmt::format("the shortest stretch of steady speed must be >= 0 s, got {}",
                            min_stretch_s));
  }
  if (!(time_tolerance > 0 && time_tolerance < 0.5)) {
    return fail(
        fmt::format("time tolerance must be in (0, 0.5), got {}", time_tolerance));
  }
  if (!(max_gap_s >= 0) || !std::isfinite(max_gap_s)) {
    return fail(fmt::format("--max-gap must be >= 0 s (0 = 2.5 steps), got {}", max_gap_s));
  }
  if (!(min_piece_s >= 0) || !std::isfinite(min_piece_s)) {
    return fail(fmt::format("the shortest piece must be >= 0 s, got {}", min_piece_s));
  }
  if (!(clip_fraction > 0 && clip_fraction < 1)) {
    return fail(fmt::format("clip fraction must be in (0, 1), got {}", clip_fraction));
  }
  if (!(levels.acceleration_min > 0 && levels.acceleration_max > levels.acceleration_min &&
        levels.wheel_acceleration_max > levels.acceleration_min &&
        levels.angular_rate_min > 0 && levels.angular_rate_max > levels.angular_rate_min)) {
    return fail(fmt::format("level limits must be 0 < min < max, got {} and {} m/s² "
                            "({} m/s² on a wheel), {} and {} rad/s",
                            levels.acceleration_min, levels.acceleration_max,
                            levels.wheel_acceleration_max, levels.angular_rate_min,
                            levels.angular_rate_max));
  }
  double factor;
  if (!units.empty() && !internal::UnitFactor(Quantity::kAcceleration, units, &factor)) {
    return fail(fmt::format("--units {}: unknown unit (known: {})", units,
                            internal::KnownUnits(Quantity::kAcceleration)));
  }
  if (!transients.IsValid(error)) return false;
  std::set<std::string> seen;
  for (const ChannelSpec& c : channels) {
    if (c.name.empty() || !seen.insert(c.name).second) {
      return fail(
          fmt::format("channel names must be unique and non-empty, got '{}'", c.name));
    }
    if (!(c.scale > 0) || !std::isfinite(c.scale) || (c.sign != 1 && c.sign != -1)) {
      return fail(fmt::format("channel {}: scale must be > 0 and sign 1 or -1, got {} "
                              "and {}",
                              c.name, c.scale, c.sign));
    }
  }
  return true;
}

RecordingInfo ScanRecording(const std::string& path, const RecordingOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("recording options: " + error);
  const std::vector<std::string> names = Names(options.channels);
  std::unique_ptr<RowSource> source = internal::OpenRowSource(path, names);
  RecordingInfo info;
  info.path = path;
  info.channels = names;
  info.ignored_columns = source->columns().ignored;
  Eigen::VectorXd factors;
  info.specs = ResolveUnits(*source, path, options, &factors);
  const TimeUnit time_unit = ResolveTimeUnit(*source, path, options);
  const double seconds_per_unit = internal::SecondsPer(time_unit);
  const int n = static_cast<int>(names.size());
  Extremes extremes(n);
  const RawPass raw =
      ReadRaw(source.get(), path, factors, info.specs, options.levels, &extremes);
  if (source->has_speed()) {
    info.speed = SummariseSpeed(raw, source->columns().speed_name, options);
  }
  if (source->has_time()) {
    info.clock = ReadClock(raw, *source, options, time_unit);
    info.sample_rate_hz = RateFromClock(raw, info.clock, path, options, seconds_per_unit);
  } else if (options.sample_rate_hz > 0) {
    info.sample_rate_hz = options.sample_rate_hz;
  } else {
    ThrowBadInput(fmt::format("{}: no time column: give the sampling rate with --fs", path));
  }
  // The uniform record: its statistics, its transients, where its gaps fall.
  ChannelStats stats(n);
  TransientDetector transients(n, options.transients);
  Eigen::VectorXd held = Eigen::VectorXd::Zero(n);
  size_t gap = 0;
  source = internal::OpenRowSource(path, names);
  ReadUniform(source.get(), info, factors, seconds_per_unit,
              [&](const Eigen::VectorXd& y, bool in_gap) {
                if (in_gap) {
                  const double t = info.samples * info.clock.median_step_s;
                  while (info.clock.gaps[gap].to_s < t) ++gap;
                  SampleRange& r = info.clock.gaps[gap].samples;
                  if (r.end == r.first) r.first = info.samples;
                  r.end = info.samples + 1;
                  transients.Add(held);  // a gap is no transient
                } else {
                  stats.Add(y, info.samples);
                  transients.Add(y);
                  held = y;
                }
                ++info.samples;
              });
  stats.Finish(info.samples, &info);
  if (info.speed.present())
    info.speed.stretches = SpeedStretches(raw, info, options, seconds_per_unit);
  CheckConstantAndClipped(path, options, extremes, raw.rows, info);
  CheckLevels(path, options.levels, info);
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
  std::unique_ptr<RowSource> source = internal::OpenRowSource(info.path, info.channels);
  const Eigen::VectorXd factors = SiFactors(info.specs);
  TimeUnit time_unit = TimeUnit::kSeconds;
  ParseTimeUnit(info.clock.time_unit, &time_unit);
  const int n = static_cast<int>(info.channels.size());
  const double k_bar = 0.5 * (info.samples - 1);
  const std::vector<SampleRange> excluded = info.excluded();
  Eigen::MatrixXd chunk(n, chunk_samples);
  std::int64_t k = 0;
  size_t range = 0;
  int filled = 0;
  ReadUniform(source.get(), info, factors, internal::SecondsPer(time_unit),
              [&](const Eigen::VectorXd& y, bool) {
                while (range < excluded.size() && excluded[range].end <= k) ++range;
                if (range < excluded.size() && excluded[range].first <= k) {
                  chunk.col(filled++).setZero();
                } else {
                  chunk.col(filled++) =
                      y - info.mean - info.slope * (static_cast<double>(k) - k_bar);
                }
                ++k;
                if (filled == chunk_samples) {
                  consume(chunk);
                  filled = 0;
                }
              });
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
