#include "suspcal/simulation/simulation.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <unsupported/Eigen/KroneckerProduct>

#include "simulation/internal/vehicle_spectrum.h"
#include "suspcal/error.h"
#include "suspcal/recording/recording.h"
#include "suspcal/recording/spectrum.h"
#include "suspcal/simulation/simulated_record.h"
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

// The stationary RMS of each sensor on a white road: A P + P A' + B W B' = 0 with
// W = S/2 I, the two-sided intensity of a white road velocity of one-sided PSD S; the
// readings' variance is C P C'.
Eigen::VectorXd StationaryRms(const Vehicle& v, const SensorLayout& layout,
                              const RoadOptions& road) {
  const StateSpaceModel m = BuildStateSpace(v, layout, RoadCutoff(road));
  const int n = StateSpaceModel::kNumStates;
  const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd lyapunov =
      Eigen::kroneckerProduct(identity, m.a) + Eigen::kroneckerProduct(m.a, identity);
  const Eigen::MatrixXd q = 0.5 * road.white_velocity_psd * m.b * m.b.transpose();
  const Eigen::VectorXd p_vec =
      lyapunov.fullPivLu().solve(-Eigen::Map<const Eigen::VectorXd>(q.data(), n * n));
  const Eigen::MatrixXd p = Eigen::Map<const Eigen::MatrixXd>(p_vec.data(), n, n);
  return (m.c * p * m.c.transpose()).diagonal().cwiseSqrt();
}

TEST(Simulation, AccelerationRmsMatchesTheStationaryCovariance) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  SimulationOptions options;
  options.duration_s = 1200;
  const Eigen::VectorXd expected = StationaryRms(v, layout, options.road);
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

// The nonlinear integrator with a curve that is linear after all (every damper at 0.8
// of its coefficient in bound and rebound) against the exact sampling of the linear car
// with those dampers: the Runge-Kutta sub-steps of 1 ms agree to 1e-4 of the signal.
TEST(Simulation, TheNonlinearIntegratorAgreesWithTheExactLinearCar) {
  const Vehicle v = ReadVehicle("reference_sedan");
  SimulationOptions o;
  o.duration_s = 20;
  o.seed = 3;
  o.nonlinearity.rebound_factor = o.nonlinearity.bound_factor = 0.8;
  Collector integrated;
  const SimulationSummary rk = Simulate(v, CornerLayout(v), o, &integrated);
  Vehicle softer = v;
  for (CornerParameters& c : softer.corners) c.damper_coefficient *= 0.8;
  SimulationOptions linear = o;
  linear.nonlinearity = SuspensionNonlinearity();
  Collector exact;
  Simulate(softer, CornerLayout(v), linear, &exact);
  double largest = 0;
  for (size_t k = 0; k < exact.samples.size(); ++k)
    largest = std::max(largest, (integrated.samples[k] - exact.samples[k]).cwiseAbs().maxCoeff());
  EXPECT_LT(largest, 1e-4 * Rms(exact.samples, 0));
  // The equivalent linear values of a linear curve are its own.
  for (Corner c : kAllCorners) {
    EXPECT_NEAR(rk.equivalent_damper_coefficient[Index(c)],
                softer.corner(c).damper_coefficient, 1e-9 * v.corner(c).damper_coefficient);
    EXPECT_NEAR(rk.equivalent_spring_stiffness[Index(c)], v.corner(c).spring_stiffness,
                1e-9 * v.corner(c).spring_stiffness);
  }
}

// Eq. 10.2 of docs/model.md on curves whose equivalents are known: an asymmetric damper whose bound and
// rebound slopes average to c dissipates about what c does (a little less: the softer
// bound sees the larger velocities);
// a digressive one less, and the less the rougher the road; a progressive spring is
// stiffer; a bump stop that never engages changes nothing.
TEST(Simulation, TheEquivalentLinearValuesFollowTheForceCurves) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const auto equivalent = [&](const SuspensionNonlinearity& n, double road_scale) {
    SimulationOptions o;
    o.duration_s = 120;
    o.seed = 5;
    o.road.white_velocity_psd *= road_scale;
    o.nonlinearity = n;
    return Simulate(v, CornerLayout(v), o, nullptr);
  };
  SuspensionNonlinearity asymmetric;
  asymmetric.bound_factor = 0.6;
  asymmetric.rebound_factor = 1.4;
  SuspensionNonlinearity digressive;
  digressive.knee_velocity_m_s = 0.1;
  digressive.knee_slope = 0.4;
  SuspensionNonlinearity progressive;
  progressive.progression = 0.5;
  SuspensionNonlinearity unreached;
  unreached.bump_clearance_m = 0.9;
  unreached.bump_stop_factor = 10;
  const SimulationSummary a = equivalent(asymmetric, 1);
  const SimulationSummary d = equivalent(digressive, 1);
  const SimulationSummary rough = equivalent(digressive, 4);
  const SimulationSummary p = equivalent(progressive, 1);
  const SimulationSummary u = equivalent(unreached, 1);
  for (Corner c : kAllCorners) {
    const int i = Index(c);
    const double c0 = v.corner(c).damper_coefficient;
    const double k0 = v.corner(c).spring_stiffness;
    EXPECT_NEAR(a.equivalent_damper_coefficient[i] / c0, 0.97, 0.03);
    EXPECT_LT(d.equivalent_damper_coefficient[i], 0.95 * c0);
    EXPECT_GT(d.equivalent_damper_coefficient[i], 0.4 * c0);
    EXPECT_LT(rough.equivalent_damper_coefficient[i], 0.95 * d.equivalent_damper_coefficient[i]);
    EXPECT_GT(p.equivalent_spring_stiffness[i], 1.02 * k0);
    EXPECT_NEAR(u.equivalent_spring_stiffness[i], k0, 1e-9 * k0);
    EXPECT_NEAR(u.equivalent_damper_coefficient[i], c0, 1e-9 * c0);
  }
}

// The body's twist mode adds to every sensor the same motion times the sensor's twist
// weight x y (docs/model.md §10), and leaves the rigid car as it was.
TEST(Simulation, TheBodyFlexModeIsSeenInTheTwistShape) {
  const Vehicle v = ReadVehicle("reference_sedan");
  SimulationOptions o;
  o.duration_s = 20;
  o.seed = 2;
  Collector rigid, flexible;
  Simulate(v, CornerLayout(v), o, &rigid);
  o.flex.frequency_hz = 30;
  Simulate(v, CornerLayout(v), o, &flexible);
  const double lf = v.cg_to_front_axle, lr = v.cg_to_rear_axle;
  double largest = 0, fl = 0;
  for (size_t k = 0; k < rigid.samples.size(); ++k) {
    const Eigen::VectorXd d = flexible.samples[k] - rigid.samples[k];  // FL FR RL RR
    largest = std::max(largest, std::abs(d(0)));
    fl += d(0) * d(0);
    EXPECT_NEAR(d(1), -d(0), 1e-9 + 1e-9 * std::abs(d(0)));
    EXPECT_NEAR(d(2), -lr / lf * d(0), 1e-9 + 1e-6 * std::abs(d(0)));
    EXPECT_NEAR(d(3), lr / lf * d(0), 1e-9 + 1e-6 * std::abs(d(0)));
  }
  EXPECT_GT(std::sqrt(fl / rigid.samples.size()), 1e-3 * Rms(rigid.samples, 0));
  EXPECT_GT(largest, 0);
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


// A body IMU's three channels: the simulated RMS is the state space's stationary one,
// and the frequency model's variance (the spectral fit's) is the same.
TEST(Simulation, AnImusRatesAndAccelerationHaveTheirModelsVariance) {
  const Vehicle v = ReadVehicle("reference");
  SensorLayout layout;
  layout.sensors = {Sensor("az", BodyPoint{0.6, -0.3}),
                    Sensor("pitch", SensorKind::kPitchRate),
                    Sensor("roll", SensorKind::kRollRate)};
  SimulationOptions options;
  options.duration_s = 1200;
  const Eigen::VectorXd expected = StationaryRms(v, layout, options.road);
  const Eigen::VectorXd spectral =
      internal::SignalVariance(v, layout, options.road, 0.5 * options.sample_rate_hz)
          .cwiseSqrt();
  const SimulationSummary s = Simulate(v, layout, options, nullptr);
  for (int i = 0; i < layout.size(); ++i) {
    SCOPED_TRACE(layout.sensors[i].name);
    EXPECT_NEAR(s.signal_rms[i] / expected(i), 1.0, 0.05);
    // Up to the variance above 50 Hz, which the accelerometer has and the gyros lack.
    EXPECT_NEAR(spectral(i) / expected(i), 1.0, i == 0 ? 0.05 : 0.01);
  }
}


// The logger's anti-alias filter (docs/model.md eq. 3.4), on the same run with and
// without it: the body's spectrum passes within 0.01 dB up to 0.15 fs, and above 0.45 fs
// less than a third of it is left. A wheel accelerometer
// switches it on.
TEST(Simulation, TheAntiAliasFilterIsFlatInTheBandAndStopsAbove) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  SimulationOptions options;
  options.duration_s = 120;
  const auto spectrum = [&](bool anti_alias) {
    options.anti_alias = anti_alias;
    CrossSpectrumEstimator estimator(layout.size(), options.sample_rate_hz, 1024, 0.5, 50);
    estimator.Consume(SimulatedRecord(v, layout, options));
    return estimator.Result();
  };
  const CrossSpectrum sampled = spectrum(false), filtered = spectrum(true);
  // The power in 5 Hz bands (the filter's group delay moves each segment's samples a
  // little, which a single bin shows).
  const auto band_ratio = [&](double low, double high, int c) {
    double with = 0, without = 0;
    for (size_t k = 0; k < sampled.frequencies.size(); ++k) {
      if (sampled.frequencies[k] < low || sampled.frequencies[k] >= high) continue;
      with += filtered.matrices[k](c, c).real();
      without += sampled.matrices[k](c, c).real();
    }
    return with / without;
  };
  for (int c = 0; c < layout.size(); ++c) {
    for (double low = 0.5; low < 15; low += 5)
      EXPECT_NEAR(band_ratio(low, low + 5, c), 1.0, 2.5e-3) << low << " Hz, channel " << c;
    // Towards 20 Hz the record sampled at instants has the power folded from 80 Hz on
    // (eq. 11.10 of docs/spectral_fit.md), which the filtered one lacks.
    EXPECT_NEAR(band_ratio(15.5, 20.5, c), 1.0, 0.01);
    EXPECT_LT(band_ratio(45, 50, c), 0.33);
  }
  // A wheel's reading has the tyre's share of the road's velocity: the filter is on.
  options.anti_alias = false;
  const SensorLayout wheels = CornerAndWheelLayout(v);
  const Eigen::MatrixXd y = SimulatedRecord(v, wheels, options);
  options.anti_alias = true;
  EXPECT_TRUE(y.isApprox(SimulatedRecord(v, wheels, options)));
}

// The logger picks its stamps from a 1 kHz run: integer ms, never further from their
// nominal time than the jitter (and the 0.5 ms of rounding), the gaps where they were
// put; the accelerometer in mg with gravity, the gyro untouched.
TEST(Logger, StampsJitterGapsAndUnitsAreTheLoggers) {
  LoggerEffects logger;
  logger.clock_jitter_s = 0.0009;
  logger.gaps = 2;
  logger.gap_s = 0.053;
  logger.units = "mg";
  logger.time_unit = TimeUnit::kMilliseconds;
  logger.gravity = true;
  ASSERT_TRUE(logger.IsValid(100, 60, nullptr));
  ASSERT_DOUBLE_EQ(LoggerGridRate(logger, 100), 1000);
  Collector out;
  LoggerSink sink(logger, 100, 60, 7, {true, false}, RoadOptions(), &out);
  for (int k = 0; k < 60000; ++k) {
    sink.Consume(k * 1e-3, Eigen::Vector2d(1.0, 0.02));
  }
  int gaps = 0;
  for (size_t i = 0; i < out.times.size(); ++i) {
    EXPECT_EQ(out.times[i], std::round(out.times[i]));
    EXPECT_NEAR(out.samples[i](0), 1000 + 1.0 / 9.80665e-3, 1e-9);
    EXPECT_EQ(out.samples[i](1), 0.02);
    if (i == 0) continue;
    const double step = out.times[i] - out.times[i - 1];
    EXPECT_GT(step, 0);
    EXPECT_LE(step, 10 + 2 * 0.9 + 1 + 60);  // a gap of 53 ms drops 6 samples at most
    if (step > 25) {
      ++gaps;
      continue;
    }
    // Two stamps' jitter and their rounding.
    EXPECT_LE(std::abs(step - 10), 2 * 0.9 + 1) << "at " << out.times[i] << " ms";
  }
  EXPECT_EQ(gaps, 2);
  EXPECT_NEAR(static_cast<double>(out.times.size()), 6000 - 2 * 6, 2);
  std::string error;
  logger.clock_jitter_s = 0.006;
  EXPECT_FALSE(logger.IsValid(100, 60, &error));
  EXPECT_NE(error.find("--clock-jitter"), std::string::npos) << error;
}

}  // namespace
}  // namespace suspcal
