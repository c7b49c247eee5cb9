#include "suspcal/health/baseline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include "suspcal/error.h"
#include "suspcal/fleet/fleet.h"
#include "suspcal/health/baseline_io.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

enum class Spread { kNormal, kUniform };

// A fleet whose springs and dampers are drawn by `spring` and `damper` (relative
// factors), with relative sigma `sigma`.
template <typename SpringFactor, typename DamperFactor>
std::vector<CalibrationRecord> FleetOf(int n, SpringFactor spring, DamperFactor damper,
                                       double sigma) {
  std::vector<CalibrationRecord> out;
  for (int k = 0; k < n; ++k) {
    CalibrationRecord r;
    r.source = "vehicle_" + std::to_string(k);
    r.vehicle = "reference_sedan";
    for (int c = 0; c < kNumCorners; ++c) {
      r.spring_stiffness[c] = 20000 * spring();
      r.spring_stiffness_std[c] = 20000 * sigma;
      r.damper_coefficient[c] = 1300 * damper();
      r.damper_coefficient_std[c] = 1300 * sigma;
    }
    out.push_back(r);
  }
  return out;
}

// A fleet of calibrations: every part's value spread by `part_spread` and measured with
// relative sigma `sigma`. Normal: one draw of std sqrt(part² + sigma²); uniform: parts
// within ±part_spread (bounded, as the fleet simulator draws them), times 1 + sigma z.
std::vector<CalibrationRecord> Fleet(int n, double part_spread, double sigma,
                                     unsigned seed, Spread spread = Spread::kNormal) {
  std::mt19937 engine(seed);
  std::normal_distribution<double> z;
  std::uniform_real_distribution<double> u(-part_spread, part_spread);
  auto factor = [&] {
    if (spread == Spread::kUniform) return (1 + u(engine)) * (1 + sigma * z(engine));
    return 1 + std::sqrt(part_spread * part_spread + sigma * sigma) * z(engine);
  };
  return FleetOf(n, factor, factor, sigma);
}

// The calibration summary holding the values and sigmas of `r`.
CalibrationSummary SummaryOf(const CalibrationRecord& r) {
  CalibrationSummary s;
  s.fitted.name = r.vehicle;
  for (Corner c : kAllCorners) {
    for (Part part : {Part::kSpring, Part::kDamper}) {
      ParameterEstimate p;
      p.name = ParameterName(c, part);
      p.value = part == Part::kSpring ? r.spring_stiffness[Index(c)]
                                      : r.damper_coefficient[Index(c)];
      p.std_dev = part == Part::kSpring ? r.spring_stiffness_std[Index(c)]
                                        : r.damper_coefficient_std[Index(c)];
      s.parameters.push_back(p);
    }
  }
  return s;
}

TEST(Baseline, RecoversMediansAndSeparatesPartSpreadFromCalibrationSigma) {
  const Baseline b = BuildBaseline(Fleet(400, 0.05, 0.04, 1), BaselineOptions());
  EXPECT_EQ(b.vehicles, 400);
  for (int c = 0; c < kNumCorners; ++c) {
    // 400 vehicles: the median to about 0.4 %, the spread to about 4 % of itself.
    EXPECT_NEAR(b.dampers[c].median / 1300, 1.0, 0.015);
    EXPECT_NEAR(b.springs[c].median / 20000, 1.0, 0.015);
    EXPECT_NEAR(b.dampers[c].observed_spread, std::hypot(0.05, 0.04), 0.01);
    EXPECT_NEAR(b.dampers[c].calibration_std, 0.04, 0.001);
    EXPECT_NEAR(b.dampers[c].part_spread, 0.05, 0.015);
  }
  // 1 % per vehicle over 8 parts: 0.001256 per part, z = 3.022.
  EXPECT_NEAR(b.part_false_alarm, 1 - std::pow(0.99, 1.0 / 8), 1e-12);
  EXPECT_NEAR(b.normal_z_threshold, 3.022, 1e-3);
  // On normal data the fleet's own 99 % quantile (4th largest of 400) is near it.
  EXPECT_EQ(b.threshold_rule, "fleet quantile");
  EXPECT_NEAR(b.z_threshold, 3.022, 0.5);
  BaselineOptions normal;
  normal.fleet_quantile = false;
  EXPECT_NEAR(BuildBaseline(Fleet(400, 0.05, 0.04, 1), normal).z_threshold, 3.022, 1e-3);
}

// With parts spread uniformly (bounded, as the fleet simulator draws them) the fleet's
// quantile sits below the normal threshold, and other cars of the same fleet still
// alarm at about the asked rate.
TEST(Baseline, FleetQuantileKeepsTheFalseAlarmRateOnBoundedSpread) {
  const Baseline b =
      BuildBaseline(Fleet(300, 0.1, 0.02, 3, Spread::kUniform), BaselineOptions());
  EXPECT_LT(b.z_threshold, b.normal_z_threshold - 0.3);
  const std::vector<CalibrationRecord> others =
      Fleet(4000, 0.1, 0.02, 4, Spread::kUniform);
  int alarms = 0;
  HealthOptions no_min_loss;
  no_min_loss.min_loss = 1e-9;
  for (const CalibrationRecord& r : others) {
    alarms += AssessHealthAgainstBaseline(SummaryOf(r), b, no_min_loss).AnyFlagged();
  }
  EXPECT_GT(alarms, 4000 * 0.002);
  EXPECT_LT(alarms, 4000 * 0.025);
}

// As the fleet simulator and the calibration make them: dampers bounded within ±10 %,
// springs nearly normal (their calibration sigma is as large as their spread). The MAD
// put the dampers' spread 1.26 times too high (0.077 against 0.061); with the threshold
// z set by the springs' normal tails for all parts (3.0-3.1 here), it found 254 of these
// 400 25 % damper losses, against 370 now.
TEST(Baseline, BoundedSpreadIsMeasuredByItsStandardDeviation) {
  auto fleet = [](int n, unsigned seed) {
    std::mt19937 engine(seed);
    std::normal_distribution<double> z;
    std::uniform_real_distribution<double> u(-0.1, 0.1);
    return FleetOf(
        n, [&] { return 1 + 0.036 * z(engine); },
        [&] { return (1 + u(engine)) * (1 + 0.02 * z(engine)); }, 0.02);
  };
  const Baseline b = BuildBaseline(fleet(300, 8), BaselineOptions());
  const double damper_std = std::sqrt(0.1 * 0.1 / 3 + 0.02 * 0.02);
  for (int c = 0; c < kNumCorners; ++c) {
    EXPECT_NEAR(b.dampers[c].observed_spread, damper_std, 0.006) << c;
    EXPECT_NEAR(b.springs[c].observed_spread, 0.036, 0.004) << c;
  }
  int found = 0, healthy_alarms = 0;
  const std::vector<CalibrationRecord> others = fleet(400, 9);
  for (size_t k = 0; k < others.size(); ++k) {
    healthy_alarms +=
        AssessHealthAgainstBaseline(SummaryOf(others[k]), b, HealthOptions())
            .AnyFlagged();
    CalibrationRecord worn = others[k];
    const Corner corner = kAllCorners[k % kNumCorners];
    worn.damper_coefficient[Index(corner)] *= 0.75;
    worn.damper_coefficient_std[Index(corner)] *= 0.75;
    const HealthAssessment h =
        AssessHealthAgainstBaseline(SummaryOf(worn), b, HealthOptions());
    int flags = 0;
    for (const CornerHealth& ch : h.corners)
      flags += ch.damper.flagged + ch.spring.flagged;
    found += h.corner(corner).damper.flagged && flags == 1;
  }
  EXPECT_LE(healthy_alarms, 400 * 0.025);
  EXPECT_GE(found, 400 * 0.9);
}

TEST(Baseline, LeavesOutAFaultyVehicleAndSaysWhy) {
  std::vector<CalibrationRecord> fleet = Fleet(120, 0.05, 0.03, 2);
  fleet[7].damper_coefficient[2] *= 0.4;  // RL damper 60 % down
  const Baseline b = BuildBaseline(fleet, BaselineOptions());
  ASSERT_EQ(b.excluded.size(), 1u);
  EXPECT_EQ(b.excluded[0].source, "vehicle_7");
  EXPECT_NE(b.excluded[0].reason.find("RL damper"), std::string::npos)
      << b.excluded[0].reason;
  EXPECT_EQ(b.vehicles, 119);
}

// A calibration without a verdict says nothing of the fleet, however its values look;
// one whose file predates verdicts is used.
TEST(Baseline, LeavesOutTheCalibrationsWithoutAVerdict) {
  std::vector<CalibrationRecord> fleet = Fleet(120, 0.05, 0.03, 2);
  for (CalibrationRecord& r : fleet) r.verdict = "healthy";
  fleet[3].verdict = "no_verdict";
  fleet[3].reasons = {{"model_mismatch", "the model misses the record's spectrum"}};
  fleet[9].verdict = "";
  const Baseline b = BuildBaseline(fleet, BaselineOptions());
  ASSERT_EQ(b.excluded.size(), 1u);
  EXPECT_EQ(b.excluded[0].source, "vehicle_3");
  EXPECT_NE(b.excluded[0].reason.find("no verdict: the model misses"), std::string::npos)
      << b.excluded[0].reason;
  EXPECT_EQ(b.vehicles, 119);
}

TEST(Baseline, RefusesMixedModelsAndTooFewVehicles) {
  std::vector<CalibrationRecord> fleet = Fleet(120, 0.05, 0.03, 3);
  fleet[5].vehicle = "midsize_suv";
  try {
    BuildBaseline(fleet, BaselineOptions());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("vehicle_5"), std::string::npos) << e.what();
  }
  try {
    BuildBaseline(Fleet(40, 0.05, 0.03, 4), BaselineOptions());  // 0.01 needs 100
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("at least 100"), std::string::npos) << e.what();
  }
  BaselineOptions loose;
  loose.false_alarm = 0.05;
  EXPECT_EQ(BuildBaseline(Fleet(40, 0.05, 0.03, 4), loose).vehicles, 40);
}

TEST(Baseline, FlagsAgainstTheFleetThreshold) {
  const Baseline b = BuildBaseline(Fleet(400, 0.05, 0.04, 5), BaselineOptions());
  CalibrationSummary s;
  s.fitted.name = "reference_sedan";
  for (Corner c : kAllCorners) {
    for (const char* part : {".damper_coefficient", ".spring_stiffness"}) {
      ParameterEstimate p;
      p.name = std::string(CornerName(c)) + part;
      const bool damper = part[1] == 'd';
      p.value = damper ? 1300 : 20000;
      p.std_dev = 0.04 * p.value;
      s.parameters.push_back(p);
    }
  }
  s.parameters[0].value = 1300 * 0.7;   // FL damper -30 %: z about -4.7, flagged
  s.parameters[2].value = 1300 * 0.85;  // FR damper -15 %: z about -2.3, not flagged
  const HealthAssessment h = AssessHealthAgainstBaseline(s, b, HealthOptions());
  EXPECT_TRUE(h.corner(Corner::kFL).damper.flagged);
  EXPECT_EQ(h.corner(Corner::kFL).damper.severity_percent, 25);
  EXPECT_FALSE(h.corner(Corner::kFR).damper.flagged);
  EXPECT_FALSE(h.corner(Corner::kRL).damper.flagged);
  s.fitted.name = "midsize_suv";
  EXPECT_THROW(AssessHealthAgainstBaseline(s, b, HealthOptions()), Error);
}

// `read` throws Error with each of `parts` in its message.
void ExpectRefused(const std::function<void()>& read, const std::vector<std::string>& parts) {
  try {
    read();
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    for (const std::string& part : parts)
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(Baseline, JsonRoundTripsAndBadFilesAreRefusedByName) {
  const std::string dir = ::testing::TempDir() + "/suspcal_baseline_test";
  std::filesystem::create_directories(dir);
  const Baseline b = BuildBaseline(Fleet(100, 0.05, 0.04, 6), BaselineOptions());
  WriteBaseline(dir + "/b.json", b);
  const Baseline back = ReadBaseline(dir + "/b.json");
  EXPECT_EQ(back.vehicle, b.vehicle);
  EXPECT_DOUBLE_EQ(back.z_threshold, b.z_threshold);
  EXPECT_DOUBLE_EQ(back.springs[3].part_spread, b.springs[3].part_spread);
  // A count beyond any int is refused before it is converted (found by fuzzing).
  std::ofstream(dir + "/many.json")
      << R"({"vehicle": "reference_sedan", "vehicles": 12633998487, "false_alarm": 0.01})";
  ExpectRefused([&] { ReadBaseline(dir + "/many.json"); },
                {"many.json: vehicles must be a whole number in [1, 1000000], got "
                 "12633998487"});
  std::ofstream(dir + "/calib.json")
      << R"({"vehicle": "reference_sedan", "corners": {"FL": {}}})";
  ExpectRefused([&] { ReadCalibration(dir + "/calib.json"); },
                {"calib.json", "corners.FL.spring_stiffness"});
  // A correlation (read for the joint fit of spectral calibrations) of the wrong shape.
  const std::string part = R"({"spring_stiffness": 2e4, "spring_stiffness_std": 400, )"
                           R"("damper_coefficient": 1300, "damper_coefficient_std": 30})";
  std::ofstream(dir + "/corr.json")
      << R"({"vehicle": "reference_sedan", "corners": {"FL": )" << part << R"(, "FR": )"
      << part << R"(, "RL": )" << part << R"(, "RR": )" << part
      << R"(}, "parameters": [{"name": "FL.spring_stiffness"}, )"
      << R"({"name": "FL.damper_coefficient"}], "correlation": [[1, 0.2], [0.2]]})";
  ExpectRefused([&] { ReadCalibration(dir + "/corr.json"); },
                {"corr.json: correlation[1]"});
}

TEST(Fleet, SampledVehiclesStayWithinTheSpreadAndAreDeterministic) {
  const Vehicle nominal = ReadVehicle("reference");
  const ManufacturingSpread spread;
  for (int index = 1; index <= 50; ++index) {
    const Vehicle v = SampleVehicle(nominal, spread, 7, index);
    EXPECT_TRUE(v.IsValid(nullptr));
    for (Corner c : kAllCorners) {
      EXPECT_LE(
          std::abs(v.corner(c).spring_stiffness / nominal.corner(c).spring_stiffness - 1),
          0.05 + 1e-12);
      EXPECT_LE(
          std::abs(v.corner(c).damper_coefficient / nominal.corner(c).damper_coefficient -
                   1),
          0.10 + 1e-12);
    }
    EXPECT_LE(std::abs(v.sprung_mass / nominal.sprung_mass - 1), 0.03 + 1e-12);
    EXPECT_EQ(VehicleToJson(v), VehicleToJson(SampleVehicle(nominal, spread, 7, index)));
  }
  EXPECT_NE(VehicleToJson(SampleVehicle(nominal, spread, 7, 1)),
            VehicleToJson(SampleVehicle(nominal, spread, 7, 2)));
}

TEST(Fleet, GeneratesCalibrationsAndABaselineAndResumes) {
  const std::string dir = ::testing::TempDir() + "/suspcal_fleet_test";
  std::filesystem::remove_all(dir);
  const Vehicle nominal = ReadVehicle("reference");
  FleetOptions options;
  options.count = 14;
  options.simulation.duration_s = 300;
  options.simulation.noise_snr_db = 30;
  options.baseline.false_alarm = 0.1;
  int calls = 0;
  const FleetSummary first =
      GenerateFleet(nominal, options, dir, [&](int, int) { ++calls; });
  EXPECT_EQ(calls, 14);
  EXPECT_EQ(first.baseline.vehicles + static_cast<int>(first.baseline.excluded.size()),
            14);
  EXPECT_TRUE(std::filesystem::exists(dir + "/baseline.json"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/vehicle_0014.truth.json"));
  // Interrupted after vehicle 3: the rest are kept, vehicle 3 is redone identically.
  const std::string third = dir + "/vehicle_0003.calibration.json";
  std::ifstream in(third);
  const std::string before((std::istreambuf_iterator<char>(in)),
                           std::istreambuf_iterator<char>());
  std::filesystem::remove(third);
  const FleetSummary second = GenerateFleet(nominal, options, dir);
  int reused = 0;
  for (const FleetVehicle& v : second.vehicles) reused += v.reused;
  EXPECT_EQ(reused, 13);
  std::ifstream again(third);
  const std::string after((std::istreambuf_iterator<char>(again)),
                          std::istreambuf_iterator<char>());
  EXPECT_EQ(before, after);
}

TEST(Fleet, ATooSmallCountIsRefusedBeforeAnyVehicleIsCalibrated) {
  const std::string dir = ::testing::TempDir() + "/suspcal_fleet_small";
  std::filesystem::remove_all(dir);
  FleetOptions options;
  options.count = 9;
  options.baseline.false_alarm = 0.1;
  std::string reason;
  EXPECT_FALSE(options.IsValid(&reason));
  EXPECT_NE(reason.find("at least 10"), std::string::npos) << reason;
  EXPECT_THROW(GenerateFleet(ReadVehicle("reference"), options, dir), Error);
  EXPECT_FALSE(std::filesystem::exists(dir));
}

// A calibration that cannot be written (here onto a full device) is the fleet's
// failure, reported with its cause, not one vehicle's; no further vehicle is started.
TEST(Fleet, AFileThatCannotBeWrittenStopsTheFleet) {
  const std::string dir = ::testing::TempDir() + "/suspcal_fleet_full";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::create_symlink("/dev/full", dir + "/vehicle_0001.calibration.json");
  FleetOptions options;
  options.count = 10;
  options.simulation.duration_s = 60;
  options.spectral = false;
  options.baseline.false_alarm = 0.1;
  try {
    GenerateFleet(ReadVehicle("reference"), options, dir);
    ADD_FAILURE() << "the fleet did not stop";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kComputation);
    EXPECT_NE(std::string(e.what()).find("vehicle_0001.calibration.json"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/vehicle_0010.truth.json"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/baseline.json"));
}

}  // namespace
}  // namespace suspcal
