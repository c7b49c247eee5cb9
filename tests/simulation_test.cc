#include "suspcal/simulation/simulation.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <unsupported/Eigen/KroneckerProduct>

#include "suspcal/error.h"
#include "suspcal/recording/recording.h"
#include "suspcal/simulation/comfort.h"
#include "suspcal/vehicle/model.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

// Keeps every sample.
class Collector : public SampleSink {
 public:
  void Consume(double time, const Eigen::Ref<const Eigen::VectorXd>& a) override {
    times.push_back(time);
    samples.emplace_back(a);
  }
  std::vector<double> times;
  std::vector<Eigen::VectorXd> samples;
};

double Rms(const std::vector<Eigen::VectorXd>& samples, int channel) {
  double sum = 0;
  for (const auto& s : samples) sum += s(channel) * s(channel);
  return std::sqrt(sum / samples.size());
}

TEST(Simulation, AccelerationRmsMatchesTheStationaryCovariance) {
  // A P + P A' + B W B' = 0 with W = S/2 I, the two-sided intensity of a white road
  // velocity of one-sided PSD S: the body-acceleration variance is C P C'.
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  SimulationOptions options;
  options.duration_s = 1200;
  const StateSpaceModel m = BuildStateSpace(v, layout, RoadCutoff(options.road));
  const int n = StateSpaceModel::kNumStates;
  const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd lyapunov =
      Eigen::kroneckerProduct(identity, m.a) + Eigen::kroneckerProduct(m.a, identity);
  const Eigen::MatrixXd q = 0.5 * options.road.white_velocity_psd * m.b * m.b.transpose();
  const Eigen::VectorXd p_vec =
      lyapunov.fullPivLu().solve(-Eigen::Map<const Eigen::VectorXd>(q.data(), n * n));
  const Eigen::MatrixXd p = Eigen::Map<const Eigen::MatrixXd>(p_vec.data(), n, n);
  const Eigen::VectorXd expected = (m.c * p * m.c.transpose()).diagonal().cwiseSqrt();
  const SimulationSummary s = Simulate(v, layout, options, nullptr);
  for (int i = 0; i < layout.size(); ++i) {
    SCOPED_TRACE(layout.sensors[i].name);
    EXPECT_NEAR(s.signal_rms[i] / expected(i), 1.0, 0.05);
  }
  EXPECT_NEAR(s.ride.corners[0].body_acceleration_rms, s.signal_rms[0], 1e-12);
}

TEST(Simulation, DeterministicForASeed) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  SimulationOptions options;
  options.duration_s = 5;
  options.noise_snr_db = 20;
  options.road = ParseRoad("iso8608:C", std::nullopt);
  Collector a, b, c;
  Simulate(v, layout, options, &a);
  Simulate(v, layout, options, &b);
  options.seed = 2;
  Simulate(v, layout, options, &c);
  ASSERT_EQ(a.samples.size(), 500u);
  for (size_t k = 0; k < a.samples.size(); ++k) ASSERT_EQ(a.samples[k], b.samples[k]);
  EXPECT_NE(a.samples[100], c.samples[100]);
}

TEST(Simulation, SinkReceivesEverySampleAtItsTime) {
  const Vehicle v = ReadVehicle("midsize_suv");
  SimulationOptions options;
  options.duration_s = 3;
  options.sample_rate_hz = 200;
  Collector sink;
  const SimulationSummary s = Simulate(v, CornerLayout(v), options, &sink);
  ASSERT_EQ(sink.samples.size(), 600u);
  EXPECT_EQ(s.samples, 600);
  EXPECT_DOUBLE_EQ(sink.times[0], 0.0);
  EXPECT_DOUBLE_EQ(sink.times[599], 599 / 200.0);
}

TEST(Simulation, NoiseHasTheRequestedSnr) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  SimulationOptions options;
  options.duration_s = 300;
  Collector clean, noisy;
  Simulate(v, layout, options, &clean);
  options.noise_snr_db = 30;
  const SimulationSummary s = Simulate(v, layout, options, &noisy);
  for (int i = 0; i < layout.size(); ++i) {
    SCOPED_TRACE(i);
    std::vector<Eigen::VectorXd> noise;
    for (size_t k = 0; k < clean.samples.size(); ++k) {
      noise.push_back(noisy.samples[k] - clean.samples[k]);
    }
    EXPECT_NEAR(Rms(clean.samples, i), s.signal_rms[i], 1e-9);
    EXPECT_NEAR(s.noise_rms[i] / s.signal_rms[i], std::pow(10.0, -1.5), 1e-12);
    EXPECT_NEAR(Rms(noise, i) / s.noise_rms[i], 1.0, 0.02);
  }
}

TEST(Simulation, BumpStartsFromRestAndExcitesFrontThenRear) {
  const Vehicle v = ReadVehicle("reference");
  SimulationOptions options;
  options.duration_s = 4;
  options.road = ParseRoad("bump", std::nullopt);
  Collector sink;
  const SimulationSummary s = Simulate(v, CornerLayout(v), options, &sink);
  const int bump = static_cast<int>(options.road.bump_time * options.sample_rate_hz);
  for (int k = 0; k < bump; ++k) ASSERT_EQ(sink.samples[k].norm(), 0.0) << k;
  EXPECT_GT(sink.samples[bump + 10].head(2).norm(), 0.5);
  // The rear wheels reach the bump (l1 + l2) / v = 1.27 s later.
  EXPECT_GT(s.ride.corners[Index(Corner::kRL)].peak_suspension_travel, 0.01);
  EXPECT_GT(s.ride.corners[Index(Corner::kFL)].peak_wheel_deflection, 0.001);
  EXPECT_LT(s.ride.corners[Index(Corner::kFL)].peak_wheel_deflection,
            kWheelDeflectionLimit);
}

TEST(Simulation, WeakerDampersWorsenRoadHolding) {
  const Vehicle v = ReadVehicle("reference");
  SimulationOptions options;
  options.duration_s = 300;
  const SimulationSummary healthy = Simulate(v, CornerLayout(v), options, nullptr);
  options.faults = {{Corner::kFL, Part::kDamper, 0.8}};
  const SimulationSummary faulty = Simulate(v, CornerLayout(v), options, nullptr);
  const int fl = Index(Corner::kFL);
  EXPECT_GT(faulty.ride.corners[fl].peak_wheel_deflection,
            1.2 * healthy.ride.corners[fl].peak_wheel_deflection);
}

TEST(Simulation, RefusesImpossibleOptions) {
  const Vehicle v = ReadVehicle("reference");
  SimulationOptions options;
  std::string error;
  options.sample_rate_hz = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("sample rate"), std::string::npos);
  options = SimulationOptions();
  options.duration_s = -1;
  EXPECT_THROW(Simulate(v, CornerLayout(v), options, nullptr), Error);
  options = SimulationOptions();
  options.noise_snr_db = std::nan("");
  EXPECT_FALSE(options.IsValid(&error));
  options = SimulationOptions();
  options.faults = {{Corner::kRR, Part::kSpring, 1.0}};
  EXPECT_FALSE(options.IsValid(&error));
}

TEST(Recording, CsvIsWrittenWholeOrNotAtAll) {
  const std::string path = ::testing::TempDir() + "/suspcal_recording_test.csv";
  std::remove(path.c_str());
  {
    CsvRecordingWriter writer(path, {"FL", "FR"}, {"a comment"});
    writer.Consume(0.0, Eigen::Vector2d(1.0, 2.0));
  }  // no Commit: an abandoned recording leaves nothing
  EXPECT_FALSE(std::ifstream(path).good());
  {
    CsvRecordingWriter writer(path, {"FL", "FR"}, {"a comment"});
    writer.Consume(0.0, Eigen::Vector2d(1.0, 2.0));
    writer.Consume(0.01, Eigen::Vector2d(-0.5, 0.25));
    writer.Commit();
  }
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)),
                   std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "# a comment\ntime,FL,FR\n0,1,2\n0.01,-0.5,0.25\n");
  std::remove(path.c_str());
}

TEST(Recording, UnwritablePathIsBadInput) {
  try {
    CsvRecordingWriter writer("/nonexistent/dir/rec.csv", {"FL"}, {});
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/rec.csv"), std::string::npos);
  }
}

}  // namespace
}  // namespace suspcal
