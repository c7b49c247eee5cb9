#include "suspcal/calibration/information_bound.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <functional>
#include <unsupported/Eigen/KroneckerProduct>
#include <vector>

#include "simulation/internal/vehicle_spectrum.h"
#include "simulation/internal/whittle.h"
#include "suspcal/error.h"
#include "suspcal/simulation/simulation.h"
#include "suspcal/vehicle/model.h"
#include "suspcal/vehicle/vehicle_io.h"
#include "test_util.h"

namespace suspcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

// An Ornstein-Uhlenbeck process x' = -a x + w has S(f) = q / ((2 pi f)² + a²); observed
// over T its information about a is T / (2a).
TEST(WhittleInformation, MatchesTheOrnsteinUhlenbeckProcess) {
  const double a = 2.0;
  const internal::SpectralModel model = [a](double f, Eigen::MatrixXcd* s,
                                            std::vector<Eigen::MatrixXcd>* d) {
    const double w2 = std::pow(2 * kPi * f, 2);
    *s = Eigen::MatrixXcd::Constant(1, 1, 1.0 / (w2 + a * a));
    (*d)[0] = Eigen::MatrixXcd::Constant(1, 1, -2 * a / std::pow(w2 + a * a, 2));
  };
  const double duration = 100;
  const Eigen::MatrixXd f =
      internal::WhittleInformation(model, 1, duration, 0.0, 500.0, 200000);
  EXPECT_NEAR(f(0, 0) / (duration / (2 * a)), 1.0, 1e-3);
}

// Over all frequencies the spectrum's variance is the stationary covariance C P C'.
TEST(VehicleSpectrum, VarianceMatchesTheLyapunovSolution) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  const RoadOptions road;
  const StateSpaceModel m = BuildStateSpace(v, layout, RoadCutoff(road));
  const int n = StateSpaceModel::kNumStates;
  const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd lyapunov =
      Eigen::kroneckerProduct(identity, m.a) + Eigen::kroneckerProduct(m.a, identity);
  const Eigen::MatrixXd q = 0.5 * road.white_velocity_psd * m.b * m.b.transpose();
  const Eigen::VectorXd p_vec =
      lyapunov.fullPivLu().solve(-Eigen::Map<const Eigen::VectorXd>(q.data(), n * n));
  const Eigen::MatrixXd p = Eigen::Map<const Eigen::MatrixXd>(p_vec.data(), n, n);
  const Eigen::VectorXd expected = (m.c * p * m.c.transpose()).diagonal();
  const Eigen::VectorXd variance = internal::SignalVariance(v, layout, road, 2000.0);
  for (int i = 0; i < layout.size(); ++i) {
    EXPECT_NEAR(variance(i) / expected(i), 1.0, 0.01) << layout.sensors[i].name;
  }
}

class Keep : public SampleSink {
 public:
  explicit Keep(int channels) : channels_(channels) {}
  void Consume(double, const Eigen::Ref<const Eigen::VectorXd>& a) override {
    for (int c = 0; c < channels_; ++c) samples[c].push_back(a(c));
  }
  int channels_;
  std::vector<std::vector<double>> samples = std::vector<std::vector<double>>(4);
};

// At speed the rear wheels repeat the front input: the model spectrum matches the
// Welch spectrum of a simulated record, body and hop bands.
TEST(VehicleSpectrum, MatchesASimulatedRecordAtSpeed) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  SimulationOptions options;
  options.duration_s = 1200;
  options.road = ParseRoad("iso8608:C", 15.0);
  Keep keep(layout.size());
  Simulate(v, layout, options, &keep);
  const internal::InputModel inputs;
  const Eigen::VectorXd input = Eigen::VectorXd::Constant(
      internal::RoadInputs(options.road, inputs), internal::InputDensity(options.road));
  const internal::VehicleSpectrum spectrum = internal::MakeVehicleSpectrum(
      v, layout, options.road, input, Eigen::VectorXd::Zero(layout.size()), inputs);
  std::vector<Eigen::MatrixXcd> derivatives(spectrum.parameters);
  const int segment = 1024;
  for (int c : {0, 2}) {
    const std::vector<double> psd =
        testing::WelchPsd(keep.samples[c], options.sample_rate_hz, segment);
    for (double f : {1.0, 1.5, 10.0}) {
      SCOPED_TRACE(::testing::Message()
                   << layout.sensors[c].name << " at " << f << " Hz");
      double model = 0;
      const int bins = 16;
      for (int k = 0; k < bins; ++k) {  // the band mean the Welch bins cover
        Eigen::MatrixXcd s;
        spectrum.model(f - 0.4 + 0.8 * (k + 0.5) / bins, &s, &derivatives);
        model += 2 * s(c, c).real() / bins;  // one-sided
      }
      const double measured =
          testing::BandMean(psd, options.sample_rate_hz, segment, f - 0.4, f + 0.4);
      EXPECT_NEAR(measured / model, 1.0, 0.1);
    }
  }
}

// The damper derivative is the difference of two neighbouring vehicles' spectra.
TEST(VehicleSpectrum, CornerDerivativeMatchesAFiniteDifference) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(v);
  const RoadOptions road = ParseRoad("iso8608:C", 15.0);
  const Eigen::VectorXd noise = Eigen::VectorXd::Constant(layout.size(), 1e-6);
  const Eigen::VectorXd input(Eigen::Vector4d(1e-3, 2e-3, 1e-5, 3e-5));
  internal::InputModel inputs;
  inputs.independent_rear = true;
  inputs.unknown_correlation = true;
  const internal::VehicleSpectrum at =
      internal::MakeVehicleSpectrum(v, layout, road, input, noise, inputs, true);
  ASSERT_EQ(at.parameters, 8 + 7 + 4 + 6 + 4);
  const double h = 1e-4;
  // The RL damper (parameter 5), the pitch inertia (9) and the RR unsprung mass (14).
  const std::vector<std::pair<int, std::function<double&(Vehicle&)>>> cases = {
      {kNumCorners + Index(Corner::kRL),
       [](Vehicle& x) -> double& { return x.corner(Corner::kRL).damper_coefficient; }},
      {2 * kNumCorners + 1, [](Vehicle& x) -> double& { return x.pitch_inertia; }},
      {2 * kNumCorners + 6,
       [](Vehicle& x) -> double& { return x.corner(Corner::kRR).unsprung_mass; }}};
  for (const auto& [parameter, value] : cases) {
    Vehicle plus = v;
    Vehicle minus = v;
    value(plus) *= std::exp(h);
    value(minus) *= std::exp(-h);
    const auto up =
        internal::MakeVehicleSpectrum(plus, layout, road, input, noise, inputs, true);
    const auto down =
        internal::MakeVehicleSpectrum(minus, layout, road, input, noise, inputs, true);
    std::vector<Eigen::MatrixXcd> d(at.parameters);
    Eigen::MatrixXcd s, s_up, s_down;
    for (double f : {0.9, 1.4, 11.0}) {
      at.model(f, &s, &d);
      up.model(f, &s_up, nullptr);
      down.model(f, &s_down, nullptr);
      const Eigen::MatrixXcd numeric = (s_up - s_down) / (2 * h);
      EXPECT_LT((d[parameter] - numeric).norm(), 1e-5 * numeric.norm())
          << "parameter " << parameter << " at " << f << " Hz";
    }
  }
}

TEST(InformationBound, IsSymmetricAndGrowsWithNoiseAndNuisance) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(v);
  const RoadOptions road;
  InformationBoundOptions options;
  options.frequency_points = 1000;
  const InformationBound bound = ComputeInformationBound(v, layout, road, options);
  EXPECT_EQ(bound.nuisance_parameters, 8);
  for (int c = 0; c < kNumCorners; ++c) {
    EXPECT_GT(bound.damper_std[c], 0);
    EXPECT_LT(bound.damper_std[c], 1);
  }
  EXPECT_NEAR(bound.damper_std[0] / bound.damper_std[1], 1.0, 1e-6);
  EXPECT_NEAR(bound.spring_std[2] / bound.spring_std[3], 1.0, 1e-6);
  InformationBoundOptions noisy = options;
  noisy.noise_snr_db = 10;
  InformationBoundOptions unknown = options;
  unknown.unknown_input_correlation = true;
  const InformationBound noisier = ComputeInformationBound(v, layout, road, noisy);
  const InformationBound wider = ComputeInformationBound(v, layout, road, unknown);
  EXPECT_EQ(wider.nuisance_parameters, 14);
  for (int c = 0; c < kNumCorners; ++c) {
    EXPECT_GT(noisier.damper_std[c], bound.damper_std[c]);
    EXPECT_GE(wider.damper_std[c], bound.damper_std[c] * (1 - 1e-9));
  }
  InformationBoundOptions longer = options;
  longer.duration_s = 4 * options.duration_s;
  EXPECT_NEAR(ComputeInformationBound(v, layout, road, longer).damper_std[0],
              bound.damper_std[0] / 2, 1e-9);
}

TEST(InformationBound, RefusesABumpAndABandBeyondNyquist) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(v);
  InformationBoundOptions options;
  EXPECT_THROW(
      ComputeInformationBound(v, layout, ParseRoad("bump", std::nullopt), options),
      Error);
  options.band_high_hz = 60;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("band"), std::string::npos);
  try {
    ComputeInformationBound(v, layout, RoadOptions(), options);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
  }
}

}  // namespace
}  // namespace suspcal
