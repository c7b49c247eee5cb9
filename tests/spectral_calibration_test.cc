#include "suspcal/calibration/spectral_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <random>

#include "calibration/internal/spectral_residual.h"
#include "suspcal/calibration/information_bound.h"
#include "suspcal/error.h"
#include "suspcal/recording/spectrum.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

CrossSpectrum SpectrumOf(const Eigen::MatrixXd& y, double fs,
                         const SpectralCalibrationOptions& options = {}) {
  return RecordSpectrum(y, fs, options);
}

Eigen::MatrixXd Record(const Vehicle& v, const std::vector<Fault>& faults,
                       const std::string& road, double duration, std::uint64_t seed) {
  SimulationOptions o;
  o.duration_s = duration;
  o.noise_snr_db = 30;
  o.seed = seed;
  o.faults = faults;
  o.road = ParseRoad(road, road == "white" ? 0.0 : 15.0);
  return SimulatedRecord(v, CornerLayout(v), o);
}

TEST(CrossSpectrum, WhiteNoiseHasItsDensityAndStreamingChangesNothing) {
  std::mt19937_64 random(3);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd y(2, 40000);
  for (Eigen::Index i = 0; i < y.cols(); ++i) {
    y(0, i) = 2 * normal(random);
    y(1, i) = 0.5 * y(0, i) + normal(random);
  }
  const double fs = 100;
  CrossSpectrumEstimator whole(2, fs, 512, 1, 40);
  whole.Consume(y);
  CrossSpectrumEstimator chunks(2, fs, 512, 1, 40);
  for (Eigen::Index start = 0; start < y.cols(); start += 777) {
    chunks.Consume(y.middleCols(start, std::min<Eigen::Index>(777, y.cols() - start)));
  }
  const CrossSpectrum a = whole.Result(), b = chunks.Result();
  ASSERT_EQ(a.segments, b.segments);
  EXPECT_EQ(a.segments, 2 * 40000 / 512 - 1);
  double auto0 = 0, cross = 0;
  for (size_t k = 0; k < a.matrices.size(); ++k) {
    EXPECT_LT((a.matrices[k] - b.matrices[k]).norm(), 1e-12 * a.matrices[k].norm());
    auto0 += a.matrices[k](0, 0).real() / a.matrices.size();
    cross += a.matrices[k](1, 0).real() / a.matrices.size();
  }
  // Two-sided densities: variance / fs.
  EXPECT_NEAR(auto0 / (4 / fs), 1.0, 0.03);
  EXPECT_NEAR(cross / (2 / fs), 1.0, 0.05);
  // An odd segment overlaps by (segment + 1) / 2 samples; streaming changes nothing.
  CrossSpectrumEstimator odd_whole(2, fs, 511, 1, 40), odd_chunks(2, fs, 511, 1, 40);
  odd_whole.Consume(y);
  for (Eigen::Index start = 0; start < y.cols(); start += 300) {
    odd_chunks.Consume(
        y.middleCols(start, std::min<Eigen::Index>(300, y.cols() - start)));
  }
  const CrossSpectrum c = odd_whole.Result(), d = odd_chunks.Result();
  ASSERT_EQ(c.segments, d.segments);
  EXPECT_EQ(c.segments, (40000 - 511) / 255 + 1);  // hops of 255 samples
  for (size_t k = 0; k < c.matrices.size(); ++k) {
    EXPECT_LT((c.matrices[k] - d.matrices[k]).norm(), 1e-12 * c.matrices[k].norm());
  }
  double sum = 0;
  for (double k : a.kernel) sum += k;
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_NEAR(a.kernel.front(), a.kernel.back(), 1e-15);
}

// The cross kernels summed (white noise) against the windows' products in time:
// Σ_n w_{n + lag D} w_n e^{2πi bins n / L} / Σ w², for even and odd segments.
TEST(CrossSpectrum, CrossKernelsMatchTheWindowsInTime) {
  constexpr double kPi = 3.14159265358979323846;
  for (int segment : {64, 63}) {
    std::vector<double> w(segment);
    double power = 0;
    for (int n = 0; n < segment; ++n) {
      w[n] = 0.5 - 0.5 * std::cos(2 * kPi * n / segment);
      power += w[n] * w[n];
    }
    const int hop = segment / 2;
    const CrossKernels kernels = HannCrossKernels(segment);
    for (int lag : {0, 1}) {
      for (int bins = -kCrossKernelBins; bins <= kCrossKernelBins; ++bins) {
        std::complex<double> time = 0;
        for (int n = 0; n + lag * hop < segment; ++n) {
          time += w[n + lag * hop] * w[n] * std::polar(1.0, 2 * kPi * bins * n / segment);
        }
        time /= power;
        std::complex<double> sum = 0;
        for (const auto& q : kernels[lag][bins + kCrossKernelBins]) sum += q;
        EXPECT_LT(std::abs(sum - time), 1e-4)
            << "segment " << segment << " lag " << lag << " bins " << bins;
      }
    }
  }
  const std::vector<std::complex<double>> same =
      HannCrossKernels(512)[0][kCrossKernelBins];
  const std::vector<double> kernel =
      CrossSpectrumEstimator(1, 100, 512, 1, 40).Result().kernel;
  ASSERT_EQ(same.size(), kernel.size());
  for (size_t i = 0; i < kernel.size(); ++i)
    EXPECT_NEAR(same[i].real(), kernel[i], 1e-15);
}

// The residual's Jacobian at theta against central differences of its residuals.
void ExpectJacobianMatchesCentralDifferences(internal::SpectralResidual* residual,
                                             const std::vector<double>& theta) {
  ASSERT_TRUE(residual->Reweight(theta.data()));
  const int nr = residual->num_residuals(), np = residual->num_parameters();
  std::vector<double> r(nr), jacobian(nr * np), plus(nr), minus(nr);
  const double* at[] = {theta.data()};
  double* jac[] = {jacobian.data()};
  ASSERT_TRUE(residual->Evaluate(at, r.data(), jac));
  const double h = 1e-5;
  for (int j = 0; j < np; ++j) {
    std::vector<double> t = theta;
    const double* shifted[] = {t.data()};
    t[j] = theta[j] + h;
    ASSERT_TRUE(residual->Evaluate(shifted, plus.data(), nullptr));
    t[j] = theta[j] - h;
    ASSERT_TRUE(residual->Evaluate(shifted, minus.data(), nullptr));
    double scale = 1e-12, error = 0;
    for (int i = 0; i < nr; ++i) {
      const double numeric = (plus[i] - minus[i]) / (2 * h);
      scale = std::max(scale, std::abs(numeric));
      error = std::max(error, std::abs(numeric - jacobian[i * np + j]));
    }
    EXPECT_LT(error / scale, 1e-5) << "parameter " << j;
  }
}

TEST(SpectralResidual, JacobianMatchesFiniteDifferences) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(v);
  const RoadOptions road = ParseRoad("iso8608:C", 15.0);
  SpectralCalibrationOptions options;
  options.band_low_hz = 0.8;
  options.band_high_hz = 2.0;
  // With the delay free and its spread: their derivatives are the spectrum's last.
  internal::SpectralModelOptions model;
  model.free_delay = true;
  model.delay_spread = true;
  internal::SpectralResidual residual(
      v, layout, road, SpectrumOf(Record(v, {}, "iso8608:C", 120, 1), 100, options), model);
  ASSERT_EQ(residual.delay_index(), residual.num_parameters() - 2);
  ASSERT_EQ(residual.spread_index(), residual.num_parameters() - 1);
  std::vector<double> theta = residual.NominalStart();
  theta[residual.delay_index()] += 0.01;
  theta[residual.spread_index()] = 3;
  theta[1] = 0.1;
  theta[6] = -0.2;
  theta[10] += 0.5;
  ExpectJacobianMatchesCentralDifferences(&residual, theta);
}

// The tyres' derivatives, with wheel accelerometers, the masses free beside them.
TEST(SpectralResidual, JacobianWithWheelSensorsAndFreeTyres) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerAndWheelLayout(v);
  SpectralCalibrationOptions options;
  options.band_low_hz = 8;
  options.band_high_hz = 12;
  SimulationOptions simulation;
  simulation.duration_s = 120;
  simulation.noise_snr_db = 30;
  internal::SpectralModelOptions model;
  model.tyres = true;
  model.masses = true;
  model.aliasing = false;
  internal::SpectralResidual residual(
      v, layout, RoadOptions(),
      SpectrumOf(SimulatedRecord(v, layout, simulation), 100, options), model);
  ASSERT_EQ(residual.vehicle_parameters()[8].kind, ParameterKind::kTyreStiffness);
  ASSERT_EQ(residual.vehicle_parameters()[9].corner, Corner::kRL);
  std::vector<double> theta = residual.NominalStart();
  theta[2] = 0.1;
  theta[5] = -0.2;
  theta[8] = 0.15;   // front tyres
  theta[9] = -0.1;   // rear tyres
  theta[14] = 0.05;  // an unsprung mass
  ExpectJacobianMatchesCentralDifferences(&residual, theta);
}

// From the nominal values the fit finds a worn damper, and its sigmas are those of the
// Cramér-Rao bound.
TEST(SpectralCalibration, FindsAWornDamperAtTheBound) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(v);
  const std::vector<Fault> faults = {ParseFault("FR:damper:0.5")};
  const Vehicle truth = ApplyFaults(v, faults);
  const CalibrationSummary s = CalibrateFromSpectrum(
      v, layout, SpectrumOf(Record(v, faults, "white", 600, 7), 100), RoadOptions(), v,
      SpectralCalibrationOptions());
  EXPECT_EQ(s.method, "spectral");
  EXPECT_LT(s.covariance_scale, 1.2);
  const InformationBound bound =
      ComputeInformationBound(truth, layout, RoadOptions(), InformationBoundOptions());
  for (Corner c : kAllCorners) {
    SCOPED_TRACE(CornerName(c));
    const ParameterEstimate* k = s.Find(ParameterName(c, Part::kSpring));
    const ParameterEstimate* d = s.Find(ParameterName(c, Part::kDamper));
    EXPECT_NEAR(std::log(k->value / truth.corner(c).spring_stiffness), 0, 0.08);
    EXPECT_NEAR(std::log(d->value / truth.corner(c).damper_coefficient), 0, 0.08);
    EXPECT_NEAR(k->log_std / bound.spring_std[Index(c)], 1.0, 0.3);
    EXPECT_NEAR(d->log_std / bound.damper_std[Index(c)], 1.0, 0.3);
  }
  EXPECT_NEAR(
      s.Find("FR.damper_coefficient")->value / v.corner(Corner::kFR).damper_coefficient,
      0.5, 0.04);
}

// Accelerometers on the wheel hubs as well as on the body: the record is anti-aliased
// (the simulator filters it), the fit does not fold, the tyres are free and determined,
// and every corner comes out far inside the body sensors' bound.
TEST(SpectralCalibration, WheelSensorsDetermineEachCornerAndTheTyres) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerAndWheelLayout(v);
  const std::vector<Fault> faults = {ParseFault("RL:damper:0.25")};
  const Vehicle truth = ApplyFaults(v, faults);
  SimulationOptions simulation;
  simulation.duration_s = 300;
  simulation.noise_snr_db = 30;
  simulation.seed = 4;
  simulation.faults = faults;
  SpectralCalibrationOptions options;
  options.free_tyres = true;
  const CalibrationSummary s = CalibrateFromSpectrum(
      v, layout, SpectrumOf(SimulatedRecord(v, layout, simulation), 100, options),
      RoadOptions(), v, options);
  EXPECT_LT(s.covariance_scale, 1.2);
  EXPECT_TRUE(s.adequacy.adequate());
  const InformationBound body = ComputeInformationBound(truth, CornerLayout(v),
                                                        RoadOptions(), InformationBoundOptions());
  for (Corner c : kAllCorners) {
    SCOPED_TRACE(CornerName(c));
    const ParameterEstimate* k = s.Find(ParameterName(c, Part::kSpring));
    const ParameterEstimate* d = s.Find(ParameterName(c, Part::kDamper));
    EXPECT_NEAR(std::log(k->value / truth.corner(c).spring_stiffness), 0, 4 * k->log_std);
    EXPECT_NEAR(std::log(d->value / truth.corner(c).damper_coefficient), 0, 4 * d->log_std);
    EXPECT_LT(k->log_std, body.spring_std[Index(c)] / 3);
    EXPECT_LT(d->log_std, body.damper_std[Index(c)] / 3);
  }
  for (const char* axle : {"front.tyre_stiffness", "rear.tyre_stiffness"}) {
    SCOPED_TRACE(axle);
    const ParameterEstimate* t = s.Find(axle);
    ASSERT_NE(t, nullptr);
    EXPECT_TRUE(t->determined);
    EXPECT_LT(t->log_std, 0.02);
    EXPECT_NEAR(std::log(t->value / v.corner(Corner::kFL).tyre_stiffness), 0,
                4 * t->log_std);
  }
}

// At speed the rear wheels repeat the front tracks: the fit models the delay.
TEST(SpectralCalibration, ModelsTheWheelbaseDelayAtSpeed) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const std::vector<Fault> faults = {ParseFault("RL:spring:0.2")};
  const Vehicle truth = ApplyFaults(v, faults);
  const CalibrationSummary s = CalibrateFromSpectrum(
      v, CornerLayout(v), SpectrumOf(Record(v, faults, "iso8608:C", 300, 2), 100),
      ParseRoad("iso8608:C", 15.0), v, SpectralCalibrationOptions());
  EXPECT_LT(s.covariance_scale, 1.5);
  // Without the rear wheels' own inputs (the simulated rear tyres follow the front ones
  // exactly) the same values.
  SpectralCalibrationOptions tracks_only;
  tracks_only.rear_inputs = false;
  const CalibrationSummary t = CalibrateFromSpectrum(
      v, CornerLayout(v), SpectrumOf(Record(v, faults, "iso8608:C", 300, 2), 100),
      ParseRoad("iso8608:C", 15.0), v, tracks_only);
  for (Corner c : kAllCorners) {
    SCOPED_TRACE(CornerName(c));
    EXPECT_NEAR(
        s.Find(ParameterName(c, Part::kSpring))->value / truth.corner(c).spring_stiffness,
        1.0, 0.02);
    EXPECT_NEAR(s.Find(ParameterName(c, Part::kDamper))->value /
                    truth.corner(c).damper_coefficient,
                1.0, 0.02);
    EXPECT_NEAR(t.Find(ParameterName(c, Part::kDamper))->value /
                    s.Find(ParameterName(c, Part::kDamper))->value,
                1.0, 0.01);
  }
}

// At speed the information sits in the two channel combinations the road does not
// drive, which the window's blur fills (eq. 11.3): there Whittle's information alone
// overstates sigma, and the sandwich of eq. 11.9 gives the scatter over records. The
// masses are known here: freed, they take part of that information, and the
// overstatement is smaller (1.3 times at most).
TEST(SpectralCalibration, SigmaAtSpeedIsTheScatterOverRecords) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const RoadOptions road = ParseRoad("iso8608:C", 15.0);
  SpectralCalibrationOptions sandwich;
  sandwich.band_high_hz = 6;
  sandwich.segment_s = 10.24;
  sandwich.masses = MassFit::kKnown;
  SpectralCalibrationOptions information = sandwich;
  information.covariance = SpectralCovariance::kInformation;
  constexpr int kRecords = 40;
  // Per spring and damper (FL..RR springs, then dampers): ln errors and sigmas.
  std::vector<std::vector<double>> errors(8), sigmas(8), information_sigmas(8);
  for (int seed = 1; seed <= kRecords; ++seed) {
    const CrossSpectrum spectrum =
        SpectrumOf(Record(v, {}, "iso8608:C", 300, 100 + seed), 100, sandwich);
    const CalibrationSummary s =
        CalibrateFromSpectrum(v, CornerLayout(v), spectrum, road, v, sandwich);
    const CalibrationSummary t =
        CalibrateFromSpectrum(v, CornerLayout(v), spectrum, road, v, information);
    for (int p = 0; p < 8; ++p) {
      errors[p].push_back(std::log(s.parameters[p].value / s.parameters[p].nominal));
      sigmas[p].push_back(s.parameters[p].log_std);
      information_sigmas[p].push_back(t.parameters[p].log_std);
      EXPECT_NEAR(t.parameters[p].value / s.parameters[p].value, 1.0, 1e-12);
    }
  }
  const auto mean = [](const std::vector<double>& x) {
    double sum = 0;
    for (double e : x) sum += e;
    return sum / x.size();
  };
  double most_overstated = 0;
  for (int p = 0; p < 8; ++p) {
    double var = 0;
    for (double e : errors[p]) var += (e - mean(errors[p])) * (e - mean(errors[p]));
    const double scatter = std::sqrt(var / (kRecords - 1));
    SCOPED_TRACE(p);
    // The std of 40 records is itself uncertain by about 11 %.
    EXPECT_NEAR(mean(sigmas[p]) / scatter, 1.0, 0.3);
    most_overstated = std::max(most_overstated, mean(information_sigmas[p]) / scatter);
  }
  EXPECT_GT(most_overstated, 1.6);
}

// The simulator samples at instants, with no anti-alias filter: at speed the content
// folded from above the Nyquist frequency breaks the delay's pattern in the channel
// combinations the road does not drive, and unless it is modelled (eq. 11.10) the SUV's
// chi² on 10 minutes is a third above its expectation.
TEST(SpectralCalibration, ModelsTheAliasingOfARecordSampledAtInstants) {
  const Vehicle v = ReadVehicle("midsize_suv");
  const RoadOptions road = ParseRoad("iso8608:C", 15.0);
  const CrossSpectrum spectrum = SpectrumOf(Record(v, {}, "iso8608:C", 600, 5), 100);
  const CalibrationSummary aliased =
      CalibrateFromSpectrum(v, CornerLayout(v), spectrum, road, v, {});
  SpectralCalibrationOptions filtered;
  filtered.aliasing = false;
  const CalibrationSummary unaliased =
      CalibrateFromSpectrum(v, CornerLayout(v), spectrum, road, v, filtered);
  EXPECT_LT(aliased.covariance_scale, 1.06) << unaliased.covariance_scale;
  EXPECT_GT(unaliased.covariance_scale, 1.25) << aliased.covariance_scale;
}

// From far starts (every spring and damper at 0.4x or 2.5x nominal) the fit reaches the
// same minimum as from the nominal values, and the mirrored corner is not confused.
TEST(SpectralCalibration, ReachesTheSameMinimumFromFarStarts) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(v);
  const std::vector<Fault> faults = {ParseFault("FL:damper:0.5")};
  const CrossSpectrum spectrum = SpectrumOf(Record(v, faults, "white", 300, 4), 100);
  const CalibrationSummary from_nominal =
      CalibrateFromSpectrum(v, layout, spectrum, RoadOptions(), v, {});
  for (double factor : {0.4, 2.5}) {
    SCOPED_TRACE(factor);
    Vehicle start = v;
    for (CornerParameters& c : start.corners) {
      c.spring_stiffness *= factor;
      c.damper_coefficient *= factor;
    }
    const CalibrationSummary s =
        CalibrateFromSpectrum(v, layout, spectrum, RoadOptions(), start, {});
    for (size_t k = 0; k < s.parameters.size(); ++k) {
      EXPECT_NEAR(s.parameters[k].value / from_nominal.parameters[k].value, 1.0, 2e-3)
          << s.parameters[k].name;
    }
  }
  const double fl = from_nominal.Find("FL.damper_coefficient")->value;
  const double fr = from_nominal.Find("FR.damper_coefficient")->value;
  EXPECT_NEAR(fl / v.corner(Corner::kFL).damper_coefficient, 0.5, 0.05);
  EXPECT_NEAR(fr / v.corner(Corner::kFR).damper_coefficient, 1.0, 0.08);
}

// A car 3 % heavier, with other inertias, than its vehicle file, at speed: with the
// masses fixed at the file's values the dampers come out biased; freed, as they are by
// default at speed, they do not.
TEST(SpectralCalibration, FreesTheMassesOfACarWhoseLoadIsNotKnown) {
  const Vehicle v = ReadVehicle("reference_sedan");
  Vehicle loaded = v;
  loaded.sprung_mass *= 1.03;
  loaded.pitch_inertia *= 0.97;
  loaded.roll_inertia *= 1.02;
  loaded.corner(Corner::kFL).unsprung_mass *= 1.03;
  loaded.corner(Corner::kRR).unsprung_mass *= 0.97;
  const CrossSpectrum spectrum = SpectrumOf(Record(loaded, {}, "iso8608:C", 300, 3), 100);
  const RoadOptions road = ParseRoad("iso8608:C", 15.0);
  SpectralCalibrationOptions known;
  known.masses = MassFit::kKnown;
  const CalibrationSummary fixed =
      CalibrateFromSpectrum(v, CornerLayout(v), spectrum, road, v, known);
  const CalibrationSummary freed =
      CalibrateFromSpectrum(v, CornerLayout(v), spectrum, road, v, {});
  EXPECT_GT(fixed.covariance_scale, 1.5);
  EXPECT_LT(freed.covariance_scale, 1.2);
  double worst_fixed = 0;
  for (Corner c : kAllCorners) {
    SCOPED_TRACE(CornerName(c));
    const double truth = v.corner(c).damper_coefficient;
    worst_fixed = std::max(
        worst_fixed,
        std::abs(fixed.Find(ParameterName(c, Part::kDamper))->value / truth - 1));
    EXPECT_NEAR(freed.Find(ParameterName(c, Part::kDamper))->value / truth, 1.0, 0.02);
    EXPECT_NEAR(
        freed.Find(ParameterName(c, Part::kSpring))->value / v.corner(c).spring_stiffness,
        1.0, 0.02);
  }
  EXPECT_GT(worst_fixed, 0.03);
  ASSERT_NE(freed.Find("sprung_mass"), nullptr);
  EXPECT_NEAR(freed.Find("sprung_mass")->value / v.sprung_mass, 1.03, 0.01);
  EXPECT_NE(freed.Find("RR.unsprung_mass"), nullptr);
}

TEST(SpectralCalibration, FreesTheMassesByDefaultAtSpeedOnly) {
  const RoadOptions standing = ParseRoad("white", std::nullopt);
  const RoadOptions driven = ParseRoad("iso8608:C", 15.0);
  SpectralCalibrationOptions options;
  EXPECT_FALSE(FitsMasses(options, standing));
  EXPECT_TRUE(FitsMasses(options, driven));
  options.masses = MassFit::kKnown;
  EXPECT_FALSE(FitsMasses(options, driven));
  options.masses = MassFit::kFree;
  EXPECT_TRUE(FitsMasses(options, standing));
}

TEST(SpectralCalibration, RefusesBadInputByName) {
  const Vehicle v = ReadVehicle("reference_sedan");
  const SensorLayout layout = CornerLayout(v);
  const SpectralCalibrationOptions options;
  auto kind = [](const auto& call) {
    try {
      call();
    } catch (const Error& e) {
      return std::make_pair(e.kind(), std::string(e.what()));
    }
    return std::make_pair(ErrorKind::kComputation, std::string("no error"));
  };
  // One segment and a half is too short.
  const Eigen::MatrixXd short_record = Record(v, {}, "white", 25, 1);
  auto [k1, m1] = kind([&] {
    CalibrateFromSpectrum(v, layout, SpectrumOf(short_record, 100), RoadOptions(), v,
                          options);
  });
  EXPECT_EQ(k1, ErrorKind::kBadInput);
  EXPECT_NE(m1.find("segments"), std::string::npos) << m1;
  auto [k2, m2] = kind([&] { SpectrumEstimatorFor(4, 30, options); });  // band > Nyquist
  EXPECT_EQ(k2, ErrorKind::kBadInput);
  EXPECT_NE(m2.find("Nyquist"), std::string::npos) << m2;
  const CrossSpectrum spectrum = SpectrumOf(Record(v, {}, "white", 120, 1), 100);
  auto [k3, m3] = kind([&] {
    CalibrateFromSpectrum(v, layout, spectrum, ParseRoad("bump", std::nullopt), v,
                          options);
  });
  EXPECT_EQ(k3, ErrorKind::kBadInput);
  EXPECT_NE(m3.find("bump"), std::string::npos) << m3;
  SpectralCalibrationOptions bad = options;
  bad.segment_s = -1;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("segment"), std::string::npos);
}

// A record the model cannot explain (two tones in noise) fails the adequacy test: the
// model's misfit, overall and in the band of the tone, is far beyond its bound.
TEST(SpectralCalibration, FindsThatTheModelDoesNotExplainTwoTones) {
  const Vehicle v = ReadVehicle("reference_sedan");
  std::mt19937_64 random(5);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd y(4, 30000);
  for (Eigen::Index i = 0; i < y.cols(); ++i) {
    for (int c = 0; c < 4; ++c) {
      y(c, i) = std::sin(2 * M_PI * 3.1 * i / 100.0 + c) + 1e-3 * normal(random);
    }
  }
  const CalibrationSummary s = CalibrateFromSpectrum(
      v, CornerLayout(v), SpectrumOf(y, 100), RoadOptions(), v, SpectralCalibrationOptions());
  EXPECT_FALSE(s.adequacy.adequate());
  EXPECT_GT(s.adequacy.mismatch, 10 * s.adequacy.mismatch_limit);
  bool tone_band = false;
  for (const AdequacyFinding& f : s.adequacy.findings)
    tone_band |= f.reason == "band_misfit" && f.message.find("2-4 Hz") != std::string::npos;
  EXPECT_TRUE(tone_band);
}

}  // namespace
}  // namespace suspcal
