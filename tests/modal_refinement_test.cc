// The maximum-likelihood refinement of SSI modes (docs/identification.md §6b): its
// residual's Jacobian, a refinement of a simulated record's body modes, and the
// likelihood ratio test removing a duplicated and a spurious mode.
#include "suspcal/identification/modal_refinement.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "identification/internal/modal_spectrum_residual.h"
#include "identification/internal/projected_modal_spectrum_residual.h"
#include "suspcal/error.h"
#include "suspcal/identification/identification.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle_io.h"
#include "test_util.h"

namespace suspcal {
namespace {

// A measured spectrum of three channels of white noise over 0.5-5 Hz.
CrossSpectrum NoiseSpectrum() {
  std::mt19937 generator(3);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd y(3, 4000);
  for (Eigen::Index k = 0; k < y.size(); ++k) y.data()[k] = normal(generator);
  CrossSpectrumEstimator estimator(3, 50, 256, 0.5, 5);
  estimator.Consume(y);
  return estimator.Result();
}

// `size` unknowns drawn uniformly in ±0.5, but two modes' f (Hz) and ζ, at `first` and
// `second`: 1.2 Hz, 0.3 and 2.5 Hz, 0.2.
std::vector<double> TwoModeUnknowns(int size, int first, int second) {
  std::vector<double> x(size);
  std::mt19937 generator(5);
  std::uniform_real_distribution<double> uniform(-0.5, 0.5);
  for (double& t : x) t = uniform(generator);
  x[first] = 1.2;
  x[first + 1] = 0.3;
  x[second] = 2.5;
  x[second + 1] = 0.2;
  return x;
}

// Checks the residual's Jacobian against central differences at two modes.
void ExpectJacobianMatchesCentralDifferences(const internal::ModalSpectrumModel& model) {
  const std::vector<double> theta =
      TwoModeUnknowns(model.num_parameters(), model.ModeOffset(0), model.ModeOffset(1));
  internal::ModalSpectrumResidual residual(model, NoiseSpectrum());
  const int n = residual.num_residuals(), p = model.num_parameters();
  std::vector<double> r(n), jacobian(static_cast<size_t>(n) * p);
  const double* x[] = {theta.data()};
  double* j[] = {jacobian.data()};
  ASSERT_TRUE(residual.Evaluate(x, r.data(), j));
  double worst = 0, largest = 0;
  for (int a = 0; a < p; ++a) {
    const double h = 1e-6;
    std::vector<double> plus = theta, minus = theta, rp(n), rm(n);
    plus[a] += h;
    minus[a] -= h;
    const double* xp[] = {plus.data()};
    const double* xm[] = {minus.data()};
    residual.Evaluate(xp, rp.data(), nullptr);
    residual.Evaluate(xm, rm.data(), nullptr);
    for (int i = 0; i < n; ++i) {
      const double numeric = (rp[i] - rm[i]) / (2 * h);
      worst =
          std::max(worst, std::abs(numeric - jacobian[static_cast<size_t>(i) * p + a]));
      largest = std::max(largest, std::abs(numeric));
    }
  }
  EXPECT_LT(worst, 1e-5 * largest);
}

// Without and with the input delay's terms (eq. 6.19).
class ModalSpectrumResidualDelay : public ::testing::TestWithParam<double> {};

TEST_P(ModalSpectrumResidualDelay, JacobianMatchesCentralDifferences) {
  ExpectJacobianMatchesCentralDifferences(
      internal::ModalSpectrumModel(3, 50, {0, 2}, 2, 5, GetParam()));
}

// The delay terms tied to two road tracks (eq. 6.21).
TEST(ModalSpectrumResidualTwoTracks, JacobianMatchesCentralDifferences) {
  const internal::ModalSpectrumModel model(3, 50, {0, 2}, 2, 5, 0.19, true);
  ASSERT_EQ(model.num_parameters(), 2 * (2 * 3 + 8) + 2 * 6 + 2 * 12);
  ExpectJacobianMatchesCentralDifferences(model);
}

INSTANTIATE_TEST_SUITE_P(ModalSpectrumResidual, ModalSpectrumResidualDelay,
                         ::testing::Values(0.0, 0.19));

// Variable projection (eq. 6.20) on the spectrum of NoiseSpectrum, two modes, at
// random poles and shapes.
class ProjectedResidualDelay : public ::testing::TestWithParam<double> {
 protected:
  using RowMatrix =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  ProjectedResidualDelay()
      : full_(internal::ModalSpectrumModel(3, 50, {0, 2}, 2, 5, GetParam()),
              NoiseSpectrum()),
        projected_(&full_),
        x_(TwoModeUnknowns(projected_.num_nonlinear(), projected_.ModeOffset(0),
                           projected_.ModeOffset(1))) {}

  // The projected residual at x, and its Jacobian when `jacobian` is not null.
  Eigen::VectorXd Residual(const std::vector<double>& x, RowMatrix* jacobian) const {
    Eigen::VectorXd r(projected_.num_residuals());
    if (jacobian != nullptr)
      jacobian->resize(projected_.num_residuals(), projected_.num_nonlinear());
    const double* at[] = {x.data()};
    double* jacobians[] = {jacobian != nullptr ? jacobian->data() : nullptr};
    projected_.Evaluate(at, r.data(), jacobian != nullptr ? jacobians : nullptr);
    return r;
  }

  internal::ModalSpectrumResidual full_;
  internal::ProjectedModalSpectrumResidual projected_;
  std::vector<double> x_;
};

// At Full(x) the linear unknowns are at their least squares solution: the full
// residual equals the projected one and is orthogonal to every linear unknown's column.
TEST_P(ProjectedResidualDelay, SolvesTheLinearUnknowns) {
  const internal::ModalSpectrumModel& model = full_.model();
  ASSERT_EQ(projected_.num_nonlinear(), 2 * 2 * 3);
  const Eigen::VectorXd r = Residual(x_, nullptr);
  const std::vector<double> theta = projected_.Full(x_.data());
  EXPECT_EQ(projected_.Nonlinear(theta), x_);
  const int n = full_.num_residuals(), p = model.num_parameters();
  Eigen::VectorXd r_full(n);
  RowMatrix j_full(n, p);
  const double* at[] = {theta.data()};
  double* jacobians[] = {j_full.data()};
  full_.Evaluate(at, r_full.data(), jacobians);
  // With the delay terms β reaches 10⁸ (nearly redundant columns), and its rounding
  // with it.
  EXPECT_LT((r_full - r).norm(), 1e-7 * r.norm());
  int linear = 0;
  for (int a = 0; a < p; ++a) {
    const int within = a - model.ModeOffset(a / model.parameters_per_mode());
    if (a < model.BackgroundOffset() && within < 2 * 3) continue;  // a pole or shape
    ++linear;
    EXPECT_LT(std::abs(j_full.col(a).dot(r)), 1e-8 * j_full.col(a).norm() * r.norm())
        << "linear unknown " << a;
  }
  EXPECT_EQ(linear + projected_.num_nonlinear(), p);
}

INSTANTIATE_TEST_SUITE_P(ModalSpectrumResidual, ProjectedResidualDelay,
                         ::testing::Values(0.0, 0.19));

// Standing, where no direction of the linear unknowns is left out, Jᵀr is the gradient
// of ½‖r(x)‖² (central differences). (With the delay terms, directions nearly
// redundant are left out, and it is that only approximately.)
using ProjectedResidual = ProjectedResidualDelay;
TEST_P(ProjectedResidual, GivesTheGradientOfTheProjectedCost) {
  RowMatrix j;
  const Eigen::VectorXd r = Residual(x_, &j);
  const Eigen::VectorXd gradient = j.transpose() * r;
  for (int a = 0; a < projected_.num_nonlinear(); ++a) {
    const double h = 1e-6;
    std::vector<double> plus = x_, minus = x_;
    plus[a] += h;
    minus[a] -= h;
    const double numeric =
        (Residual(plus, nullptr).squaredNorm() - Residual(minus, nullptr).squaredNorm()) /
        (4 * h);
    EXPECT_NEAR(gradient(a), numeric, 1e-5 * gradient.norm()) << "unknown " << a;
  }
}

INSTANTIATE_TEST_SUITE_P(ModalSpectrumResidual, ProjectedResidual,
                         ::testing::Values(0.0));

struct RefinedRecord {
  std::vector<Mode> truth;
  IdentificationResult ssi;
  CrossSpectrum spectrum;
};

// Five minutes of the reference sedan, standing on a white road, 30 dB, and its SSI.
const RefinedRecord& Record() {
  static const RefinedRecord record = [] {
    const Vehicle v = ReadVehicle("reference");
    const SensorLayout layout = CornerLayout(v);
    SimulationOptions options;
    options.duration_s = 300;
    options.noise_snr_db = 30;
    options.seed = 8;  // SSI finds the body modes, a duplicate of roll and a pole at 3 Hz
    const Eigen::MatrixXd y = SimulatedRecord(v, layout, options);
    RefinedRecord r;
    r.truth = ComputeModes(v, layout);
    IdentificationOptions ssi_only;
    ssi_only.refine = false;
    r.ssi = IdentifyData(y, SimulatedRecordInfo(layout, options, y), ssi_only);
    CrossSpectrumEstimator estimator =
        RefinementSpectrumEstimator(4, options.sample_rate_hz, 0.5, {});
    estimator.Consume(y);
    r.spectrum = estimator.Result();
    return r;
  }();
  return record;
}

// The labelled body modes of `modes`.
std::vector<IdentifiedMode> BodyModes(std::vector<IdentifiedMode> modes) {
  const Vehicle v = ReadVehicle("reference");
  IdentificationResult r = Record().ssi;
  r.modes = std::move(modes);
  r.labels.assign(r.modes.size(), "");
  LabelModes(v, CornerLayout(v), &r);
  std::vector<IdentifiedMode> body(3);
  int found = 0;
  for (size_t k = 0; k < r.modes.size(); ++k) {
    for (int m = 0; m < 3; ++m) {
      if (r.labels[k] == ModeLabelName(static_cast<ModeLabel>(m))) {
        body[m] = r.modes[k];
        ++found;
      }
    }
  }
  EXPECT_EQ(found, 3);
  return body;
}

// The SSI modes below 5 Hz.
int InBand(const std::vector<IdentifiedMode>& modes) {
  return static_cast<int>(std::count_if(
      modes.begin(), modes.end(), [](const auto& m) { return m.frequency_hz <= 5; }));
}

TEST(ModalRefinement, RefinesTheBodyModesAndRemovesSpuriousOnes) {
  std::vector<IdentifiedMode> modes = Record().ssi.modes;
  ASSERT_EQ(InBand(modes), 5);
  const ModalRefinementSummary summary = RefineModes(Record().spectrum, {}, &modes);
  ASSERT_TRUE(summary.refined) << summary.message;
  EXPECT_TRUE(summary.converged);
  EXPECT_EQ(summary.dropped, 2);
  EXPECT_EQ(summary.modes, 3);
  EXPECT_EQ(InBand(modes), 3);
  // Σ r² per residual: about 1/2 for Hann windows half overlapping and each bin worth
  // samples / segment spectra.
  EXPECT_GT(summary.chi2_per_residual, 0.4);
  EXPECT_LT(summary.chi2_per_residual, 0.6);
  const std::vector<IdentifiedMode> body = BodyModes(modes);
  for (int m = 0; m < 3; ++m) {
    const Mode& t = Record().truth[m];
    SCOPED_TRACE(ModeLabelName(t.label));
    ASSERT_GT(body[m].frequency_std, 0);
    ASSERT_GT(body[m].damping_ratio_std, 0);
    // Within four of its own sigmas of the truth.
    EXPECT_NEAR(body[m].frequency_hz, t.frequency_hz, 4 * body[m].frequency_std);
    EXPECT_NEAR(body[m].damping_ratio, t.damping_ratio, 4 * body[m].damping_ratio_std);
    EXPECT_LT(body[m].frequency_std, 0.05 * t.frequency_hz);
    EXPECT_LT(body[m].damping_ratio_std, 0.2 * t.damping_ratio);
    EXPECT_GT(body[m].mpc, 0.8);
  }
}

TEST(ModalRefinement, RefusesBadOptionsAndSpectraOfOtherChannels) {
  ModalRefinementOptions options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error));
  options.segment_s = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("segment"), std::string::npos);
  IdentifiedMode mode;  // of four channels
  mode.frequency_hz = 1.2;
  mode.damping_ratio = 0.3;
  mode.shape = Eigen::VectorXcd::Ones(4);
  std::vector<IdentifiedMode> modes = {mode};
  EXPECT_THROW(RefineModes(NoiseSpectrum(), options, &modes), Error);
  EXPECT_THROW(RefineModes(NoiseSpectrum(), {}, &modes), Error);    // 3 channels, not 4
  EXPECT_THROW(RefinementSpectrumEstimator(4, 8, 0.5, {}), Error);  // 5 Hz > Nyquist
}

// The model's modes as a start: with no SSI mode in the band the fit begins from them,
// and it ends at the data's estimate, not at the start (here 10 % off in f, 30 % in
// zeta). Beside SSI's modes the fit kept is the one of least deviance.
TEST(ModalRefinement, StartsFromTheModelsModesWhenSsiHasNone) {
  RefinementStarts starts;
  for (int m = 0; m < 3; ++m) {
    const Mode& t = Record().truth[m];
    IdentifiedMode start;
    start.frequency_hz = 1.1 * t.frequency_hz;
    start.damping_ratio = 0.7 * t.damping_ratio;
    start.shape = t.shape;
    starts.predicted.push_back(start);
  }
  std::vector<IdentifiedMode> modes;
  const ModalRefinementSummary summary =
      RefineModes(Record().spectrum, {}, &modes, starts);
  ASSERT_TRUE(summary.refined) << summary.message;
  EXPECT_TRUE(summary.model_start);
  ASSERT_EQ(summary.modes, 3);
  for (int m = 0; m < 3; ++m) {
    const Mode& t = Record().truth[m];
    SCOPED_TRACE(ModeLabelName(t.label));
    EXPECT_NEAR(modes[m].frequency_hz, t.frequency_hz, 4 * modes[m].frequency_std);
    EXPECT_NEAR(modes[m].damping_ratio, t.damping_ratio, 4 * modes[m].damping_ratio_std);
  }

  std::vector<IdentifiedMode> ssi = Record().ssi.modes, both = ssi;
  const ModalRefinementSummary alone = RefineModes(Record().spectrum, {}, &ssi);
  const ModalRefinementSummary chosen = RefineModes(Record().spectrum, {}, &both, starts);
  ASSERT_TRUE(alone.refined && chosen.refined);
  EXPECT_EQ(chosen.modes, 3);
  EXPECT_LE(chosen.deviance, alone.deviance);
  EXPECT_LE(chosen.deviance, summary.deviance);
}

// Two modes at one pole with distinct shapes, each driven by its own input: the hop
// pair of a left/right-symmetric axle (half-power bandwidth 50 %), an hour long. The
// fit starts from one and is offered the other as a weak SSI mode: a second pole that
// close counts as one peak fitted twice unless `repeated_poles`, with which both are
// kept at the pole, their shapes spanning the pair's.
TEST(ModalRefinement, KeepsARepeatedPairOfDistinctShapes) {
  const std::vector<testing::TrueMode> truth = {{11.0, 0.25, {1.0, 1.0, 0.1}},
                                                {11.0, 0.25, {1.0, -1.0, 0.6}}};
  const double fs = 50;
  const Eigen::MatrixXd y = testing::ModalProcess(truth, fs, 3600 * 50, 7, 0.3);
  CrossSpectrumEstimator estimator(3, fs, 256, 5, 20);
  estimator.Consume(y);
  std::vector<IdentifiedMode> starts(2);
  for (int m = 0; m < 2; ++m) {
    starts[m].frequency_hz = m == 0 ? 10.8 : 11.2;
    starts[m].damping_ratio = 0.2;
    starts[m].shape = Eigen::Map<const Eigen::VectorXd>(truth[m].shape.data(), 3)
                          .cast<std::complex<double>>();
    starts[m].shape(2) += 0.2;
  }
  ModalRefinementOptions options;
  options.band_high_hz = 20;
  std::vector<IdentifiedMode> modes = {starts[0]};
  const ModalRefinementSummary distinct =
      RefineModes(estimator.Result(), options, &modes, {{starts[1]}, {}});
  ASSERT_TRUE(distinct.refined) << distinct.message;
  EXPECT_EQ(distinct.candidates, 0);

  options.repeated_poles = true;
  modes = {starts[0]};
  const ModalRefinementSummary summary =
      RefineModes(estimator.Result(), options, &modes, {{starts[1]}, {}});
  ASSERT_TRUE(summary.refined) << summary.message;
  EXPECT_EQ(summary.candidates, 1);
  ASSERT_EQ(modes.size(), 2u);
  Eigen::MatrixXcd pair(3, 2);
  for (int m = 0; m < 2; ++m) {
    pair.col(m) = Eigen::Map<const Eigen::VectorXd>(truth[m].shape.data(), 3)
                      .cast<std::complex<double>>()
                      .normalized();
  }
  const Eigen::MatrixXcd basis =
      Eigen::HouseholderQR<Eigen::MatrixXcd>(pair).householderQ() *
      Eigen::MatrixXcd::Identity(3, 2);
  for (const IdentifiedMode& m : modes) {
    EXPECT_NEAR(m.frequency_hz, 11.0, 4 * m.frequency_std);
    EXPECT_NEAR(m.damping_ratio, 0.25, 4 * m.damping_ratio_std);
    EXPECT_LT(m.frequency_std, 0.02 * 11.0);
    EXPECT_GT((basis.adjoint() * m.shape).squaredNorm() / m.shape.squaredNorm(), 0.95);
  }
  EXPECT_LT(Mac(modes[0].shape, modes[1].shape), 0.5);
}

// A mode at 11 Hz, ζ 0.25, seen by three sensors for 20 minutes at 50 Hz, as the
// spectrum of its 5-20 Hz band; and a start near it.
const CrossSpectrum& OneModeSpectrum() {
  static const CrossSpectrum spectrum = [] {
    const std::vector<testing::TrueMode> truth = {{11.0, 0.25, {1.0, 0.5, 0.2}}};
    const double fs = 50;
    const Eigen::MatrixXd y = testing::ModalProcess(truth, fs, 1200 * 50, 3, 0.3);
    CrossSpectrumEstimator estimator(3, fs, 256, 5, 20);
    estimator.Consume(y);
    return estimator.Result();
  }();
  return spectrum;
}

IdentifiedMode NearTheMode() {
  IdentifiedMode start;
  start.frequency_hz = 10.8;
  start.damping_ratio = 0.2;
  start.shape = Eigen::Vector3cd(1.0, 0.4, 0.3);
  return start;
}

ModalRefinementOptions HopBandOptions() {
  ModalRefinementOptions options;
  options.band_low_hz = 5;
  options.band_high_hz = 20;
  return options;
}

// The likelihood on two of three channels, the third's shape entry by least squares
// (eq. 6.22), without and with the delay terms of eq. 6.19: the mode within four sigmas
// of the truth, and the shape the truth's, its third entry (0.2 of the first) too.
TEST(ModalRefinement, FitsSomeChannelsAndExtendsTheShapesToTheOthers) {
  const Eigen::Vector3cd truth(1.0, 0.5, 0.2);
  for (double delay : {0.0, 0.1}) {
    SCOPED_TRACE(delay);
    ModalRefinementOptions options = HopBandOptions();
    options.input_delay_s = delay;
    options.channels = {1, 0};
    std::vector<IdentifiedMode> some = {NearTheMode()};
    const ModalRefinementSummary summary = RefineModes(OneModeSpectrum(), options, &some);
    ASSERT_TRUE(summary.refined) << summary.message;
    EXPECT_EQ(summary.channels, 2);
    ASSERT_EQ(some.size(), 1u);
    const IdentifiedMode& mode = some[0];
    ASSERT_EQ(mode.shape.size(), 3);
    EXPECT_NEAR(mode.frequency_hz, 11.0, 4 * mode.frequency_std);
    EXPECT_NEAR(mode.damping_ratio, 0.25, 4 * mode.damping_ratio_std);
    const std::complex<double> third = mode.shape(2) / mode.shape(0);
    EXPECT_NEAR(third.real(), 0.2, 0.02);
    EXPECT_NEAR(third.imag(), 0, 0.02);
    EXPECT_GT(Mac(mode.shape, truth), 0.999);
    EXPECT_GT(mode.shape_std, 0);
  }
  ModalRefinementOptions options;
  for (const std::vector<int>& bad : {std::vector<int>{0, 0}, std::vector<int>{-1}}) {
    options.channels = bad;
    EXPECT_FALSE(options.IsValid(nullptr));
  }
  options.channels = {0, 3};  // the spectrum has three channels
  std::vector<IdentifiedMode> modes = {NearTheMode()};
  EXPECT_THROW(RefineModes(OneModeSpectrum(), options, &modes), Error);
  options.channels = {0, 1};
  options.input_delay_s = 0.2;
  EXPECT_TRUE(options.IsValid(nullptr));
  options.two_track_inputs = true;  // eq. 6.21: not on some channels
  EXPECT_FALSE(options.IsValid(nullptr));
}


// A start mode that is not in the record, near the band's top, is moved out of the band
// by the fit: it is dropped and the true mode refined, rather than the whole fit lost.
TEST(ModalRefinement, DropsAStartModeTheFitMovesOutOfTheBand) {
  std::vector<IdentifiedMode> modes(2, NearTheMode());
  modes[1].frequency_hz = 19.6;
  modes[1].damping_ratio = 0.3;
  modes[1].shape = Eigen::Vector3cd(0.2, -1.0, 0.5);
  const ModalRefinementSummary summary =
      RefineModes(OneModeSpectrum(), HopBandOptions(), &modes, {});
  ASSERT_TRUE(summary.refined) << summary.message;
  EXPECT_TRUE(summary.converged);
  EXPECT_EQ(summary.dropped, 1);
  ASSERT_EQ(modes.size(), 1u);
  EXPECT_NEAR(modes[0].frequency_hz, 11.0, 4 * modes[0].frequency_std);
  EXPECT_NEAR(modes[0].damping_ratio, 0.25, 4 * modes[0].damping_ratio_std);
}

// A fit that stops at its iteration limit is reported so, not passed off as the
// likelihood's maximum.
TEST(ModalRefinement, SaysWhenTheFitStoppedAtItsIterationLimit) {
  ModalRefinementOptions options = HopBandOptions();
  options.max_iterations = 1;
  std::vector<IdentifiedMode> modes = {NearTheMode()};
  const ModalRefinementSummary summary =
      RefineModes(OneModeSpectrum(), options, &modes, {});
  ASSERT_TRUE(summary.refined) << summary.message;
  EXPECT_FALSE(summary.converged);
  modes = {NearTheMode()};
  EXPECT_TRUE(RefineModes(OneModeSpectrum(), HopBandOptions(), &modes, {}).converged);
}

// Variable projection (eq. 6.20) reaches the direct fit's estimate and σ: the same
// maximum of the likelihood by another route.
TEST(ModalRefinement, ProjectingTheLinearUnknownsGivesTheSameFit) {
  std::vector<IdentifiedMode> direct = {NearTheMode()}, projected = direct;
  ModalRefinementOptions options = HopBandOptions();
  const ModalRefinementSummary a = RefineModes(OneModeSpectrum(), options, &direct, {});
  options.project_linear_unknowns = true;
  const ModalRefinementSummary b =
      RefineModes(OneModeSpectrum(), options, &projected, {});
  ASSERT_TRUE(a.refined && b.refined) << a.message << b.message;
  EXPECT_FALSE(a.projected);
  EXPECT_TRUE(b.projected);
  EXPECT_TRUE(b.converged);
  ASSERT_EQ(direct.size(), 1u);
  ASSERT_EQ(projected.size(), 1u);
  EXPECT_NEAR(a.deviance, b.deviance, 1e-3);
  EXPECT_NEAR(direct[0].frequency_hz, projected[0].frequency_hz,
              0.01 * direct[0].frequency_std);
  EXPECT_NEAR(direct[0].damping_ratio, projected[0].damping_ratio,
              0.01 * direct[0].damping_ratio_std);
  EXPECT_NEAR(direct[0].frequency_std, projected[0].frequency_std,
              0.01 * direct[0].frequency_std);
  EXPECT_NEAR(direct[0].damping_ratio_std, projected[0].damping_ratio_std,
              0.01 * direct[0].damping_ratio_std);
  EXPECT_NEAR(direct[0].shape_std, projected[0].shape_std, 0.01 * direct[0].shape_std);
}

// Three sensors' response to two road tracks, white and independent, the rear wheels'
// input `delay` samples after the front ones' (eq. 6.21's model in the time domain):
// each mode's velocity state is driven by u·w(t) + v·w(t - delay), w the two tracks;
// 20 minutes at 50 Hz with white sensor noise, as the spectrum of 0.5-5 Hz; and the
// two modes (bounce and pitch alike: 1.2 and 1.5 Hz, ζ 0.3, half-power bands
// overlapping).
struct TwoTrackRecord {
  std::vector<testing::TrueMode> truth = {{1.2, 0.3, {1.0, 0.8, 0.1}},
                                          {1.5, 0.3, {0.1, -0.5, 1.0}}};
  double fs = 50;
  int delay = 10;  // 0.2 s
  CrossSpectrum spectrum;

  TwoTrackRecord() {
    const double u[2][2] = {{1.0, 0.8}, {0.3, -0.7}}, v[2][2] = {{0.6, 0.9}, {0.9, 0.4}};
    const int n = 1200 * 50, l = 3;
    Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(l, 4);
    for (int k = 0; k < 2; ++k) {
      const double w = 2 * 3.141592653589793 * truth[k].f;
      a(2 * k, 2 * k + 1) = 1;
      a(2 * k + 1, 2 * k) = -w * w;
      a(2 * k + 1, 2 * k + 1) = -2 * truth[k].zeta * w;
      for (int s = 0; s < l; ++s) c(s, 2 * k) = truth[k].shape[s] * w * w;
    }
    const Eigen::Matrix4d ad = (a / fs).exp();
    std::mt19937_64 random(11);
    std::normal_distribution<double> normal;
    std::vector<Eigen::Vector2d> tracks;
    Eigen::Vector4d x = Eigen::Vector4d::Zero();
    Eigen::MatrixXd y(l, n);
    for (int t = 0; t < n + 2000; ++t) {
      tracks.emplace_back(normal(random), normal(random));
      if (t >= 2000) {
        y.col(t - 2000) = c * x;
        for (int s = 0; s < l; ++s) y(s, t - 2000) += 0.3 * normal(random);
      }
      x = ad * x;
      if (t < delay) continue;
      const Eigen::Vector2d& front = tracks[t];
      const Eigen::Vector2d& rear = tracks[t - delay];
      for (int k = 0; k < 2; ++k) {
        x(2 * k + 1) += (u[k][0] * front(0) + u[k][1] * front(1) + v[k][0] * rear(0) +
                         v[k][1] * rear(1)) /
                        std::sqrt(fs);
      }
    }
    CrossSpectrumEstimator estimator(l, fs, 1024, 0.5, 5);
    estimator.Consume(y);
    spectrum = estimator.Result();
  }
};

// The refinement with the delay terms of two tracks (eq. 6.21) finds both modes of such
// a record within 4σ, with fewer unknowns than the free delay terms of eq. 6.19, and
// about where those put them (both stop at their iteration limit here, as at speed on
// the vehicles' records).
TEST(ModalRefinement, TiesTheDelayTermsToTwoTracks) {
  const TwoTrackRecord record;
  std::vector<IdentifiedMode> modes(2);
  for (int k = 0; k < 2; ++k) {
    modes[k].frequency_hz = 1.05 * record.truth[k].f;
    modes[k].damping_ratio = 0.25;
    modes[k].shape = Eigen::Map<const Eigen::VectorXd>(record.truth[k].shape.data(), 3)
                         .cast<std::complex<double>>();
    modes[k].shape(1) += 0.1;
  }
  ModalRefinementOptions options;
  options.input_delay_s = record.delay / record.fs;
  options.two_track_inputs = true;
  const std::vector<IdentifiedMode> start = modes;
  const ModalRefinementSummary summary = RefineModes(record.spectrum, options, &modes);
  ASSERT_TRUE(summary.refined) << summary.message;
  EXPECT_TRUE(summary.two_tracks);
  // Per mode f, ζ, 2 x 2 shape reals and 8 participations; Λ₀, Λ₁ (6 each); E_m, F_m.
  EXPECT_EQ(summary.parameters, 2 * 14 + 2 * 6 + 2 * 12);
  ASSERT_EQ(modes.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    SCOPED_TRACE(k);
    EXPECT_NEAR(modes[k].frequency_hz, record.truth[k].f, 4 * modes[k].frequency_std);
    EXPECT_NEAR(modes[k].damping_ratio, record.truth[k].zeta,
                4 * modes[k].damping_ratio_std);
    EXPECT_LT(modes[k].frequency_std, 0.05 * record.truth[k].f);
  }
  std::vector<IdentifiedMode> free = start;
  options.two_track_inputs = false;
  const ModalRefinementSummary free_summary =
      RefineModes(record.spectrum, options, &free);
  ASSERT_TRUE(free_summary.refined) << free_summary.message;
  EXPECT_FALSE(free_summary.two_tracks);
  EXPECT_EQ(free_summary.parameters, 2 * 24 + 2 * 6 + 2 * 9);
  ASSERT_EQ(free.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(modes[k].frequency_hz, free[k].frequency_hz, free[k].frequency_std);
    EXPECT_NEAR(modes[k].damping_ratio, free[k].damping_ratio, free[k].damping_ratio_std);
  }
}

}  // namespace
}  // namespace suspcal
