#include "suspcal/monitor/monitor.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <random>

#include "internal/statistics.h"
#include "monitor/internal/model_correlations.h"
#include "suspcal/error.h"
#include "suspcal/recording/correlation.h"
#include "suspcal/recording/preprocessing.h"
#include "suspcal/simulation/road.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

class Monitor : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const Vehicle v = ReadVehicle("reference");
    SimulationOptions options;
    options.noise_snr_db = 30;
    reference_ = new MonitorReference(Build(v, options));
    model_ = new ChangeModel(MakeChangeModel(*reference_, v, CornerLayout(v)));
  }
  static void TearDownTestSuite() {
    delete reference_;
    delete model_;
  }

  static Eigen::MatrixXd Record(const SimulationOptions& options) {
    const Vehicle v = ReadVehicle("reference");
    return SimulatedRecord(v, CornerLayout(v), options);
  }
  static MonitorReference Build(const Vehicle& v, const SimulationOptions& options) {
    const Eigen::MatrixXd y = SimulatedRecord(v, CornerLayout(v), options);
    return BuildMonitorReference(y, SimulatedRecordInfo(CornerLayout(v), options, y),
                                 MonitorOptions());
  }
  static MonitorResult Test(const SimulationOptions& options) {
    const Eigen::MatrixXd y = Record(options);
    const SensorLayout layout = CornerLayout(ReadVehicle("reference"));
    return TestRecording(*reference_, y, SimulatedRecordInfo(layout, options, y),
                         MonitorOptions());
  }
  static SimulationOptions Healthy(std::uint64_t seed) {
    SimulationOptions options;
    options.noise_snr_db = 30;
    options.seed = seed;
    return options;
  }

  static MonitorReference* reference_;
  static ChangeModel* model_;  // the reference sedan's, for reference_
};

MonitorReference* Monitor::reference_ = nullptr;
ChangeModel* Monitor::model_ = nullptr;

TEST_F(Monitor, HealthyRecordsFollowTheirChiSquareDistribution) {
  // Ten healthy records of other seeds: no alarm, and a mean chi2 near its dof (the
  // mean of ten chi2(12) values has a standard deviation of 1.5).
  double sum = 0;
  for (std::uint64_t seed = 2; seed < 12; ++seed) {
    const MonitorResult r = Test(Healthy(seed));
    EXPECT_FALSE(r.alarm) << seed << ": chi2 " << r.chi2;
    EXPECT_EQ(r.dof, 12);
    sum += r.chi2;
  }
  EXPECT_NEAR(sum / 10, 12.0, 4.5);
}

TEST_F(Monitor, IgnoresTheExcitationLevel) {
  SimulationOptions louder = Healthy(2);
  louder.road.white_velocity_psd *= 16;  // four times the road amplitude
  EXPECT_NEAR(Test(louder).chi2, Test(Healthy(2)).chi2, 1e-6);
}

TEST_F(Monitor, SeesAStronglyWornDamper) {
  SimulationOptions faulty = Healthy(2);
  faulty.faults = {ParseFault("FL:damper:0.8")};
  EXPECT_LT(Test(faulty).p_value, Test(Healthy(2)).p_value);
  EXPECT_TRUE(Test(faulty).alarm);
}

TEST_F(Monitor, PointsToTheWornCornerAndEstimatesTheLoss) {
  const Vehicle v = ReadVehicle("reference");
  for (const char* fault : {"FL:damper:0.8", "RR:damper:0.8"}) {
    SimulationOptions faulty = Healthy(3);
    faulty.faults = {ParseFault(fault)};
    const MonitorResult r = Test(faulty);
    ASSERT_TRUE(r.alarm) << fault;
    const ChangeLocation location = LocateChange(*reference_, r, *model_);
    const std::string part = std::string(fault).substr(0, 2) + ".damper_coefficient";
    EXPECT_EQ(location.points_to, part) << fault;
    ASSERT_EQ(location.parts.size(), 8u);
    EXPECT_EQ(location.parts.front().part, part);
    // The loss is 80 %; the estimate along the model's curve sees 41-90 % here, 45-85 %
    // in the median over seeds (bench/monitor_study); -90 % is its grid's end.
    EXPECT_LT(location.parts.front().change, -0.3) << fault;
    EXPECT_GT(location.parts.front().change, -0.91) << fault;
    EXPECT_LT(location.parts.front().p_value, 1e-3) << fault;
  }
  // No alarm, no location (the change model made for the call).
  const MonitorResult healthy = Test(Healthy(3));
  ASSERT_FALSE(healthy.alarm);
  EXPECT_EQ(LocateChange(*reference_, healthy, v, CornerLayout(v)).points_to, "");
}

// eq. 9.10 on a residual that is exactly a point of part j's curve: the part gets it
// all, and every other part's statistic is zero, since the others' fit with it leaves
// nothing either.
TEST_F(Monitor, MinMaxLeavesToEachPartWhatTheOthersCannotExplain) {
  const ChangeModel& model = *model_;
  const int node = 20;  // δ = -0.3
  ASSERT_NEAR(model.log_changes[node], -0.3, 1e-12);
  MonitorResult r = Test(Healthy(3));
  r.alarm = true;
  for (int part : {0, 7}) {  // FL's spring, RR's damper
    const Eigen::MatrixXd d = reference_->null_space.transpose() *
                              (model.projectors[part][node] - model.nominal) *
                              reference_->subspace;
    r.residual = Eigen::Map<const Eigen::VectorXd>(d.data(), d.size());
    const ChangeLocation location =
        LocateChange(*reference_, r, model, LocationTest::kMinMax);
    EXPECT_EQ(location.test, LocationTest::kMinMax);
    ASSERT_EQ(location.parts.size(), 8u);
    EXPECT_EQ(location.points_to, model.parts[part]);
    EXPECT_NEAR(location.parts.front().change, std::expm1(-0.3), 1e-3);
    // Its tail leaves the residual's dimensions the other seven parts do not fit
    // (eq. 9.14).
    EXPECT_DOUBLE_EQ(
        location.parts.front().p_value,
        LocationPValue(location.parts.front().chi2, r.dof, r.covariance_dof, 7));
    for (const PartSensitivity& p : location.parts) {
      EXPECT_GT(p.separability, 0.0) << p.part;
      EXPECT_LE(p.separability, 1.0) << p.part;
      if (p.part != model.parts[part]) {
        EXPECT_LT(p.chi2, 1e-3 * location.parts.front().chi2) << p.part;
      }
    }
  }
}

TEST_F(Monitor, MinMaxPointsToTheWornCorner) {
  for (const char* fault : {"FL:damper:0.8", "RR:damper:0.8"}) {
    SimulationOptions faulty = Healthy(3);
    faulty.faults = {ParseFault(fault)};
    const MonitorResult r = Test(faulty);
    ASSERT_TRUE(r.alarm) << fault;
    const ChangeLocation location =
        LocateChange(*reference_, r, *model_, LocationTest::kMinMax);
    EXPECT_EQ(location.points_to, std::string(fault).substr(0, 2) + ".damper_coefficient")
        << fault;
    // The loss is 80 %: in the body band the test sees 26 % (RR) and 90 % (FL) here,
    // medians over 40 seeds of -90 % (FL, the grid's end) and -38 % (RR) in
    // bench/monitor_study.
    EXPECT_LT(location.parts.front().change, -0.2) << fault;
    EXPECT_GT(location.parts.front().change, -0.91) << fault;
  }
  // Both tests work in the covariance's whitened coordinates.
  MonitorResult singular = Test(Healthy(3));
  singular.covariance.setZero();
  for (LocationTest test : {LocationTest::kSensitivity, LocationTest::kMinMax}) {
    try {
      LocateChange(*reference_, singular, *model_, test);
      FAIL() << "expected an error";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kComputation);
    }
  }
}

// The model's side of the sensitivity test (eq. 9.6): its subspace is the one the
// reference's record finds, all but a few percent.
TEST_F(Monitor, TheModelsSubspaceIsTheReferences) {
  const ChangeModel& model = *model_;
  EXPECT_EQ(model.parts.size(), 8u);
  EXPECT_EQ(model.projectors.size(), 8u);
  // The squared cosines of the principal angles between the two subspaces.
  const Eigen::VectorXd cos2 = Eigen::MatrixXd(reference_->subspace.transpose() *
                                               model.nominal * reference_->subspace)
                                   .selfadjointView<Eigen::Lower>()
                                   .eigenvalues();
  EXPECT_GT(cos2.minCoeff(), 0.95) << cos2.transpose();
  const Eigen::VectorXd null_share =
      Eigen::MatrixXd(reference_->null_space.transpose() * model.nominal *
                      reference_->null_space)
          .selfadjointView<Eigen::Lower>()
          .eigenvalues();
  EXPECT_LT(null_share.maxCoeff(), 0.05) << null_share.transpose();
}

TEST_F(Monitor, LocatingNeedsTheSensorsAndTheReferencesGeometry) {
  const Vehicle v = ReadVehicle("reference");
  const MonitorResult r = Test(Healthy(3));
  SensorLayout three = CornerLayout(v);
  three.sensors.pop_back();
  EXPECT_THROW(LocateChange(*reference_, r, v, three), Error);
  EXPECT_THROW(LocateChange(*reference_, MonitorResult(), v, CornerLayout(v)), Error);
  MonitorReference no_rate = *reference_;
  no_rate.recording_rate_hz = 0;
  EXPECT_THROW(MakeChangeModel(no_rate, v, CornerLayout(v)), Error);
  // A change model made for other block rows.
  ChangeModel other = *model_;
  other.block_rows = 8;
  try {
    LocateChange(*reference_, r, other);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("another band or Hankel geometry"),
              std::string::npos)
        << e.what();
  }
}

// A reference file gives the same test to the last digit, and a damaged one is refused
// by file and field.
TEST_F(Monitor, ReferenceFilesRoundTripAndBadOnesAreRefused) {
  const std::string path = ::testing::TempDir() + "/suspcal_monitor_reference.json";
  WriteMonitorReference(path, *reference_);
  const MonitorReference read = ReadMonitorReference(path);
  EXPECT_EQ(read.channels, reference_->channels);
  EXPECT_EQ(read.block_rows, reference_->block_rows);
  EXPECT_EQ(read.blocks, 50);
  EXPECT_EQ(read.recording_rate_hz, 100.0);
  EXPECT_TRUE(read.subspace == reference_->subspace);
  EXPECT_TRUE(read.null_space == reference_->null_space);
  EXPECT_TRUE(read.covariance == reference_->covariance);
  EXPECT_EQ(read.covariance_method, CovarianceMethod::kBootstrap);
  EXPECT_EQ(read.bootstrap_replicates, 500);
  SimulationOptions faulty = Healthy(3);
  faulty.faults = {ParseFault("FL:damper:0.8")};
  const Eigen::MatrixXd y = Record(faulty);
  const RecordingInfo info =
      SimulatedRecordInfo(CornerLayout(ReadVehicle("reference")), faulty, y);
  EXPECT_EQ(TestRecording(read, y, info, {}).chi2,
            TestRecording(*reference_, y, info, {}).chi2);

  const std::string text = [&] {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  // Each damage, the field the message must name.
  const std::vector<std::pair<std::string, std::string>> damages = {
      {"\"covariance\"", "\"covariances\""},  // unknown field (and covariance missing)
      {"\"suspcal_monitor_reference\": 1", "\"suspcal_monitor_reference\": 2"},
      {"\"block_rows\": 13", "\"block_rows\": 12"},  // matrices of the wrong size
      {"\"blocks\": 50", "\"blocks\": \"many\""},
      {"\"channels\": [", "\"channels\": [\"FL\","},  // FL twice
      {"\"covariance_method\": \"bootstrap\"", "\"covariance_method\": \"jackknife\""},
      {"\"bootstrap_replicates\": 500", "\"bootstrap_replicates\": 5"}};
  const std::vector<std::string> named = {
      "covariances",       "suspcal_monitor_reference", "subspace", "blocks", "channels",
      "covariance_method", "bootstrap_replicates"};
  for (size_t k = 0; k < damages.size(); ++k) {
    SCOPED_TRACE(named[k]);
    std::string bad = text;
    const size_t at = bad.find(damages[k].first);
    ASSERT_NE(at, std::string::npos);
    bad.replace(at, damages[k].first.size(), damages[k].second);
    const std::string bad_path = ::testing::TempDir() + "/suspcal_bad_reference.json";
    std::ofstream(bad_path) << bad;
    try {
      ReadMonitorReference(bad_path);
      FAIL() << "expected an error";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
      EXPECT_NE(std::string(e.what()).find("suspcal_bad_reference.json"),
                std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find(named[k]), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ReadMonitorReference(::testing::TempDir() + "/no_such_reference.json"),
               Error);
  // A file written before the bootstrap (eq. 9.4b) holds a first-order covariance.
  std::string old_file = text;
  for (const char* key : {"\"covariance_method\"", "\"bootstrap_replicates\""}) {
    const size_t at = old_file.find(key);
    old_file.erase(at, old_file.find('\n', at) + 1 - at);
  }
  const std::string old_path = ::testing::TempDir() + "/suspcal_old_reference.json";
  std::ofstream(old_path) << old_file;
  EXPECT_EQ(ReadMonitorReference(old_path).covariance_method,
            CovarianceMethod::kFirstOrder);
  // References at several orders (eq. 9.16) as one file; a one-reference file reads as
  // one. A damaged one names the reference, and references of other channels are
  // refused.
  const std::string several = ::testing::TempDir() + "/suspcal_references.json";
  MonitorReference other = *reference_;
  other.source = "another";
  WriteMonitorReferences(several, {*reference_, other});
  const std::vector<MonitorReference> both = ReadMonitorReferences(several);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_EQ(both[1].source, "another");
  EXPECT_TRUE(both[1].covariance == reference_->covariance);
  EXPECT_EQ(ReadMonitorReferences(path).size(), 1u);
  other.channels[0] = "XX";
  WriteMonitorReferences(several, {*reference_, other});
  EXPECT_THROW(ReadMonitorReferences(several), Error);
  std::ofstream(several) << "{\"suspcal_monitor_references\": 1, \"references\": []}";
  EXPECT_THROW(ReadMonitorReferences(several), Error);
  std::string damaged = text;
  damaged.replace(damaged.find("\"blocks\": 50"), 12, "\"blocks\": \"many\"");
  std::ofstream(several) << "{\"suspcal_monitor_references\": 1, \"references\": ["
                         << damaged << "]}";
  try {
    ReadMonitorReferences(several);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("references[0]"), std::string::npos) << e.what();
  }
}

// Where the gap at the order is wide (the body band standing: singular values 0.55 and
// 0.15 of the first), the subspace is nearly linear in the data and the bootstrap of
// eq. 9.4b gives eq. 9.4's covariance. It repeats exactly (a fixed seed).
TEST_F(Monitor, TheBootstrapIsTheFirstOrderCovarianceWhereTheGapIsWide) {
  const Vehicle v = ReadVehicle("reference");
  const SimulationOptions options = Healthy(1);
  const Eigen::MatrixXd y = Record(options);
  const RecordingInfo info = SimulatedRecordInfo(CornerLayout(v), options, y);
  MonitorOptions first_order;
  first_order.covariance = CovarianceMethod::kFirstOrder;
  const MonitorReference a = BuildMonitorReference(y, info, first_order);
  const MonitorReference b = BuildMonitorReference(y, info, MonitorOptions());
  EXPECT_TRUE(b.covariance == reference_->covariance);
  EXPECT_EQ(a.covariance_method, CovarianceMethod::kFirstOrder);
  EXPECT_EQ(a.bootstrap_replicates, 0);
  // The bootstrap's 500 replicates leave a relative scatter of about (2 / 500)^0.5 in
  // each variance; the whitened ratio's eigenvalues stay near 1.
  const Eigen::VectorXd ratio = Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd>(
                                    b.covariance, a.covariance)
                                    .eigenvalues();
  EXPECT_NEAR(ratio.mean(), 1.0, 0.1) << ratio.transpose();
  EXPECT_GT(ratio.minCoeff(), 0.6) << ratio.transpose();
  EXPECT_LT(ratio.maxCoeff(), 1.6) << ratio.transpose();
  // A test record's share is estimated as its reference's was.
  const SimulationOptions test = Healthy(2);
  const Eigen::MatrixXd t = Record(test);
  const RecordingInfo test_info = SimulatedRecordInfo(CornerLayout(v), test, t);
  EXPECT_DOUBLE_EQ(TestRecording(a, t, test_info, MonitorOptions()).chi2,
                   TestRecording(a, t, test_info, first_order).chi2);
  EXPECT_NE(TestRecording(a, t, test_info, first_order).chi2,
            TestRecording(b, t, test_info, first_order).chi2);
  MonitorOptions few = MonitorOptions();
  few.bootstrap_replicates = 99;
  EXPECT_FALSE(few.IsValid(nullptr));
  EXPECT_THROW(BuildMonitorReference(y, info, few), Error);
}

// A simulated record of the reference sedan, 30 dB noise, with its description.
struct SimulatedTestRecord {
  Eigen::MatrixXd data;
  RecordingInfo info;
};
SimulatedTestRecord Simulated(const std::string& road, double speed, std::uint64_t seed,
                              const std::vector<Fault>& faults) {
  const Vehicle v = ReadVehicle("reference");
  SimulationOptions simulation;
  simulation.noise_snr_db = 30;
  simulation.seed = seed;
  simulation.faults = faults;
  simulation.road = ParseRoad(road, speed);
  SimulatedTestRecord r;
  r.data = SimulatedRecord(v, CornerLayout(v), simulation);
  r.info = SimulatedRecordInfo(CornerLayout(v), simulation, r.data);
  return r;
}

// At speed the front-to-rear delay is part of the structure (docs/monitor.md §4): with a
// reference recorded at the same speed, another road class (four times the roughness of
// ISO 8608 C) raises no alarm, and a half-worn damper does, located by the model at
// that speed. In the ride band: the body band's order sits on two nearly equal singular
// values at 15 m/s, and its bootstrap covariance (eq. 9.4b) then leaves it little power.
TEST(MonitorAtSpeed, ToleratesAnotherRoadAtTheReferencesSpeed) {
  const MonitorOptions options = RideBandMonitorOptions();
  const SimulatedTestRecord ref = Simulated("iso8608:C", 15, 1, {});
  const MonitorReference reference = BuildMonitorReference(ref.data, ref.info, options);
  const SimulatedTestRecord rougher = Simulated("iso8608:D", 15, 2, {});
  const MonitorResult other_road =
      TestRecording(reference, rougher.data, rougher.info, options);
  EXPECT_FALSE(other_road.alarm) << other_road.chi2;
  const SimulatedTestRecord worn =
      Simulated("iso8608:C", 15, 2, {ParseFault("FL:damper:0.5")});
  const MonitorResult faulty = TestRecording(reference, worn.data, worn.info, options);
  EXPECT_TRUE(faulty.alarm) << faulty.chi2;
  // The sensitivity test's model at the records' speed names the part and its loss.
  const Vehicle v = ReadVehicle("reference");
  const ChangeLocation location = LocateChange(reference, faulty, v, CornerLayout(v), 15);
  EXPECT_EQ(location.points_to, "FL.damper_coefficient");
  EXPECT_LT(location.parts.front().change, -0.3) << location.parts.front().change;
  EXPECT_GT(location.parts.front().change, -0.8) << location.parts.front().change;
  EXPECT_THROW(MakeChangeModel(reference, v, CornerLayout(v), -1), Error);
}

// Against a standing reference, a record at 15 m/s alarms for the speed alone; with the
// model's shift for the speed change taken out (eq. 9.9) it does not, while a 50 %
// damper loss at that speed still alarms and is located (docs/monitor.md §4).
TEST(MonitorAtSpeed, TheModelsShiftTakesOutAnotherSpeed) {
  const Vehicle v = ReadVehicle("reference");
  const MonitorOptions options = RideBandMonitorOptions();
  const SimulatedTestRecord ref = Simulated("white", 0, 1, {});
  const MonitorReference reference = BuildMonitorReference(ref.data, ref.info, options);
  const Eigen::VectorXd shift = SpeedShift(reference, v, CornerLayout(v), 0, 15);
  ASSERT_EQ(shift.size(), 32);
  const SimulatedTestRecord healthy = Simulated("iso8608:C", 15, 2, {});
  const MonitorResult raw = TestRecording(reference, healthy.data, healthy.info, options);
  EXPECT_TRUE(raw.alarm) << raw.chi2;
  const MonitorResult quiet = ShiftResidual(raw, shift);
  EXPECT_FALSE(quiet.alarm) << quiet.chi2;
  EXPECT_NEAR(quiet.chi2, 32, 16);  // chi2(32) has a standard deviation of 8
  // The record at speed pins its subspace down better than the standing reference, whose
  // blocks then carry most of the covariance: fewer effective degrees of freedom than
  // the 98 of two equal shares (eq. 9.5b), the same after the shift.
  EXPECT_GT(raw.covariance_dof, 49);
  EXPECT_LT(raw.covariance_dof, 90);
  EXPECT_DOUBLE_EQ(quiet.covariance_dof, raw.covariance_dof);
  EXPECT_DOUBLE_EQ(quiet.threshold, raw.threshold);
  EXPECT_GT(quiet.threshold, MonitorThreshold(32, 98, 0.01));
  const SimulatedTestRecord worn =
      Simulated("iso8608:C", 15, 3, {ParseFault("FL:damper:0.5")});
  const MonitorResult faulty =
      ShiftResidual(TestRecording(reference, worn.data, worn.info, options), shift);
  EXPECT_TRUE(faulty.alarm) << faulty.chi2;
  const ChangeLocation location = LocateChange(reference, faulty, v, CornerLayout(v), 15);
  EXPECT_EQ(location.points_to, "FL.damper_coefficient");
  EXPECT_THROW(ShiftResidual(raw, Eigen::VectorXd::Zero(12)), Error);
  EXPECT_THROW(SpeedShift(reference, v, CornerLayout(v), 0, -15), Error);
}

// The ride band (RideBandMonitorOptions) sees a 50 % damper loss, which the body band
// finds in under half the records (docs/results/monitor.md), stays quiet on healthy
// records, and names the worn damper; its directional alarm (eq. 9.15) sees a 25 % loss
// too.
TEST(MonitorRideBand, SeesAndLocatesAHalfWornDamper) {
  const Vehicle v = ReadVehicle("reference");
  const MonitorOptions options = RideBandMonitorOptions();
  const SimulatedTestRecord ref = Simulated("white", 0, 1, {});
  const MonitorReference reference = BuildMonitorReference(ref.data, ref.info, options);
  EXPECT_DOUBLE_EQ(reference.sample_rate_hz, 50.0);
  EXPECT_DOUBLE_EQ(reference.recording_rate_hz, 100.0);
  // The bootstrap would overstate the scatter at this band's order (docs/monitor.md §5).
  EXPECT_EQ(reference.covariance_method, CovarianceMethod::kFirstOrder);
  const ChangeModel model = MakeChangeModel(reference, v, CornerLayout(v));
  for (std::uint64_t seed : {2, 3}) {
    SCOPED_TRACE(seed);
    const SimulatedTestRecord healthy = Simulated("white", 0, seed, {});
    const MonitorResult quiet =
        TestRecording(reference, healthy.data, healthy.info, options);
    EXPECT_EQ(quiet.dof, 32);
    EXPECT_GT(quiet.covariance_dof, 90);  // two records alike: close to 2 x 49
    EXPECT_LE(quiet.covariance_dof, 98);
    EXPECT_FALSE(quiet.alarm) << quiet.chi2;
    const ChangeLocation nowhere = LocateChange(reference, quiet, model);
    EXPECT_FALSE(nowhere.alarm) << nowhere.parts.front().chi2;
    EXPECT_EQ(nowhere.points_to, "");
    // Above chi²(1)'s one-sided level for one of eight parts (9.1): 32 residuals on a
    // covariance of about 97 degrees of freedom (eq. 9.14). Losses or gains: above
    // 10.4, and above the losses' level.
    EXPECT_GT(nowhere.threshold, 13);
    EXPECT_LT(nowhere.threshold, 17);
    const ChangeLocation either = LocateChange(
        reference, quiet, model, LocationTest::kSensitivity, AlarmSide::kEither);
    EXPECT_GT(either.threshold, nowhere.threshold + 1);
    EXPECT_LT(either.threshold, 20);
    EXPECT_FALSE(either.alarm);
    // A 25 % loss: below the test's threshold over all 32 directions (p 0.08 on these
    // seeds), above the directional alarm's along the damper's curve (eq. 9.15).
    const SimulatedTestRecord slightly =
        Simulated("white", 0, seed, {ParseFault("FL:damper:0.25")});
    const MonitorResult weak =
        TestRecording(reference, slightly.data, slightly.info, options);
    EXPECT_FALSE(weak.alarm) << weak.chi2;
    const ChangeLocation directional = LocateChange(reference, weak, model);
    EXPECT_TRUE(directional.alarm) << directional.parts.front().chi2;
    EXPECT_EQ(directional.points_to, "FL.damper_coefficient");
    EXPECT_LT(directional.parts.front().p_value, 1e-3);
    for (const char* fault : {"FL:damper:0.5", "FR:damper:0.5"}) {
      const SimulatedTestRecord worn = Simulated("white", 0, seed, {ParseFault(fault)});
      const MonitorResult r = TestRecording(reference, worn.data, worn.info, options);
      EXPECT_TRUE(r.alarm) << fault << ": chi2 " << r.chi2;
      EXPECT_LT(r.p_value, quiet.p_value) << fault;
      const ChangeLocation location = LocateChange(reference, r, model);
      const std::string part = std::string(fault).substr(0, 2) + ".damper_coefficient";
      EXPECT_EQ(location.points_to, part) << fault;
      // 24-43 % here; 29-55 % in the median over seeds (bench/monitor_study).
      EXPECT_LT(location.parts.front().change, -0.15) << fault;
      EXPECT_GT(location.parts.front().change, -0.8) << fault;
    }
    // A damper 40 % stronger: a gain, which the directional alarm for either side finds
    // and names. The alarm for losses never names it: on so large a change it is
    // raised through another part's curve (here the FL spring's), by the residual's
    // share along it (docs/monitor.md eq. 9.15b).
    Vehicle stiffer = v;
    stiffer.corner(Corner::kFL).damper_coefficient *= 1.4;
    SimulationOptions simulation;
    simulation.noise_snr_db = 30;
    simulation.seed = seed;
    const Eigen::MatrixXd y = SimulatedRecord(stiffer, CornerLayout(v), simulation);
    const MonitorResult gained = TestRecording(
        reference, y, SimulatedRecordInfo(CornerLayout(v), simulation, y), options);
    EXPECT_TRUE(gained.alarm) << gained.chi2;
    const ChangeLocation gain_either = LocateChange(
        reference, gained, model, LocationTest::kSensitivity, AlarmSide::kEither);
    EXPECT_TRUE(gain_either.alarm) << gain_either.parts.front().chi2;
    EXPECT_EQ(gain_either.points_to, "FL.damper_coefficient");
    EXPECT_GT(gain_either.parts.front().change, 0.15);
    const ChangeLocation gain_loss = LocateChange(reference, gained, model);
    if (gain_loss.alarm) {
      EXPECT_NE(gain_loss.points_to, "FL.damper_coefficient");
      for (const PartSensitivity& part : gain_loss.parts) {
        if (part.part == gain_loss.points_to) {
          EXPECT_LT(part.change, 0);
        }
      }
    }
  }
}

// The model's lag correlations (eq. 9.6) are a long record's, conditioned as the ride
// band conditions it, standing and at 15 m/s, where the rear wheels' delayed input makes
// the rear-front correlations far from symmetric (so a transposed R_k would fail).
TEST(MonitorModel, CorrelationsAreALongRecordsStandingAndAtSpeed) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  internal::Conditioning conditioning;
  conditioning.recording_rate_hz = 100;
  conditioning.factor = 2;
  conditioning.cutoff_hz = AntiAliasCutoff(100, 20, 2);
  constexpr int kMaxLag = 19;
  for (const char* road : {"white", "iso8608:C"}) {
    SCOPED_TRACE(road);
    SimulationOptions options;
    options.duration_s = 1200;
    options.road = ParseRoad(road, std::string(road) == "white" ? 0.0 : 15.0);
    const Eigen::MatrixXd y = SimulatedRecord(v, layout, options);
    Decimator decimator(4, 100, conditioning.cutoff_hz, 8, 2);
    Eigen::MatrixXd decimated;
    decimator.Process(y, &decimated);
    CorrelationAccumulator accumulator(4, kMaxLag, decimated.cols(), 10);
    accumulator.Add(decimated);
    const Correlations data = accumulator.Finish(50);
    const std::vector<Eigen::MatrixXd> model =
        internal::ModelLagCorrelations(v, layout, options.road, conditioning, kMaxLag);
    ASSERT_EQ(model.size(), kMaxLag + 1u);
    double worst = 0;
    for (int k = 0; k <= kMaxLag; ++k) {
      worst = std::max(worst,
                       (data.Lag(k) / data.Lag(0).trace() - model[k] / model[0].trace())
                           .cwiseAbs()
                           .maxCoeff());
    }
    // A record's scatter: about 0.002-0.005 over 20 minutes.
    EXPECT_LT(worst, 0.01);
    if (std::string(road) != "white") {
      // At the delay (0.19 s, 9.5 samples), RL follows FL far more than FL follows RL.
      EXPECT_GT((model[9](2, 0) - model[9](0, 2)) / model[0].trace(), 0.05);
    }
  }
}

TEST(MonitorStatistics, ChiSquareTailMatchesKnownValues) {
  EXPECT_NEAR(internal::ChiSquareUpperTail(3.841458820694124, 1), 0.05, 1e-9);
  EXPECT_NEAR(internal::ChiSquareUpperTail(26.21696730553585, 12), 0.01, 1e-9);
  EXPECT_NEAR(internal::ChiSquareUpperTail(12.0, 12), 0.4457, 1e-4);
  EXPECT_DOUBLE_EQ(internal::ChiSquareUpperTail(0.0, 5), 1.0);
}

// The test's tail is p F(p, nu - p + 1) (eq. 9.5): the F quantiles of the tables
// (F(5, 10) at 5 %, F(4, 20) at 1 %, F(1, 10) = t(10)² at 5 %), and chi²(p) as nu grows.
TEST(MonitorStatistics, TheTestsTailIsSnedecorsF) {
  EXPECT_NEAR(MonitorPValue(5 * 3.325834530, 5, 14), 0.05, 1e-7);
  EXPECT_NEAR(MonitorPValue(4 * 4.430690, 4, 23), 0.01, 1e-6);
  EXPECT_NEAR(MonitorPValue(2.228138852 * 2.228138852, 1, 10), 0.05, 1e-7);
  EXPECT_NEAR(MonitorPValue(40, 32, 1e9), internal::ChiSquareUpperTail(40, 32), 1e-6);
  EXPECT_DOUBLE_EQ(MonitorPValue(0, 12, 60), 1.0);
  EXPECT_NEAR(MonitorThreshold(5, 14, 0.05), 5 * 3.325834530, 1e-6);
  EXPECT_GT(MonitorThreshold(32, 60, 0.01), MonitorThreshold(32, 200, 0.01));
  EXPECT_THROW(MonitorPValue(10, 12, 11), Error);  // nu - p + 1 must be > 0
  EXPECT_THROW(MonitorThreshold(12, 60, 0), Error);
}

// One part's location statistic in the linear limit, in the true covariance's whitened
// coordinates: the residual x ~ N(0, I), its covariance's estimate V = W / nu with
// W ~ Wishart(I, nu) by Bartlett's factor, the part's direction the coordinate after
// `free` fitted ones; scaled as the test's statistic (eq. 9.5) by m / nu. The GLS fit's
// gain from the part, T²(coordinates free..) - T²(coordinates free + 1..).
std::vector<double> SimulatedLocationStatistics(int p, double nu, int free, int draws) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  std::vector<double> stats;
  auto hotelling = [](const Eigen::VectorXd& x, const Eigen::MatrixXd& v) {
    return x.dot(v.ldlt().solve(x));
  };
  for (int d = 0; d < draws; ++d) {
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(p, p);
    Eigen::VectorXd x(p);
    for (int i = 0; i < p; ++i) {
      a(i, i) = std::sqrt(std::chi_squared_distribution<double>(nu - i)(rng));
      for (int j = 0; j < i; ++j) a(i, j) = normal(rng);
      x(i) = normal(rng);
    }
    const Eigen::MatrixXd v = a * a.transpose() / nu;
    const int k = p - free;
    const double gain =
        hotelling(x.tail(k), v.bottomRightCorner(k, k)) -
        (k > 1 ? hotelling(x.tail(k - 1), v.bottomRightCorner(k - 1, k - 1)) : 0.0);
    stats.push_back(gain * (nu - p + 1) / nu);
  }
  return stats;
}

TEST(MonitorStatistics, TheLocationTailIsThatOfAnEstimatedCovariance) {
  // One dimension: Student's t², F(1, nu).
  EXPECT_DOUBLE_EQ(LocationPValue(4.2, 1, 30), MonitorPValue(4.2, 1, 30));
  // A long record: chi²(1).
  EXPECT_NEAR(LocationPValue(6.635, 32, 1e7), 0.01, 1e-4);
  EXPECT_DOUBLE_EQ(LocationPValue(0, 12, 60), 1.0);
  EXPECT_THROW(LocationPValue(5, 12, 11), Error);      // nu must exceed dof - 1
  EXPECT_THROW(LocationPValue(5, 12, 60, 12), Error);  // a direction must be left
  EXPECT_THROW(DirectionalThreshold(12, 60, 0.01, 0, AlarmSide::kEither), Error);
  // The tail's integral is the statistic's mean, (m / (m' - 2)) (nu - 1) / (nu - q - 1).
  for (int free : {0, 7}) {
    const int p = 32, q = p - free - 1;
    const double nu = 80, m = nu - p + 1, m_left = nu - (p - free) + 1;
    double mean = 0;
    for (double x = 0.025; x < 80; x += 0.05)
      mean += 0.05 * LocationPValue(x, p, nu, free);
    EXPECT_NEAR(mean, m / (m_left - 2) * (nu - 1) / (nu - q - 1), 2e-3) << free;
  }
  // Against simulated statistics, at the 10 % and 1 % levels and at the directional
  // alarm's of eight parts (the largest of eight independent ones).
  constexpr int kDraws = 20000;
  for (int free : {0, 7}) {
    const std::vector<double> stats = SimulatedLocationStatistics(12, 60, free, kDraws);
    for (double level : {0.1, 0.01}) {
      const double x = DirectionalThreshold(12, 60, level, 1, AlarmSide::kEither, free);
      EXPECT_NEAR(LocationPValue(x, 12, 60, free), level, 1e-9);
      const double above =
          std::count_if(stats.begin(), stats.end(), [x](double s) { return s > x; });
      const double sigma = std::sqrt(level * (1 - level) / kDraws);
      EXPECT_NEAR(above / kDraws, level, 4 * sigma) << free << " " << level;
    }
  }
  const double eight = DirectionalThreshold(12, 60, 0.01, 8, AlarmSide::kEither);
  EXPECT_NEAR(1 - std::pow(1 - LocationPValue(eight, 12, 60), 8), 0.01, 1e-9);
  EXPECT_GT(eight, DirectionalThreshold(12, 60, 0.01, 1, AlarmSide::kEither));
  // Losses only (eq. 9.15b): each part's level twice Šidák's, so a lower threshold.
  const double losses = DirectionalThreshold(12, 60, 0.01, 8, AlarmSide::kLoss);
  EXPECT_NEAR(LocationPValue(losses, 12, 60), 2 * LocationPValue(eight, 12, 60), 1e-9);
  EXPECT_LT(losses, eight);
  // A rate so high that every loss alarms.
  EXPECT_EQ(DirectionalThreshold(12, 60, 0.999, 8, AlarmSide::kLoss), 0.0);
}

// Tests at several orders (eq. 9.16): each at Šidák's rate for their number, and the
// verdict names the directional alarm's part of the smallest p-value.
TEST(MonitorStatistics, JointTestsKeepTheRateAndNameTheStrongestLoss) {
  EXPECT_NEAR(JointFalseAlarm(0.01, 2), 1 - std::sqrt(0.99), 1e-15);
  EXPECT_NEAR(JointFalseAlarm(0.01, 1), 0.01, 1e-15);
  EXPECT_THROW(JointFalseAlarm(0.01, 0), Error);
  EXPECT_THROW(JointFalseAlarm(1, 2), Error);
  auto part = [](const std::string& name, double p_value) {
    PartSensitivity s;
    s.part = name;
    s.p_value = p_value;
    s.change = -0.2;
    return s;
  };
  MonitorResult quiet, loud;
  quiet.p_value = 0.3;
  loud.p_value = 1e-4;
  loud.alarm = true;
  ChangeLocation a, b;
  a.parts = {part("RR.damper_coefficient", 1e-5), part("FL.damper_coefficient", 0.2)};
  a.alarm = true;
  a.points_to = "RR.damper_coefficient";
  b.parts = {part("FL.damper_coefficient", 1e-3), part("RR.damper_coefficient", 0.5)};
  b.alarm = true;
  b.points_to = "FL.damper_coefficient";
  JointMonitorResult joint = CombineTests({6, 10}, {quiet, loud}, {a, b});
  EXPECT_TRUE(joint.alarm);
  EXPECT_TRUE(joint.directional_alarm);
  EXPECT_EQ(joint.points_to, "RR.damper_coefficient");
  // Without a directional alarm: the best part of the test of the smallest p-value.
  a.alarm = b.alarm = false;
  a.points_to = "";
  joint = CombineTests({6, 10}, {quiet, loud}, {a, b});
  EXPECT_FALSE(joint.directional_alarm);
  EXPECT_EQ(joint.points_to, "FL.damper_coefficient");
  // No alarm: nowhere; no model: no location.
  joint = CombineTests({6, 10}, {quiet, quiet}, {a, a});
  EXPECT_FALSE(joint.alarm);
  EXPECT_EQ(joint.points_to, "");
  EXPECT_TRUE(CombineTests({6, 10}, {quiet, loud}, {}).points_to.empty());
  EXPECT_THROW(CombineTests({}, {}, {}), Error);
  EXPECT_THROW(CombineTests({6}, {quiet, loud}, {}), Error);
  EXPECT_THROW(CombineTests({6, 10}, {quiet, loud}, {a}), Error);
}

TEST(MonitorInput, RefusesShortRecordsAndBadOptions) {
  const Vehicle v = ReadVehicle("reference");
  SimulationOptions options;
  options.duration_s = 120;
  const Eigen::MatrixXd y = SimulatedRecord(v, CornerLayout(v), options);
  const RecordingInfo info = SimulatedRecordInfo(CornerLayout(v), options, y);
  try {
    BuildMonitorReference(y, info, MonitorOptions());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos) << e.what();
  }
  MonitorOptions bad;
  bad.order = 30;
  bad.null_vectors = 2;
  EXPECT_FALSE(bad.IsValid(nullptr));
}

}  // namespace
}  // namespace suspcal
