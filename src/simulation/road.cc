#include "suspcal/simulation/road.h"

#include <fmt/format.h>

#include <cassert>
#include <cmath>

#include "suspcal/error.h"

namespace suspcal {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kIsoReferenceFrequency = 0.1;   // n0, cycles/m
constexpr double kDefaultIsoSpeed = 15.0;        // m/s
constexpr double kDefaultBumpSpeed = 8.0 / 3.6;  // m/s, the study's 8 km/h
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
  if (type == RoadType::kIso8608 && (iso_class < 'A' || iso_class > 'H')) {
    return fail(fmt::format("ISO 8608 class must be A..H, got '{}'", iso_class));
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

void RoadGenerator::Next(Eigen::Ref<Eigen::MatrixXd> velocities) {
  assert(velocities.rows() == kNumCorners);
  for (Eigen::Index k = 0; k < velocities.cols(); ++k, time_ += step_) {
    auto u = velocities.col(k);
    if (!IsRandom(options_)) {
      const double s = options_.speed_m_s * (time_ - options_.bump_time);
      u(Index(Corner::kFL)) = u(Index(Corner::kFR)) = DeterministicVelocity(s);
      u(Index(Corner::kRL)) = u(Index(Corner::kRR)) =
          DeterministicVelocity(s - wheelbase_);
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
