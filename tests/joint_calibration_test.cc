#include "suspcal/fleet/joint_calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <filesystem>
#include <random>

#include "suspcal/error.h"
#include "suspcal/fleet/fleet.h"
#include "suspcal/health/health.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

// Body modes of `truth` as an identification with these relative errors would give
// them: f x (1 + f_error z), zeta + zeta_error z, each shape entry + shape_error (z +
// i z), with the matching sigmas.
std::vector<IdentifiedMode> NoisyModes(const Vehicle& truth, std::mt19937* engine) {
  constexpr double kFrequencyError = 0.01, kDampingError = 0.02, kShapeError = 0.03;
  std::normal_distribution<double> z;
  std::vector<IdentifiedMode> modes;
  for (const Mode& m : ComputeModes(truth, CornerLayout(truth))) {
    if (!IsBodyMode(m.label)) continue;
    IdentifiedMode id;
    id.frequency_hz = m.frequency_hz * (1 + kFrequencyError * z(*engine));
    id.frequency_std = kFrequencyError * m.frequency_hz;
    id.damping_ratio = m.damping_ratio + kDampingError * z(*engine);
    id.damping_ratio_std = kDampingError;
    id.shape = m.shape / m.shape.norm();
    for (Eigen::Index s = 0; s < id.shape.size(); ++s) {
      id.shape(s) += kShapeError * std::complex<double>(z(*engine), z(*engine));
    }
    modes.push_back(id);
  }
  return modes;
}

CalibrationOptions FastOptions() {
  CalibrationOptions o;
  o.global_runs = 0;  // the local fit from nominal suffices on these modes
  o.shape_std = 0.03;
  return o;
}

struct TestFleet {
  std::vector<Vehicle> truths;
  std::vector<CalibrationRecord> records;
};

// `count` vehicles with the default manufacturing spread; vehicle 0 gets `fault`.
TestFleet MakeFleet(const Vehicle& nominal, int count, const std::vector<Fault>& fault) {
  TestFleet fleet;
  std::mt19937 engine(11);
  for (int k = 0; k < count; ++k) {
    Vehicle truth = SampleVehicle(nominal, ManufacturingSpread(), 5, k + 1);
    if (k == 0) truth = ApplyFaults(truth, fault);
    const CalibrationSummary s = Calibrate(nominal, CornerLayout(nominal),
                                           NoisyModes(truth, &engine), FastOptions());
    fleet.truths.push_back(truth);
    fleet.records.push_back(RecordOf(s, "vehicle " + std::to_string(k + 1)));
  }
  return fleet;
}

double Estimate(const CalibrationRecord& r, Corner c, bool damper) {
  return damper ? r.damper_coefficient[Index(c)] : r.spring_stiffness[Index(c)];
}

double Estimate(const CalibrationSummary& s, Corner c, bool damper) {
  return s
      .Find(std::string(CornerName(c)) +
            (damper ? ".damper_coefficient" : ".spring_stiffness"))
      ->value;
}

double TrueValue(const Vehicle& v, Corner c, bool damper) {
  return damper ? v.corner(c).damper_coefficient : v.corner(c).spring_stiffness;
}

TEST(JointCalibration, IsMoreAccurateThanSeparateFitsAndEstimatesTheFleet) {
  const Vehicle nominal = ReadVehicle("reference");
  const TestFleet fleet = MakeFleet(nominal, 40, {});
  const JointCalibrationSummary joint =
      CalibrateJointly(nominal, fleet.records, FastOptions(), JointCalibrationOptions());
  ASSERT_EQ(joint.vehicles.size(), fleet.records.size());
  EXPECT_TRUE(joint.converged);
  EXPECT_EQ(joint.parameters, 41 * 8);
  double ratio_sum = 0;
  for (bool damper : {false, true}) {
    for (Corner c : kAllCorners) {
      double separate = 0, together = 0, truth_mean = 0;
      const double n = static_cast<double>(fleet.truths.size());
      for (size_t k = 0; k < fleet.truths.size(); ++k) {
        const double truth = TrueValue(fleet.truths[k], c, damper);
        separate += std::pow(Estimate(fleet.records[k], c, damper) / truth - 1, 2) / n;
        together += std::pow(Estimate(joint.vehicles[k], c, damper) / truth - 1, 2) / n;
        truth_mean += truth / n;
      }
      SCOPED_TRACE(std::string(CornerName(c)) + (damper ? " damper" : " spring"));
      // Root-mean-square errors over the fleet (measured: 0.6-1.15 of the separate
      // fits', the front dampers 0.52-0.6): never much worse, better on the whole, and
      // clearly better where one vehicle's modes determine the value poorly.
      const double ratio = std::sqrt(together / separate);
      EXPECT_LT(ratio, 1.3);
      if (damper && (c == Corner::kFL || c == Corner::kFR)) {
        EXPECT_LT(ratio, 0.7);
      }
      ratio_sum += ratio / 8;
      const FleetPartEstimate& part = joint.fleet[(damper ? 4 : 0) + Index(c)];
      EXPECT_NEAR(part.mean / truth_mean, 1.0, damper ? 0.04 : 0.015);
      EXPECT_EQ(part.tied, 40);
      // The sampled spreads (uniform +-5 % or +-10 %) have a std of 2.9 % or 5.8 %;
      // 40 vehicles resolve them poorly, but they are not overestimated.
      EXPECT_LT(part.spread, damper ? 0.09 : 0.045);
    }
  }
  EXPECT_LT(ratio_sum, 0.85);
  EXPECT_TRUE(joint.untied.empty());
}

// A spectral calibration of `truth` as the spectral fit would give it (eq. 8.11's
// input): each ln value off by its sigma (springs 2.5 %, dampers 2 %) times a normal
// draw with the stated correlation (0.4 between a corner's spring and damper).
CalibrationSummary SpectralCalibration(const Vehicle& nominal, const Vehicle& truth,
                                       std::mt19937* engine) {
  constexpr int n = 2 * kNumCorners;
  Eigen::MatrixXd correlation = Eigen::MatrixXd::Identity(n, n);
  for (int i = 0; i < kNumCorners; ++i) {
    correlation(i, kNumCorners + i) = correlation(kNumCorners + i, i) = 0.4;
  }
  const Eigen::MatrixXd root = correlation.llt().matrixL();
  std::normal_distribution<double> normal;
  Eigen::VectorXd z(n);
  for (int i = 0; i < n; ++i) z(i) = normal(*engine);
  const Eigen::VectorXd draw = root * z;
  CalibrationSummary s;
  s.method = "spectral";
  s.fitted = truth;
  s.layout = CornerLayout(nominal);
  s.correlation = correlation;
  for (int i = 0; i < n; ++i) {
    const Corner c = kAllCorners[i % kNumCorners];
    const bool damper = i >= kNumCorners;
    const double log_std = damper ? 0.02 : 0.025;
    const double value = TrueValue(truth, c, damper) * std::exp(log_std * draw(i));
    (damper ? s.fitted.corner(c).damper_coefficient
            : s.fitted.corner(c).spring_stiffness) = value;
    ParameterEstimate p;
    p.name = ParameterName(c, damper ? Part::kDamper : Part::kSpring);
    p.nominal = TrueValue(nominal, c, damper);
    p.value = value;
    p.log_std = log_std;
    p.std_dev = value * log_std;
    s.parameters.push_back(p);
  }
  return s;
}

// Spectral calibrations enter as the Gaussian summary of their likelihood (eq. 8.11):
// the joint estimates are more accurate than the separate ones, from memory and from
// the calibration files alike.
TEST(JointCalibration, TiesSpectralCalibrationsByTheirCovariance) {
  const Vehicle nominal = ReadVehicle("reference");
  std::mt19937 engine(5);
  std::vector<Vehicle> truths;
  std::vector<CalibrationRecord> records, read;
  const std::string dir = ::testing::TempDir() + "/joint_spectral";
  std::filesystem::create_directories(dir);
  for (int k = 0; k < 60; ++k) {
    truths.push_back(SampleVehicle(nominal, ManufacturingSpread(), 9, k + 1));
    const CalibrationSummary s = SpectralCalibration(nominal, truths.back(), &engine);
    records.push_back(RecordOf(s, "vehicle " + std::to_string(k + 1)));
    const std::string path = dir + "/v" + std::to_string(k) + ".json";
    WriteCalibration(path, "rec.csv", s, AssessHealth(s, nominal, HealthOptions()));
    read.push_back(ReadCalibration(path));
  }
  EXPECT_EQ(read[0].method, "spectral");
  ASSERT_EQ(read[0].correlation.rows(), 8);
  EXPECT_NEAR(read[0].correlation(0, 4), 0.4, 1e-12);
  const JointCalibrationSummary joint =
      CalibrateJointly(nominal, records, FastOptions(), JointCalibrationOptions());
  const JointCalibrationSummary from_files =
      CalibrateJointly(nominal, read, FastOptions(), JointCalibrationOptions());
  EXPECT_TRUE(joint.converged);
  EXPECT_EQ(joint.vehicles[0].method, "joint spectral");
  for (bool damper : {false, true}) {
    for (Corner c : kAllCorners) {
      SCOPED_TRACE(std::string(CornerName(c)) + (damper ? " damper" : " spring"));
      double separate = 0, together = 0;
      for (size_t k = 0; k < truths.size(); ++k) {
        const double truth = TrueValue(truths[k], c, damper);
        separate += std::pow(std::log(Estimate(records[k], c, damper) / truth), 2);
        together += std::pow(std::log(Estimate(joint.vehicles[k], c, damper) / truth), 2);
        EXPECT_NEAR(Estimate(from_files.vehicles[k], c, damper) /
                        Estimate(joint.vehicles[k], c, damper),
                    1.0, 1e-6);
      }
      // What shrinkage to the fleet can gain at best, sqrt(tau² / (tau² + sigma²)):
      // springs (spread std 2.9 %, sigma 2.5 %) 0.76, dampers (5.8 %, 2 %) 0.95.
      const double spread = (damper ? 0.10 : 0.05) / std::sqrt(3.0);
      const double sigma = damper ? 0.02 : 0.025;
      const double best = spread / std::hypot(spread, sigma);
      const double ratio = std::sqrt(together / separate);
      EXPECT_NEAR(ratio, best, 0.08);
    }
  }
}

// A spectral fit that freed the masses (at speed, by default) reports 15 values; the
// joint fit takes the block of the 8 corner values, their marginal correlation, from
// memory and from the file alike.
TEST(JointCalibration, TakesTheCornerBlockOfACalibrationThatFreedTheMasses) {
  const Vehicle nominal = ReadVehicle("reference");
  std::mt19937 engine(3);
  CalibrationSummary s = SpectralCalibration(nominal, nominal, &engine);
  ParameterEstimate mass;
  mass.name = "sprung_mass";
  mass.nominal = mass.value = nominal.sprung_mass;
  mass.log_std = 0.005;
  mass.std_dev = mass.value * mass.log_std;
  s.parameters.insert(s.parameters.begin(), mass);  // first, to test the mapping
  Eigen::MatrixXd correlation = Eigen::MatrixXd::Identity(9, 9);
  correlation.bottomRightCorner(8, 8) = s.correlation;
  correlation(0, 1) = correlation(1, 0) = 0.7;  // the mass with the FL spring
  s.correlation = correlation;
  const std::string path = ::testing::TempDir() + "/joint_masses.json";
  WriteCalibration(path, "rec.csv", s, AssessHealth(s, nominal, HealthOptions()));
  for (const CalibrationRecord& r : {RecordOf(s, "memory"), ReadCalibration(path)}) {
    SCOPED_TRACE(r.source);
    ASSERT_EQ(r.correlation.rows(), 8);
    EXPECT_NEAR(r.correlation(0, 4), 0.4, 1e-12);  // FL spring with FL damper
    EXPECT_NEAR(r.correlation(0, 1), 0.0, 1e-12);
  }
}

TEST(JointCalibration, LeavesAWornPartUntiedWithItsOwnEstimate) {
  const Vehicle nominal = ReadVehicle("reference");
  const TestFleet fleet = MakeFleet(nominal, 30, {ParseFault("FL:spring:0.35")});
  const JointCalibrationSummary joint =
      CalibrateJointly(nominal, fleet.records, FastOptions(), JointCalibrationOptions());
  ASSERT_EQ(joint.untied.size(), 1u);
  EXPECT_EQ(joint.untied[0].source, "vehicle 1");
  EXPECT_EQ(joint.untied[0].part, "FL.spring_stiffness");
  EXPECT_LT(joint.untied[0].z, -5);
  EXPECT_EQ(joint.fleet[0].tied, 29);
  // Not pulled towards the fleet: still flagged against the nominal values.
  const double separate = Estimate(fleet.records[0], Corner::kFL, false);
  EXPECT_NEAR(Estimate(joint.vehicles[0], Corner::kFL, false) / separate, 1.0, 0.02);
  const HealthAssessment health =
      AssessHealth(joint.vehicles[0], nominal, HealthOptions());
  EXPECT_TRUE(health.corner(Corner::kFL).spring.flagged);
}

TEST(JointCalibration, StartsAsWellFromTheCalibrationFiles) {
  const Vehicle nominal = ReadVehicle("reference");
  TestFleet fleet = MakeFleet(nominal, 6, {});
  const std::string dir = ::testing::TempDir() + "/joint_files";
  std::filesystem::create_directories(dir);
  std::vector<CalibrationRecord> read;
  std::mt19937 engine(3);
  for (size_t k = 0; k < fleet.truths.size(); ++k) {
    const CalibrationSummary s =
        Calibrate(nominal, CornerLayout(nominal), NoisyModes(fleet.truths[k], &engine),
                  FastOptions());
    const std::string path = dir + "/v" + std::to_string(k) + ".json";
    WriteCalibration(path, "rec.csv", s, AssessHealth(s, nominal, HealthOptions()));
    read.push_back(ReadCalibration(path));
    fleet.records[k] = RecordOf(s, path);
    EXPECT_EQ(read.back().recording, "rec.csv");
    ASSERT_EQ(read.back().layout.size(), 4);
    ASSERT_EQ(read.back().modes.size(), s.modes.size());
    EXPECT_NEAR(std::abs(read.back().modes[0].identified.shape(1) -
                         s.modes[0].identified.shape(1)),
                0, 1e-12);
  }
  const JointCalibrationSummary from_files =
      CalibrateJointly(nominal, read, FastOptions(), JointCalibrationOptions());
  const JointCalibrationSummary in_memory =
      CalibrateJointly(nominal, fleet.records, FastOptions(), JointCalibrationOptions());
  for (size_t k = 0; k < read.size(); ++k) {
    for (Corner c : kAllCorners) {
      EXPECT_NEAR(Estimate(from_files.vehicles[k], c, true) /
                      Estimate(in_memory.vehicles[k], c, true),
                  1.0, 1e-6);
    }
  }
}

TEST(JointCalibration, RefusesBadInput) {
  const Vehicle nominal = ReadVehicle("reference");
  const TestFleet fleet = MakeFleet(nominal, 4, {});
  auto expect_bad = [&](std::vector<CalibrationRecord> records, CalibrationOptions c,
                        JointCalibrationOptions j, const std::string& words) {
    try {
      CalibrateJointly(nominal, records, c, j);
      ADD_FAILURE() << "accepted; expected: " << words;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  expect_bad({fleet.records.begin(), fleet.records.begin() + 2}, FastOptions(), {},
             "at least 3 calibrations, got 2");
  std::vector<CalibrationRecord> other = fleet.records;
  other[2].vehicle = "midsize_suv";
  expect_bad(other, FastOptions(), {}, "vehicle 3 is a calibration of midsize_suv");
  std::vector<CalibrationRecord> bare = fleet.records;
  bare[1].modes.clear();
  expect_bad(bare, FastOptions(), {}, "vehicle 2: has no sensors or identified modes");
  CalibrationOptions tyres = FastOptions();
  tyres.free_tyre_stiffness = true;
  expect_bad(fleet.records, tyres, {}, "not the tyres");
  JointCalibrationOptions rounds;
  rounds.max_rounds = 0;
  expect_bad(fleet.records, FastOptions(), rounds, "max_rounds");
}

}  // namespace
}  // namespace suspcal
