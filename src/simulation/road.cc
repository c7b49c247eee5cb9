#include "suspcal/simulation/road.h"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <fstream>
#include <sstream>

#include "suspcal/error.h"

namespace suspcal {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kIsoReferenceFrequency = 0.1;   // n0, cycles/m
constexpr double kDefaultIsoSpeed = 15.0;        // m/s
constexpr double kDefaultBumpSpeed = 8.0 / 3.6;  // m/s, the study's 8 km/h
// Speeds a road simulation accepts, m/s (0 is standing, on the white road).
constexpr double kMinRoadSpeed = 0.5, kMaxRoadSpeed = 100;
constexpr int kHalfTaps = 16;  // J: the fractional-delay filter has 2 J taps

// Raised-cosine bump height (eq. 6.4) at distance s (m) past its start.
double BumpHeight(const RoadOptions& road, double s) {
  if (s <= 0 || s >= road.bump_length) return 0.0;
  return 0.5 * road.bump_height * (1.0 - std::cos(2.0 * kPi * s / road.bump_length));
}

bool IsRandom(const RoadOptions& road) { return road.type != RoadType::kBump; }

// Blackman-windowed sinc taps for a delay of `fraction` (0 <= fraction < 1) steps,
// ordered by buffer position 0 .. 2J-1 (eq. 6.3); they sum to 1 (unit DC gain).
std::vector<double> FractionalDelayTaps(double fraction) {
  std::vector<double> taps(2 * kHalfTaps);
  double sum = 0;
  for (int idx = 0; idx < 2 * kHalfTaps; ++idx) {
    const double t = (kHalfTaps - idx) - fraction;  // in (-J, J]
    const double sinc = std::abs(t) < 1e-12 ? 1.0 : std::sin(kPi * t) / (kPi * t);
    const double window = 0.42 + 0.5 * std::cos(kPi * t / kHalfTaps) +
                          0.08 * std::cos(2 * kPi * t / kHalfTaps);
    taps[idx] = sinc * window;
    sum += taps[idx];
  }
  for (double& tap : taps) tap /= sum;
  return taps;
}

}  // namespace

double SpeedProfile::At(double time_s) const {
  if (time_s <= times_s.front()) return speeds_m_s.front();
  if (time_s >= times_s.back()) return speeds_m_s.back();
  const size_t j = static_cast<size_t>(
      std::upper_bound(times_s.begin(), times_s.end(), time_s) - times_s.begin());
  const double t = (time_s - times_s[j - 1]) / (times_s[j] - times_s[j - 1]);
  return (1 - t) * speeds_m_s[j - 1] + t * speeds_m_s[j];
}

double SpeedProfile::Mean(double duration_s) const {
  // The piecewise-linear speed integrates exactly by the trapezoid rule over its
  // corners inside [0, duration].
  std::vector<double> corners = {0.0, duration_s};
  for (double t : times_s)
    if (t > 0 && t < duration_s) corners.push_back(t);
  std::sort(corners.begin(), corners.end());
  double distance = 0;
  for (size_t k = 1; k < corners.size(); ++k) {
    distance += 0.5 * (At(corners[k - 1]) + At(corners[k])) * (corners[k] - corners[k - 1]);
  }
  return duration_s > 0 ? distance / duration_s : At(0);
}

bool SpeedProfile::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (times_s.empty() || times_s.size() != speeds_m_s.size()) {
    return fail("a speed profile needs one speed per time, and at least one");
  }
  for (size_t k = 0; k < times_s.size(); ++k) {
    if (!std::isfinite(times_s[k]) || (k > 0 && !(times_s[k] > times_s[k - 1]))) {
      return fail(fmt::format("the speed profile's times must increase, got {} after {}",
                              times_s[k], k > 0 ? times_s[k - 1] : 0.0));
    }
    if (!(speeds_m_s[k] >= 0 && std::isfinite(speeds_m_s[k]))) {
      return fail(fmt::format("the speed profile's speeds must be >= 0 m/s, got {} at {} s",
                              speeds_m_s[k], times_s[k]));
    }
  }
  return true;
}

SpeedProfile SpeedRamp(double from, double to, double duration_s) {
  return SpeedProfile{{0.0, duration_s}, {from, to}};
}

SpeedProfile ReadSpeedProfile(const std::string& path) {
  std::ifstream in(path);
  if (!in) ThrowBadInput(fmt::format("cannot open speed profile {}", path));
  SpeedProfile profile;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.empty() || line[0] == '#') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream row(line);
    double t = 0, v = 0;
    std::string rest;
    if (!(row >> t >> v) || (row >> rest)) {
      // A first line of words is the header.
      if (number == 1 && profile.empty() && !std::isdigit(static_cast<unsigned char>(line[0])))
        continue;
      ThrowBadInput(fmt::format("{}:{}: a speed profile row is 'time,speed' (s, m/s), got '{}'",
                                path, number, line));
    }
    profile.times_s.push_back(t);
    profile.speeds_m_s.push_back(v);
    std::string error;
    if (!profile.IsValid(&error)) ThrowBadInput(fmt::format("{}:{}: {}", path, number, error));
  }
  if (profile.empty()) ThrowBadInput(fmt::format("{}: the speed profile has no rows", path));
  return profile;
}

double SpeedAt(const RoadOptions& road, double time_s) {
  return road.speed_profile.empty() ? road.speed_m_s : road.speed_profile.At(time_s);
}

bool RoadOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (!std::isfinite(speed_m_s) || speed_m_s < 0) {
    return fail(fmt::format("speed must be >= 0 m/s, got {}", speed_m_s));
  }
  if (type != RoadType::kWhite && !(speed_m_s > 0)) {
    return fail("an iso8608 or bump road needs a speed > 0 m/s");
  }
  // Slower, the rear wheels' delay (wheelbase / speed) reaches beyond some seconds and
  // the road's spectrum below the body modes; a car at rest is the white road's.
  if (speed_m_s > 0 && !(speed_m_s >= kMinRoadSpeed && speed_m_s <= kMaxRoadSpeed)) {
    return fail(fmt::format("speed must be 0 (standing) or {:g}-{:g} m/s, got {:g}",
                            kMinRoadSpeed, kMaxRoadSpeed, speed_m_s));
  }
  if (type == RoadType::kIso8608 && (iso_class < 'A' || iso_class > 'H')) {
    return fail(fmt::format("ISO 8608 class must be A..H, got '{}'", iso_class));
  }
  if (!speed_profile.empty()) {
    if (type != RoadType::kIso8608) return fail("a speed profile needs an iso8608 road");
    if (!speed_profile.IsValid(error)) return false;
  }
  if (!(std::isfinite(white_velocity_psd) && white_velocity_psd > 0)) {
    return fail(
        fmt::format("white road velocity PSD must be > 0, got {}", white_velocity_psd));
  }
  if (!(std::isfinite(bump_height) && bump_height > 0) ||
      !(std::isfinite(bump_length) && bump_length > 0) || !std::isfinite(bump_time)) {
    return fail("bump height and length must be > 0 m and its time finite");
  }
  return true;
}

RoadOptions ParseRoad(const std::string& spec, std::optional<double> speed) {
  RoadOptions road;
  if (spec == "white") {
    road.type = RoadType::kWhite;
  } else if (spec == "bump") {
    road.type = RoadType::kBump;
    road.speed_m_s = kDefaultBumpSpeed;
  } else if (spec.rfind("iso8608:", 0) == 0 && spec.size() == 9) {
    road.type = RoadType::kIso8608;
    road.iso_class = spec[8];
    road.speed_m_s = kDefaultIsoSpeed;
  } else {
    ThrowBadInput(fmt::format(
        "--road must be white, iso8608:A .. iso8608:H or bump, got '{}'", spec));
  }
  if (speed) road.speed_m_s = *speed;
  std::string error;
  if (!road.IsValid(&error)) ThrowBadInput("--road/--speed: " + error);
  return road;
}

std::string DescribeRoad(const RoadOptions& road) {
  switch (road.type) {
    case RoadType::kWhite:
      return road.speed_m_s > 0 ? fmt::format("white @ {:g} m/s", road.speed_m_s) : "white";
    case RoadType::kIso8608:
      if (!road.speed_profile.empty()) {
        const auto [low, high] = std::minmax_element(road.speed_profile.speeds_m_s.begin(),
                                                     road.speed_profile.speeds_m_s.end());
        return fmt::format("iso8608:{} @ {:g}-{:g} m/s (mean {:.3g})", road.iso_class, *low,
                           *high, road.speed_m_s);
      }
      return fmt::format("iso8608:{} @ {:g} m/s", road.iso_class, road.speed_m_s);
    case RoadType::kBump:
      return fmt::format("bump {:g} x {:g} m @ {:.3g} m/s", road.bump_height,
                         road.bump_length, road.speed_m_s);
  }
  return "";
}

double Iso8608ReferencePsd(char iso_class) {
  if (iso_class < 'A' || iso_class > 'H') {
    ThrowBadInput(fmt::format("ISO 8608 class must be A..H, got '{}'", iso_class));
  }
  // Geometric mean of each class: 16e-6 m³ for A, times 4 per class (ISO 8608 table).
  return 16e-6 * std::pow(4.0, iso_class - 'A');
}

double Iso8608Psd(char iso_class, double spatial_frequency) {
  const double ratio = spatial_frequency / kIsoReferenceFrequency;
  return Iso8608ReferencePsd(iso_class) / (ratio * ratio);
}

double Iso8608VelocityPsd(char iso_class, double speed) {
  const double w0 = 2.0 * kPi * kIsoReferenceFrequency;
  return w0 * w0 * Iso8608ReferencePsd(iso_class) * speed;
}

double InputDelay(const RoadOptions& road, double wheelbase) {
  return road.speed_m_s > 0 ? wheelbase / road.speed_m_s : 0.0;
}

double RoadCutoff(const RoadOptions& road) {
  constexpr double kSpatialCutoff = 0.011;  // cycles/m
  constexpr double kStandingCutoff = 0.05;  // Hz
  if (road.type == RoadType::kBump) return 0.0;
  return 2.0 * kPi * (road.speed_m_s > 0 ? kSpatialCutoff * road.speed_m_s : kStandingCutoff);
}

RoadGenerator::RoadGenerator(const RoadOptions& options, double wheelbase, double step,
                             std::uint64_t seed, double start_time)
    : options_(options),
      step_(step),
      wheelbase_(wheelbase),
      time_(start_time),
      random_(seed) {
  std::string error;
  if (!options_.IsValid(&error)) ThrowBadInput(error);
  if (!(step > 0)) ThrowBadInput("road step must be > 0 s");
  const double psd = options_.type == RoadType::kIso8608
                         ? Iso8608VelocityPsd(options_.iso_class, options_.speed_m_s)
                         : options_.white_velocity_psd;
  // A held sequence of variance s² has one-sided PSD 2 s² h: s = sqrt(psd / (2 h)).
  sigma_ = std::sqrt(psd / (2.0 * step_));
  if (!options_.speed_profile.empty()) {
    // The road behind the front wheels back to the rear ones, at the start's speed.
    slope_psd_ = Iso8608VelocityPsd(options_.iso_class, 1.0);
    const double start_step = std::max(SpeedAt(options_, time_), 0.1) * step_;
    distance_ = -wheelbase_ - start_step;
    for (auto& track : heights_) track.emplace_back(distance_, 0.0);
    while (distance_ < 0) AdvanceFront(std::min(start_step, -distance_));
    for (int t = 0; t < 2; ++t) rear_height_[t] = RearHeight(t);
    return;
  }
  if (!IsRandom(options_) || options_.speed_m_s == 0) return;
  const double delay = wheelbase_ / options_.speed_m_s / step_;  // steps
  integer_delay_ = static_cast<int>(std::floor(delay));
  taps_ = FractionalDelayTaps(delay - integer_delay_);
  // Buffer positions 0 .. n + J + lead hold x[k - n - J] .. x[k + lead]; the front wheel
  // reads x[k], the filter reads positions 0 .. 2J - 1.
  const int lead = std::max(0, kHalfTaps - 1 - integer_delay_);
  for (auto& track : tracks_) {
    for (int i = 0; i < integer_delay_ + kHalfTaps + lead + 1; ++i) {
      track.push_back(sigma_ * normal_(random_));
    }
  }
}

double RoadGenerator::DeterministicVelocity(double distance_at_start) const {
  const double s0 = distance_at_start;
  const double s1 = s0 + options_.speed_m_s * step_;
  return (BumpHeight(options_, s1) - BumpHeight(options_, s0)) / step_;
}

double RoadGenerator::DelayedTrackSample(int track) const {
  double sum = 0;
  for (int idx = 0; idx < 2 * kHalfTaps; ++idx) sum += taps_[idx] * tracks_[track][idx];
  return sum;
}

double RoadGenerator::NextTrackSample(int track) {
  const double front = tracks_[track][integer_delay_ + kHalfTaps];
  tracks_[track].pop_front();
  tracks_[track].push_back(sigma_ * normal_(random_));
  return front;
}

void RoadGenerator::AdvanceFront(double distance) {
  distance_ += distance;
  for (auto& track : heights_) {
    // A held velocity of variance psd / (2 h) at v = distance / h: a height step of
    // variance slope_psd distance / 2.
    track.emplace_back(distance_, track.back().second +
                                      std::sqrt(slope_psd_ * distance / 2) * normal_(random_));
  }
}

double RoadGenerator::RearHeight(int track) {
  const double at = distance_ - wheelbase_;
  auto& h = heights_[track];
  while (h.size() > 2 && h[1].first <= at) h.pop_front();
  if (at <= h[0].first) return h[0].second;
  const double t = (at - h[0].first) / (h[1].first - h[0].first);
  return (1 - t) * h[0].second + t * h[1].second;
}

void RoadGenerator::NextProfiledStep(Eigen::Ref<Eigen::VectorXd> u) {
  const double distance = SpeedAt(options_, time_ + step_ / 2) * step_;
  const double front[2] = {heights_[0].back().second, heights_[1].back().second};
  if (distance > 0) AdvanceFront(distance);
  const int corner[2][2] = {{Index(Corner::kFL), Index(Corner::kRL)},
                            {Index(Corner::kFR), Index(Corner::kRR)}};
  for (int t = 0; t < 2; ++t) {
    u(corner[t][0]) = (heights_[t].back().second - front[t]) / step_;
    const double rear = RearHeight(t);
    u(corner[t][1]) = (rear - rear_height_[t]) / step_;
    rear_height_[t] = rear;
  }
}

void RoadGenerator::Next(Eigen::Ref<Eigen::MatrixXd> velocities) {
  assert(velocities.rows() == kNumCorners);
  for (Eigen::Index k = 0; k < velocities.cols(); ++k, time_ += step_) {
    auto u = velocities.col(k);
    if (!IsRandom(options_)) {
      const double s = options_.speed_m_s * (time_ - options_.bump_time);
      u(Index(Corner::kFL)) = u(Index(Corner::kFR)) = DeterministicVelocity(s);
      u(Index(Corner::kRL)) = u(Index(Corner::kRR)) =
          DeterministicVelocity(s - wheelbase_);
    } else if (!options_.speed_profile.empty()) {
      NextProfiledStep(u);
    } else if (options_.speed_m_s == 0) {
      for (int i = 0; i < kNumCorners; ++i) u(i) = sigma_ * normal_(random_);
    } else {
      u(Index(Corner::kRL)) = DelayedTrackSample(0);
      u(Index(Corner::kRR)) = DelayedTrackSample(1);
      u(Index(Corner::kFL)) = NextTrackSample(0);
      u(Index(Corner::kFR)) = NextTrackSample(1);
    }
  }
}

}  // namespace suspcal
