#include "suspcal/calibration/road_delay.h"

#include <gtest/gtest.h>

#include <cmath>

#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/error.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

// A 30 dB record of `vehicle` on `road` (standing on a white road at speed 0), as the
// spectral fit's estimator gives its spectrum.
CrossSpectrum Spectrum(const Vehicle& vehicle, const std::string& road, double speed,
                       double duration, std::uint64_t seed,
                       const std::vector<Fault>& faults = {}) {
  SimulationOptions o;
  o.duration_s = duration;
  o.noise_snr_db = 30;
  o.seed = seed;
  o.faults = faults;
  o.road = ParseRoad(road, speed);
  return RecordSpectrum(SimulatedRecord(vehicle, CornerLayout(vehicle), o), o.sample_rate_hz,
                        SpectralCalibrationOptions());
}

// At two speeds the delay is found, within its sigma of wheelbase / speed, on a car with
// a worn damper whose vehicle file is the nominal one: the refining fit frees the
// springs and dampers.
TEST(RoadDelay, IsFoundAtTwoSpeedsWithinItsSigma) {
  const Vehicle v = ReadVehicle("reference_sedan");
  for (double speed : {8.0, 20.0}) {
    SCOPED_TRACE(speed);
    const double truth = v.wheelbase() / speed;
    const RoadDelay d = FindRoadDelay(
        v, CornerLayout(v), Spectrum(v, "iso8608:C", speed, 180, 3, {ParseFault("RL:damper:0.25")}));
    ASSERT_TRUE(d.found) << d.Report(v.wheelbase());
    EXPECT_TRUE(d.refined);
    EXPECT_GT(d.deviance_gain, 1000);
    EXPECT_NEAR(d.delay_s, truth, 1e-3 * truth);
    EXPECT_GT(d.std_s, 0);
    EXPECT_LT(std::abs(d.delay_s - truth), 4 * d.std_s);
    EXPECT_NEAR(d.SpeedFor(v.wheelbase()), speed, 0.01 * speed);
    EXPECT_NE(d.Report(v.wheelbase()).find("road delay from the record"), std::string::npos);
  }
}

// Standing, each wheel with its own input: no delayed model explains the record as well
// as the standing one.
TEST(RoadDelay, IsNotFoundOnAStandingRecord) {
  const Vehicle v = ReadVehicle("midsize_suv");
  const RoadDelay d = FindRoadDelay(v, CornerLayout(v),
                                    Spectrum(v, "white", 0, 180, 5, {ParseFault("FL:spring:0.2")}));
  EXPECT_FALSE(d.found);
  EXPECT_LT(d.deviance_gain, 0);
  EXPECT_EQ(d.std_s, 0);
  EXPECT_EQ(d.SpeedFor(v.wheelbase()), 0);
  EXPECT_NE(d.Report(v.wheelbase()).find("fitted standing"), std::string::npos);
  EXPECT_EQ(d.grid_delays_s.size(), d.grid_deviances.size());
}

// Slower than the slowest speed searched: no delay of the range explains the record,
// and none is taken for its.
TEST(RoadDelay, BeyondTheSearchedRangeIsNotFound) {
  const Vehicle v = ReadVehicle("reference_sedan");
  RoadDelayOptions options;
  options.min_speed_m_s = 12;
  options.refine = false;
  const RoadDelay d =
      FindRoadDelay(v, CornerLayout(v), Spectrum(v, "iso8608:C", 6, 180, 2), options);
  EXPECT_FALSE(d.found) << d.Report(v.wheelbase());
  EXPECT_LT(d.deviance_gain, 0);
  EXPECT_EQ(d.SpeedFor(v.wheelbase()), 0);
  EXPECT_LE(d.delay_s, v.wheelbase() / options.min_speed_m_s + 1e-12);
}

TEST(RoadDelay, RefusesBadInputByName) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(v);
  const CrossSpectrum spectrum = Spectrum(v, "white", 0, 60, 1);
  const auto refused = [&](const RoadDelayOptions& options, const SensorLayout& l,
                           const std::string& words) {
    try {
      FindRoadDelay(v, l, spectrum, options);
      ADD_FAILURE() << "accepted; expected a message with " << words;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  RoadDelayOptions speeds;
  speeds.min_speed_m_s = 30;
  speeds.max_speed_m_s = 20;
  refused(speeds, layout, "searched speeds");
  RoadDelayOptions band;
  band.band_low_hz = 50;
  band.band_high_hz = 60;
  refused(band, layout, "holds 0 bins");
  SensorLayout three = layout;
  three.sensors.pop_back();
  refused(RoadDelayOptions(), three, "4 channels, the layout 3");
}

// The spectral fit with the delay free, from a start 0.4 % off, returns to the record's
// delay.
TEST(RoadDelay, TheSpectralFitFreesTheDelay) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const double speed = 15;
  const double truth = v.wheelbase() / speed;
  RoadOptions start;
  start.speed_m_s = speed * 1.004;
  SpectralCalibrationOptions options;
  options.free_delay = true;
  const CalibrationSummary s = CalibrateFromSpectrum(
      v, CornerLayout(v), Spectrum(v, "iso8608:C", speed, 180, 4), start, v, options);
  ASSERT_TRUE(s.road_delay.has_value());
  EXPECT_NEAR(s.road_delay->nominal, truth / 1.004, 1e-9);
  EXPECT_TRUE(s.road_delay->determined);
  EXPECT_LT(std::abs(s.road_delay->value - truth), 4 * s.road_delay->std_dev);
  EXPECT_NE(s.Report().find("road_delay"), std::string::npos);
}

// A speed that ramps from 14 to 16 m/s: the delay spreads over the record by 3.9 %, and
// the linear model with one delay misses it; the fit again with the spread explains it
// and finds the spread, the delay's standard deviation over time.
TEST(RoadDelay, TheSpreadOfASpeedNotQuiteSteadyIsFitted) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const double duration = 300;
  SimulationOptions o;
  o.duration_s = duration;
  o.noise_snr_db = 30;
  o.seed = 6;
  o.faults = {ParseFault("FL:damper:0.25")};
  o.road = ParseRoad("iso8608:C", 15.0);
  o.road.speed_profile = SpeedRamp(14, 16, duration);
  const CrossSpectrum spectrum = RecordSpectrum(
      SimulatedRecord(v, CornerLayout(v), o), o.sample_rate_hz, SpectralCalibrationOptions());
  // The delay's mean and standard deviation over the record.
  double sum = 0, squares = 0;
  const int n = 10000;
  for (int k = 0; k < n; ++k) {
    const double delay = v.wheelbase() / o.road.speed_profile.At((k + 0.5) * duration / n);
    sum += delay;
    squares += delay * delay;
  }
  const double mean = sum / n, spread = std::sqrt(squares / n - mean * mean);
  // The spread alone, the masses known: what the spread leaves of the dampers.
  SpectralCalibrationOptions options;
  options.free_delay = true;
  options.suspension_forces = MassFit::kKnown;
  options.masses = MassFit::kKnown;
  const CalibrationSummary s =
      CalibrateFromSpectrum(v, CornerLayout(v), spectrum, o.road, v, options);
  EXPECT_FALSE(s.suspension_forces);
  EXPECT_TRUE(s.adequacy.adequate()) << s.Report();
  ASSERT_TRUE(s.road_delay_spread.has_value());
  EXPECT_NEAR(s.road_delay_spread->value, spread, 0.1 * spread);
  EXPECT_NEAR(s.road_delay->value, mean, 0.002 * mean);
  const Vehicle truth = ApplyFaults(v, o.faults);
  for (Corner c : kAllCorners) {
    SCOPED_TRACE(CornerName(c));
    const ParameterEstimate* d = s.Find(ParameterName(c, Part::kDamper));
    EXPECT_LT(std::abs(d->value - truth.corner(c).damper_coefficient), 3 * d->std_dev)
        << d->value << " ± " << d->std_dev;
  }
  // Without the spread the fit misses the record.
  options.delay_spread = false;
  EXPECT_FALSE(CalibrateFromSpectrum(v, CornerLayout(v), spectrum, o.road, v, options)
                   .adequacy.adequate());
}

}  // namespace
}  // namespace suspcal
