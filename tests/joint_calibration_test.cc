#include "suspcal/joint_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "suspcal/error.h"
#include "suspcal/fault.h"
#include "suspcal/fleet.h"
#include "suspcal/health.h"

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
  const Vehicle nominal = LoadVehicle("reference");
  const TestFleet fleet = MakeFleet(nominal, 40, {});
  const JointCalibrationSummary joint =
      CalibrateJointly(nominal, fleet.records, FastOptions(), JointCalibrationOptions());
  ASSERT_EQ(joint.vehicles.size(), fleet.records.size());
  std::cerr << joint.Report();
  for (int j = 0; j < 8; ++j) {
    const Corner c = kAllCorners[j % 4];
    const bool d = j >= 4;
    double m = 0, s2 = 0, v2 = 0;
    int n = fleet.records.size();
    for (auto& r : fleet.records) m += std::log(Estimate(r, c, d)) / n;
    for (auto& r : fleet.records) {
      s2 += std::pow(std::log(Estimate(r, c, d)) - m, 2) / (n - 1);
      const double sd =
          d ? r.damper_coefficient_std[Index(c)] : r.spring_stiffness_std[Index(c)];
      v2 += std::pow(sd / Estimate(r, c, d), 2) / n;
    }
    double e2 = 0;
    for (size_t k = 0; k < fleet.records.size(); ++k)
      e2 += std::pow(std::log(Estimate(fleet.records[k], c, d) /
                              TrueValue(fleet.truths[k], c, d)),
                     2) /
            n;
    std::cerr << j << " observed " << std::sqrt(s2) << " sigma " << std::sqrt(v2)
              << " error " << std::sqrt(e2) << " scale "
              << fleet.records[j].covariance_scale << "\n";
  }
  for (int k = 0; k < 0; ++k)
    std::cerr << Estimate(fleet.records[k], Corner::kRL, true) << " "
              << Estimate(joint.vehicles[k], Corner::kRL, true) << " "
              << TrueValue(fleet.truths[k], Corner::kRL, true) << " sd "
              << fleet.records[k].damper_coefficient_std[2] << "\n";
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

TEST(JointCalibration, LeavesAWornPartUntiedWithItsOwnEstimate) {
  const Vehicle nominal = LoadVehicle("reference");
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
  const Vehicle nominal = LoadVehicle("reference");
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
    WriteCalibrationJson(path, "rec.csv", s, AssessHealth(s, nominal, HealthOptions()));
    read.push_back(ReadCalibrationJson(path));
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
  const Vehicle nominal = LoadVehicle("reference");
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
