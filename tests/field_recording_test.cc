// Recordings as real loggers write them, end to end: the answer of the clean record.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "suspcal/calibration/calibrate_recording.h"
#include "suspcal/calibration/speed_stretches.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/error.h"
#include "suspcal/health/health.h"
#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/suspcal_field_" + name;
}

SimulationOptions WornFrontLeftDamper() {
  SimulationOptions o;
  o.duration_s = 600;
  o.noise_snr_db = 30;
  o.seed = 4;
  o.faults = {{Corner::kFL, Part::kDamper, 0.25}};
  return o;
}

// A logger's clock (jittered ms stamps, `gaps` lost stretches of 53 ms) and its units
// (milli-g with gravity).
void AddLoggerEffects(int gaps, SimulationOptions* o) {
  o->logger.clock_jitter_s = 0.0009;
  o->logger.gaps = gaps;
  o->logger.gap_s = 0.053;
  o->logger.units = "mg";
  o->logger.time_unit = TimeUnit::kMilliseconds;
  o->logger.gravity = true;
}

// A jittered ms clock that loses three stretches, milli-g with gravity: the per-corner
// estimates are the uniform record's within its sigma, and the verdict is the same.
TEST(FieldRecording, ALoggersRecordGivesTheCleanRecordsAnswer) {
  const Vehicle vehicle = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(vehicle);
  SimulationOptions clean = WornFrontLeftDamper();
  SimulationOptions logged = clean;
  AddLoggerEffects(3, &logged);
  SimulateToFile(vehicle, layout, clean, TempPath("clean.csv"), "");
  SimulateToFile(vehicle, layout, logged, TempPath("logged.csv"), "");
  RecordingCalibrationOptions options;
  const RecordingCalibration reference =
      CalibrateRecording(TempPath("clean.csv"), vehicle, layout, options);
  options.identification.recording.units = "mg";
  const RecordingCalibration read =
      CalibrateRecording(TempPath("logged.csv"), vehicle, layout, options);
  EXPECT_TRUE(read.identified.recording.clock.resampled);
  EXPECT_EQ(read.identified.recording.clock.gaps.size(), 3u);
  const auto& a = reference.summary.parameters;
  const auto& b = read.summary.parameters;
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_LT(std::abs(b[k].value - a[k].value), a[k].std_dev) << a[k].name;
    EXPECT_NEAR(b[k].std_dev, a[k].std_dev, 0.15 * a[k].std_dev) << a[k].name;
  }
}

// One body IMU off the centre of gravity, as a road test logs it: the per-corner values
// within 3 sigma of the truth, and the worn damper found.
TEST(FieldRecording, OneImuCalibratesEachCorner) {
  const Vehicle vehicle = ReadVehicle("reference_sedan");
  SensorLayout imu;
  imu.sensors = {Sensor("az", BodyPoint{0.6, -0.3}), Sensor("gy", SensorKind::kPitchRate),
                 Sensor("gx", SensorKind::kRollRate)};
  const SimulationOptions options = WornFrontLeftDamper();
  SimulateToFile(vehicle, imu, options, TempPath("imu.csv"), "");
  const Vehicle truth = ApplyFaults(vehicle, options.faults);
  const RecordingCalibration c = CalibrateRecording(TempPath("imu.csv"), vehicle, imu, {});
  for (const ParameterEstimate& p : c.summary.parameters) {
    for (Corner corner : kAllCorners) {
      const CornerParameters& t = truth.corner(corner);
      if (p.name == ParameterName(corner, Part::kSpring)) {
        EXPECT_LT(std::abs(p.value - t.spring_stiffness), 3 * p.std_dev) << p.name;
      } else if (p.name == ParameterName(corner, Part::kDamper)) {
        EXPECT_LT(std::abs(p.value - t.damper_coefficient), 3 * p.std_dev) << p.name;
      }
    }
  }
  EXPECT_TRUE(c.summary.adequacy.adequate());
}

// On the road with a speed column and no --speed: fitted at the column's speed, the
// worn damper found and nothing else flagged.
TEST(FieldRecording, ASpeedColumnGivesTheWheelbaseDelay) {
  const Vehicle vehicle = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(vehicle);
  SimulationOptions options = WornFrontLeftDamper();
  options.road = ParseRoad("iso8608:C", 15.0);
  options.logger.speed_column = true;
  SimulateToFile(vehicle, layout, options, TempPath("road.csv"), "");
  const RecordingCalibration c =
      CalibrateRecording(TempPath("road.csv"), vehicle, layout, {});
  EXPECT_NEAR(c.speed_m_s, 15.0, 0.1);
  EXPECT_TRUE(c.summary.adequacy.adequate());
  const HealthAssessment health = AssessHealth(c.summary, vehicle, {});
  EXPECT_EQ(health.verdict, Verdict::kFaults);
  for (Corner corner : kAllCorners) {
    for (Part part : {Part::kSpring, Part::kDamper}) {
      const bool worn = corner == Corner::kFL && part == Part::kDamper;
      const CornerHealth& h = health.corner(corner);
      EXPECT_EQ((part == Part::kDamper ? h.damper : h.spring).flagged, worn)
          << ParameterName(corner, part);
    }
  }
}

// A car driven 5 minutes at 10 m/s, then 5 at 20 m/s, with a speed column: each
// stretch is fitted with its own delay, each within 3 sigma of wheelbase / speed, and the
// combined values find the worn damper and nothing else.
TEST(FieldRecording, StretchesAtTwoSpeedsAreFittedWithTheirOwnDelays) {
  const Vehicle vehicle = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(vehicle);
  SimulationOptions options = WornFrontLeftDamper();
  options.road = ParseRoad("iso8608:C", 15.0);
  options.road.speed_profile.times_s = {0, 300, 305, 600};
  options.road.speed_profile.speeds_m_s = {10, 10, 20, 20};
  options.road.speed_m_s = options.road.speed_profile.Mean(options.duration_s);
  options.logger.speed_column = true;
  SimulateToFile(vehicle, layout, options, TempPath("steps.csv"), "");
  const RecordingCalibration c =
      CalibrateRecording(TempPath("steps.csv"), vehicle, layout, {});
  ASSERT_EQ(c.summary.speeds.size(), 2u);
  for (const SpeedFit& fit : c.summary.speeds) {
    const double speed = fit.speed_m_s < 15 ? 10.0 : 20.0;
    SCOPED_TRACE(speed);
    EXPECT_NEAR(fit.speed_m_s, speed, 0.05);
    EXPECT_GT(fit.duration_s, 290);
    ASSERT_TRUE(fit.road_delay.has_value());
    EXPECT_NEAR(fit.road_delay->value, vehicle.wheelbase() / speed,
                3 * fit.road_delay->std_dev);
    EXPECT_TRUE(fit.adequate);
  }
  EXPECT_TRUE(c.summary.adequacy.adequate());
  const HealthAssessment health = AssessHealth(c.summary, vehicle, {});
  EXPECT_EQ(health.verdict, Verdict::kFaults);
  for (Corner corner : kAllCorners) {
    for (Part part : {Part::kSpring, Part::kDamper}) {
      const CornerHealth& h = health.corner(corner);
      EXPECT_EQ((part == Part::kDamper ? h.damper : h.spring).flagged,
                corner == Corner::kFL && part == Part::kDamper)
          << ParameterName(corner, part);
    }
  }
  // The modal fit takes one speed: refused by name.
  RecordingCalibrationOptions modal;
  modal.fit = CalibrationFit::kModal;
  try {
    CalibrateRecording(TempPath("steps.csv"), vehicle, layout, modal);
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("the modal fit takes one speed"), std::string::npos)
        << e.what();
  }
}

// Two fits of one car combine as independent measurements: the mean weighted by their
// inverse variances, sigma 1/sqrt(2) of theirs when equal; fits 10 sigma apart disagree.
TEST(FieldRecording, FitsAtEachSpeedCombineAndTheirDisagreementIsFound) {
  const Vehicle vehicle = ReadVehicle("reference_sedan");
  const auto fit = [&](double ln_spring) {
    CalibrationSummary s;
    s.method = "spectral";
    for (Part part : {Part::kSpring, Part::kDamper}) {
      for (Corner c : kAllCorners) {
        ParameterEstimate p;
        p.name = ParameterName(c, part);
        p.nominal = part == Part::kSpring ? vehicle.corner(c).spring_stiffness
                                          : vehicle.corner(c).damper_coefficient;
        p.value = p.nominal * std::exp(part == Part::kSpring ? ln_spring : 0.0);
        p.log_std = 0.01;
        p.std_dev = p.value * p.log_std;
        s.parameters.push_back(p);
      }
    }
    s.correlation = Eigen::MatrixXd::Identity(8, 8);
    return s;
  };
  std::vector<SpeedGroup> groups(2);
  groups[0].speed_m_s = 10;
  groups[1].speed_m_s = 20;
  groups[0].duration_s = groups[1].duration_s = 300;
  CalibrationSummary combined =
      CombineSpeedFits(vehicle, groups, {fit(0.01), fit(0.03)}, SpectralCalibrationOptions());
  const ParameterEstimate* k = combined.Find("FL.spring_stiffness");
  EXPECT_NEAR(std::log(k->value / k->nominal), 0.02, 1e-12);
  EXPECT_NEAR(k->log_std, 0.01 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(combined.fitted.corner(Corner::kFL).spring_stiffness, k->value, 1e-9);
  EXPECT_TRUE(combined.adequacy.adequate());
  ASSERT_EQ(combined.speeds.size(), 2u);
  combined = CombineSpeedFits(vehicle, groups, {fit(0.0), fit(0.15)},
                              SpectralCalibrationOptions());
  ASSERT_FALSE(combined.adequacy.adequate());
  EXPECT_EQ(combined.adequacy.findings.back().reason, "speed_disagreement");
}

// The road test of a user who knows nothing of the speed: one IMU, a jittered ms clock
// that loses stretches, milli-g with gravity, a car driven at 14-16 m/s on an ISO 8608
// C road with one spring 25 % weak, no speed column and no --speed. The delay is found
// in the record, fitted with its spread, and only the weak spring is flagged.
TEST(FieldRecording, ARoadTestWithoutItsSpeedFlagsTheWeakSpringAlone) {
  const Vehicle vehicle = ReadVehicle("reference_sedan");
  SensorLayout imu;
  imu.sensors = {Sensor("az", BodyPoint{0.6, -0.3}), Sensor("gy", SensorKind::kPitchRate),
                 Sensor("gx", SensorKind::kRollRate)};
  SimulationOptions o;
  o.duration_s = 600;
  o.noise_snr_db = 30;
  o.seed = 8;
  o.faults = {{Corner::kRR, Part::kSpring, 0.25}};
  o.road = ParseRoad("iso8608:C", 15.0);
  o.road.speed_profile = SpeedRamp(14, 16, o.duration_s);
  o.road.speed_m_s = o.road.speed_profile.Mean(o.duration_s);
  AddLoggerEffects(2, &o);
  SimulateToFile(vehicle, imu, o, TempPath("road_test.csv"), "");
  RecordingCalibrationOptions options;
  options.identification.recording.units = "mg";
  const RecordingCalibration c =
      CalibrateRecording(TempPath("road_test.csv"), vehicle, imu, options);
  ASSERT_TRUE(c.road_delay.has_value());
  EXPECT_TRUE(c.road_delay->found) << c.road_delay->Report(vehicle.wheelbase());
  ASSERT_TRUE(c.summary.road_delay.has_value());
  EXPECT_NEAR(c.summary.road_delay->value, vehicle.wheelbase() / 15, 0.01 * vehicle.wheelbase() / 15);
  const HealthAssessment h = AssessHealth(c.summary, vehicle, HealthOptions());
  EXPECT_EQ(h.verdict, Verdict::kFaults) << h.VerdictReport() << c.summary.Report();
  for (Corner corner : kAllCorners) {
    EXPECT_EQ(h.corner(corner).spring.flagged, corner == Corner::kRR) << CornerName(corner);
    EXPECT_FALSE(h.corner(corner).damper.flagged) << CornerName(corner);
  }
}

}  // namespace
}  // namespace suspcal
