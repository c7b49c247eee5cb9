// Road inputs: white road velocity, ISO 8608 random profiles at speed with wheelbase
// filtering, and a single sine bump. Formulas: docs/model.md §6.
#ifndef SUSPCAL_SIMULATION_ROAD_H_
#define SUSPCAL_SIMULATION_ROAD_H_

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

enum class RoadType {
  kWhite,    // white road velocity; at zero speed independent at every wheel
  kIso8608,  // ISO 8608 class A..H at speed, left/right tracks, rear delayed
  kBump,     // the study's single raised-cosine bump under both front wheels
};

// A speed that changes along a record: linear between points (time from the
// recording's start, s, increasing; speed, m/s, >= 0), the end points' beyond them.
struct SpeedProfile {
  std::vector<double> times_s;
  std::vector<double> speeds_m_s;

  bool empty() const { return times_s.empty(); }
  double At(double time_s) const;
  // The mean speed over [0, duration_s].
  double Mean(double duration_s) const;
  bool IsValid(std::string* error) const;
};

// A ramp from `from` to `to` m/s over `duration_s`.
SpeedProfile SpeedRamp(double from, double to, double duration_s);

// Reads a CSV of `time,speed` rows (s, m/s; a header line optional). Throws Error (bad
// input) naming the file and line on a malformed row, times that do not increase, or a
// negative or non-finite speed.
SpeedProfile ReadSpeedProfile(const std::string& path);

struct RoadOptions {
  RoadType type = RoadType::kWhite;
  // ISO 8608 class, 'A'..'H' (kIso8608 only).
  char iso_class = 'C';
  // Vehicle speed, m/s. kWhite: 0 (default) excites each wheel independently; > 0 gives
  // left/right tracks with the rear wheels following the front ones. kIso8608 and kBump
  // need a speed > 0.
  double speed_m_s = 0;
  // kIso8608: a speed that changes along the record; speed_m_s is then its mean, which
  // sets the road's cut-off (eq. 6.5). Empty: the constant speed_m_s.
  SpeedProfile speed_profile;
  // One-sided PSD of the road velocity for kWhite, (m/s)²/Hz. The default equals an
  // ISO 8608 class C road at 15 m/s: (2 pi n0)² Gd(n0) v (eq. 6.2).
  double white_velocity_psd = 1.5159712360073253e-3;
  double bump_height = 0.05;  // m, peak height of the bump (kBump)
  double bump_length = 0.5;   // m, length along the road (kBump)
  double bump_time = 1.0;     // s, when the front wheels reach the bump (kBump)

  bool IsValid(std::string* error) const;
};

// Parses "white", "iso8608:C" or "bump" and applies `speed` (m/s) when given; without
// it, iso8608 runs at 15 m/s and bump at 8 km/h. Throws Error (bad input) naming the
// option on anything else.
RoadOptions ParseRoad(const std::string& spec, std::optional<double> speed);

// "white", "iso8608:C @ 15 m/s", ...
std::string DescribeRoad(const RoadOptions& road);

// The delay of the rear wheels' input after the front ones, s: wheelbase / speed on a
// road driven at speed, 0 standing (independent wheels). The identification's
// `input_delay_s`.
double InputDelay(const RoadOptions& road, double wheelbase);

// ISO 8608 reference displacement PSD Gd(n0) of a class (geometric mean of the class),
// m³ (m² per cycle/m), n0 = 0.1 cycles/m: 16e-6 (A) ... 262144e-6 (H). Eq. 6.1.
double Iso8608ReferencePsd(char iso_class);
// Gd(n) = Gd(n0) (n / n0)^-2, m³, at spatial frequency n (cycles/m, > 0).
double Iso8608Psd(char iso_class, double spatial_frequency);
// One-sided PSD of the road velocity in time at speed v, (m/s)²/Hz: white for w = 2,
// (2 pi n0)² Gd(n0) v (eq. 6.2).
double Iso8608VelocityPsd(char iso_class, double speed);

// Low-frequency cut-off of the road height, rad/s (eq. 6.5): zr' = -wc zr + u keeps a
// random road stationary (a pure integrator of white velocity drifts without bound, and
// with it the warp of four independent wheels). At speed wc = 2 pi n_c v with
// n_c = 0.011 cycles/m, the lower end of ISO 8608's range; standing, wc = 2 pi 0.05 Hz.
// 0 for the bump, whose profile is exact.
double RoadCutoff(const RoadOptions& road);

// The car's speed at `time_s` on `road`: its profile's, else speed_m_s.
double SpeedAt(const RoadOptions& road, double time_s);

// Streams the road input u under each wheel (the road velocity above the cut-off), held
// constant over steps of `step` seconds (the zero-order hold of the simulator: the road
// height is then exact at every step boundary). Random roads draw from a generator seeded
// with `seed`; at speed the rear wheels get the front track delayed by wheelbase / speed
// through a windowed- sinc fractional-delay filter (eq. 6.3). With a speed profile each
// track's height is kept against the distance driven, and the rear wheels read it
// wheelbase behind the front ones by linear interpolation (eq. 6.6).
class RoadGenerator {
 public:
  // `start_time` is the time of the first step, s (negative during settling).
  RoadGenerator(const RoadOptions& options, double wheelbase, double step,
                std::uint64_t seed, double start_time);

  // Writes the next velocities.cols() steps into `velocities` (4 x steps, m/s, corner
  // order FL, FR, RL, RR).
  void Next(Eigen::Ref<Eigen::MatrixXd> velocities);

 private:
  double DeterministicVelocity(double distance_at_start) const;
  double NextTrackSample(int track);
  double DelayedTrackSample(int track) const;
  // With a speed profile: the next step's front and rear velocities of each track.
  void NextProfiledStep(Eigen::Ref<Eigen::VectorXd> u);
  void AdvanceFront(double distance);
  double RearHeight(int track);  // each track's height wheelbase behind the front

  RoadOptions options_;
  double step_;
  double wheelbase_;
  double time_;
  double sigma_;  // m/s, standard deviation of one held velocity sample
  std::mt19937_64 random_;
  std::normal_distribution<double> normal_;
  // Wheelbase delay in steps = integer_delay_ + fraction; taps_ of the filter.
  int integer_delay_ = 0;
  std::vector<double> taps_;
  std::deque<double> tracks_[2];  // left, right: newest sample at the back
  // With a speed profile: the slope's one-sided density per unit distance, m; the front
  // wheels' distance driven, m; each track's (distance, height) behind them back to the
  // rear wheels, and the rear wheels' last height.
  double slope_psd_ = 0;
  double distance_ = 0;
  std::deque<std::pair<double, double>> heights_[2];
  double rear_height_[2] = {0, 0};
};

}  // namespace suspcal

#endif  // SUSPCAL_SIMULATION_ROAD_H_
