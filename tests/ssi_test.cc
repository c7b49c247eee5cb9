#include "suspcal/identification/ssi.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>

#include "identification/internal/hessenberg_qr.h"
#include "identification/internal/ssi_core.h"
#include "suspcal/error.h"
#include "suspcal/recording/correlation.h"
#include "suspcal/recording/preprocessing.h"
#include "test_util.h"
#include "vehicle/internal/assignment.h"

namespace suspcal {
namespace {

constexpr double kTwoPi = 6.283185307179586;
using testing::ModalProcess;
using testing::TrueMode;

SsiOptions Options(int block_rows) {
  SsiOptions o;
  o.block_rows = block_rows;
  o.max_order = 30;
  return o;
}

std::string Describe(const SsiResult& r) {
  std::string text;
  for (const IdentifiedMode& m : r.modes) {
    text += "f " + std::to_string(m.frequency_hz) + " zeta " +
            std::to_string(m.damping_ratio) + " poles " +
            std::to_string(m.poles_in_cluster) + "\n";
  }
  return text;
}

const IdentifiedMode* Near(const SsiResult& r, double f, double tolerance) {
  for (const IdentifiedMode& m : r.modes) {
    if (std::abs(m.frequency_hz - f) <= tolerance * f) return &m;
  }
  return nullptr;
}

TEST(StochasticSubspace, RecoversTwoDofModes) {
  const std::vector<TrueMode> truth = {{2.0, 0.05, {1.0, 0.6}}, {5.0, 0.20, {-0.5, 1.0}}};
  const Eigen::MatrixXd y = ModalProcess(truth, 50, 60000, 1, 0.05);
  for (SsiMethod method : {SsiMethod::kCovariance, SsiMethod::kData}) {
    SCOPED_TRACE(SsiMethodName(method));
    SsiOptions options = Options(20);
    options.method = method;
    const SsiResult r = IdentifyModes(ComputeCorrelations(y, 50, 39, 50), options);
    ASSERT_EQ(r.modes.size(), 2u) << Describe(r);
    for (int k = 0; k < 2; ++k) {
      EXPECT_NEAR(r.modes[k].frequency_hz, truth[k].f, 0.01 * truth[k].f);
      EXPECT_NEAR(r.modes[k].damping_ratio, truth[k].zeta, 0.15 * truth[k].zeta);
      EXPECT_TRUE(std::isfinite(r.modes[k].frequency_std));
      EXPECT_GT(r.modes[k].damping_ratio_std, 0);
      // The shapes' jackknife sigma: positive, and small for this clean record.
      EXPECT_GT(r.modes[k].shape_std, 0);
      EXPECT_LT(r.modes[k].shape_std, 0.05);
      Eigen::VectorXcd shape(2);
      shape << truth[k].shape[0], truth[k].shape[1];
      const double mac = std::norm(shape.dot(r.modes[k].shape)) /
                         (shape.squaredNorm() * r.modes[k].shape.squaredNorm());
      EXPECT_GT(mac, 0.99);
      EXPECT_GT(r.modes[k].mpc, 0.95);
    }
  }
}

// With a first lag s the Toeplitz matrix is built from lags s .. s + 2i - 2 (eq. 3.7),
// and both methods still recover the modes of a white-noise-driven system.
TEST(StochasticSubspace, LaterFirstLagShiftsTheToeplitzAndKeepsTheModes) {
  const std::vector<TrueMode> truth = {{2.0, 0.05, {1.0, 0.6}}, {5.0, 0.20, {-0.5, 1.0}}};
  const Eigen::MatrixXd y = ModalProcess(truth, 50, 60000, 1, 0.05);
  const int i = 20, s = 6;
  const Correlations c = ComputeCorrelations(y, 50, 2 * i + s - 2, 50);
  const Eigen::MatrixXd t = internal::BlockToeplitz(c, i, s);
  EXPECT_EQ((t.block(0, 0, 2, 2) - c.Lag(i + s - 1)).norm(), 0);
  EXPECT_EQ((t.block(2 * (i - 1), 0, 2, 2) - c.Lag(2 * i + s - 2)).norm(), 0);
  EXPECT_EQ((t.block(0, 2 * (i - 1), 2, 2) - c.Lag(s)).norm(), 0);
  for (SsiMethod method : {SsiMethod::kCovariance, SsiMethod::kData}) {
    SCOPED_TRACE(SsiMethodName(method));
    SsiOptions options = Options(i);
    options.method = method;
    options.first_lag = s;
    const SsiResult r = IdentifyModes(c, options);
    EXPECT_EQ(r.first_lag, s);
    ASSERT_EQ(r.modes.size(), 2u) << Describe(r);
    for (int k = 0; k < 2; ++k) {
      EXPECT_NEAR(r.modes[k].frequency_hz, truth[k].f, 0.01 * truth[k].f);
      EXPECT_NEAR(r.modes[k].damping_ratio, truth[k].zeta, 0.2 * truth[k].zeta);
      EXPECT_GT(r.modes[k].frequency_std, 0);
    }
  }
  // The correlations must reach lag 2i + s - 2.
  SsiOptions beyond = Options(i);
  beyond.first_lag = s + 1;
  EXPECT_THROW(IdentifyModes(c, beyond), Error);
  beyond.first_lag = 0;
  EXPECT_THROW(IdentifyModes(c, beyond), Error);
}

TEST(StochasticSubspace, HarmonicIsNotReportedAsAMode) {
  const std::vector<TrueMode> truth = {{2.0, 0.05, {1.0, 0.6}}, {5.0, 0.20, {-0.5, 1.0}}};
  Eigen::MatrixXd y = ModalProcess(truth, 50, 60000, 2, 0.05);
  const double rms = std::sqrt(y.row(0).squaredNorm() / y.cols());
  for (Eigen::Index t = 0; t < y.cols(); ++t) {  // an engine order at 7 Hz
    const double h = 2 * rms * std::sin(kTwoPi * 7.0 * t / 50.0);
    y(0, t) += h;
    y(1, t) += 0.5 * h;
  }
  const SsiResult r = IdentifyModes(ComputeCorrelations(y, 50, 39, 50), Options(20));
  EXPECT_EQ(Near(r, 7.0, 0.02), nullptr);
  EXPECT_NE(Near(r, 2.0, 0.01), nullptr);
  EXPECT_NE(Near(r, 5.0, 0.02), nullptr);
  for (const IdentifiedMode& m : r.modes) EXPECT_GE(m.damping_ratio, 0.02);
}

TEST(StochasticSubspace, NearlyRepeatedPairStaysTwoModes) {
  // 1.5 % apart, overlapping (half-power bandwidths 6 %), distinct shapes.
  const std::vector<TrueMode> truth = {{10.0, 0.03, {1.0, 1.0, 0.2}},
                                       {10.15, 0.03, {1.0, -1.0, 0.5}}};
  const Eigen::MatrixXd y = ModalProcess(truth, 50, 60000, 3, 0.05);
  const SsiResult r = IdentifyModes(ComputeCorrelations(y, 50, 39, 50), Options(20));
  ASSERT_EQ(r.modes.size(), 2u) << Describe(r);
  EXPECT_NEAR(r.modes[0].frequency_hz, 10.0, 0.03);
  EXPECT_NEAR(r.modes[1].frequency_hz, 10.15, 0.03);
  EXPECT_LT(std::norm(r.modes[0].shape.dot(r.modes[1].shape)) /
                (r.modes[0].shape.squaredNorm() * r.modes[1].shape.squaredNorm()),
            0.5);
}

TEST(StochasticSubspace, PoleGradientMatchesFiniteDifferences) {
  const std::vector<TrueMode> truth = {{2.0, 0.05, {1.0, 0.6}}, {5.0, 0.20, {-0.5, 1.0}}};
  const Eigen::MatrixXd y = ModalProcess(truth, 50, 20000, 4, 0.05);
  const Correlations c = ComputeCorrelations(y, 50, 19, 1);
  const Eigen::MatrixXd h = internal::BlockToeplitz(c, 10);
  const internal::SubspaceSvd svd = internal::DecomposeSubspace(h);
  const int order = 6;
  const std::complex<double> target(-0.2 * kTwoPi * 5.0, kTwoPi * 5.0 * std::sqrt(0.96));
  const internal::PoleSensitivity s =
      internal::PoleGradient(h, svd, 2, order, 50, target);
  std::mt19937_64 random(5);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd dh(h.rows(), h.cols());
  for (Eigen::Index k = 0; k < dh.size(); ++k) dh(k) = normal(random);
  const double eps = 1e-6 * h.norm() / dh.norm();
  auto pole = [&](double sign) {
    const Eigen::MatrixXd moved = h + sign * eps * dh;
    return internal::PoleGradient(moved, internal::DecomposeSubspace(moved), 2, order, 50,
                                  s.lambda);
  };
  const internal::PoleSensitivity plus = pole(1), minus = pole(-1);
  const double df = (plus.frequency_hz - minus.frequency_hz) / (2 * eps);
  const double dz = (plus.damping_ratio - minus.damping_ratio) / (2 * eps);
  EXPECT_NEAR((s.grad_frequency.array() * dh.array()).sum(), df,
              1e-4 * std::abs(df) + 1e-9);
  EXPECT_NEAR((s.grad_damping.array() * dh.array()).sum(), dz,
              1e-4 * std::abs(dz) + 1e-9);
}

// For each of `values`, the index of the one of `expected` it is paired with, the pairs
// one to one with the least summed distance.
std::vector<int> PairEigenvalues(const Eigen::VectorXcd& values,
                                 const Eigen::VectorXcd& expected) {
  Eigen::MatrixXd distance(values.size(), expected.size());
  for (Eigen::Index a = 0; a < values.size(); ++a) {
    for (Eigen::Index b = 0; b < expected.size(); ++b)
      distance(a, b) = std::abs(values(a) - expected(b));
  }
  return internal::MinimumCostAssignment(distance);
}

// The eigenvalues agree with Eigen::EigenSolver's to rounding and each inverse-iteration
// shape is its eigenvector's C psi up to a complex factor, for a system matrix with a
// nearly repeated pair (relative gap 1e-6) and a real eigenvalue.
TEST(StochasticSubspace, SystemEigenSolverMatchesAFullDecomposition) {
  std::mt19937_64 random(11);
  std::normal_distribution<double> normal;
  const int n = 30, l = 4;
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(n, n);
  for (int k = 0; k + 1 < n - 1; k += 2) {
    const double r = 0.5 + 0.015 * k, angle = 0.1 * (k + 1);
    d.block(k, k, 2, 2) << r * std::cos(angle), -r * std::sin(angle), r * std::sin(angle),
        r * std::cos(angle);
  }
  d.block(2, 2, 2, 2) = d.block(0, 0, 2, 2) * (1 + 1e-6);  // the nearly repeated pair
  d(n - 1, n - 1) = 0.3;
  Eigen::MatrixXd basis(n, n);
  for (Eigen::Index k = 0; k < basis.size(); ++k) basis(k) = normal(random);
  internal::SystemMatrices m;
  m.a = basis * d * basis.inverse();
  m.c.resize(l, n);
  for (Eigen::Index k = 0; k < m.c.size(); ++k) m.c(k) = normal(random);

  const internal::SystemEigenSolver solver(m);
  ASSERT_TRUE(solver.converged());
  const Eigen::EigenSolver<Eigen::MatrixXd> full(m.a);
  const Eigen::MatrixXcd vectors = full.eigenvectors();
  // The two list the eigenvalues in their own orders.
  const std::vector<int> pairing =
      PairEigenvalues(solver.eigenvalues(), full.eigenvalues());
  for (Eigen::Index k = 0; k < n; ++k) {
    EXPECT_LT(std::abs(solver.eigenvalues()(k) - full.eigenvalues()(pairing[k])), 1e-12)
        << k;
    const Eigen::VectorXcd expected = (m.c * vectors.col(pairing[k])).normalized();
    const Eigen::VectorXcd shape = solver.Shape(k).normalized();
    EXPECT_NEAR(std::abs(expected.dot(shape)), 1.0, 1e-8) << k;
  }
}

// The largest distance between the eigenvalues of Eigen::EigenSolver and those of
// HessenbergEigenvalues, paired one to one; infinite when it did not converge.
double EigenvalueMismatch(const Eigen::MatrixXd& hessenberg) {
  Eigen::MatrixXd work = hessenberg;
  Eigen::VectorXcd values;
  if (!internal::HessenbergEigenvalues(&work, &values)) return INFINITY;
  const Eigen::VectorXcd expected =
      Eigen::EigenSolver<Eigen::MatrixXd>(hessenberg, false).eigenvalues();
  const std::vector<int> pairing = PairEigenvalues(values, expected);
  double worst = 0;
  for (Eigen::Index a = 0; a < values.size(); ++a)
    worst = std::max(worst, std::abs(values(a) - expected(pairing[a])));
  return worst;
}

// Double-shift QR without the Schur form (eq. 3.9) gives Eigen's eigenvalues to
// rounding on random Hessenberg matrices of 1-120 rows, and on the structured cases
// where deflation and shifts are tested hardest: a zero matrix, a diagonal one, a
// Jordan block (eigenvalue 0.5 of multiplicity 6, sensitive to eps^(1/6)), a companion
// matrix of z^8 - 1 (all eigenvalues on the unit circle) and a matrix split in two by
// a zero subdiagonal. NaN ends with non-convergence or NaN, not a hang.
TEST(HessenbergQr, GivesTheEigenvaluesOfAFullDecomposition) {
  std::mt19937_64 random(5);
  std::normal_distribution<double> normal;
  for (int n : {1, 2, 3, 4, 7, 30, 120}) {
    Eigen::MatrixXd h(n, n);
    for (Eigen::Index k = 0; k < h.size(); ++k) h(k) = normal(random);
    for (int j = 0; j < n; ++j) h.col(j).tail(std::max(0, n - j - 2)).setZero();
    EXPECT_LT(EigenvalueMismatch(h), 1e-11 * h.norm()) << n;
  }
  EXPECT_EQ(EigenvalueMismatch(Eigen::MatrixXd::Zero(5, 5)), 0.0);
  EXPECT_LT(EigenvalueMismatch(Eigen::VectorXd::LinSpaced(6, -1, 1).asDiagonal()), 1e-15);
  Eigen::MatrixXd jordan = 0.5 * Eigen::MatrixXd::Identity(6, 6);
  jordan.diagonal(1).setOnes();
  Eigen::MatrixXd work = jordan;
  Eigen::VectorXcd values;
  ASSERT_TRUE(internal::HessenbergEigenvalues(&work, &values));
  for (Eigen::Index k = 0; k < 6; ++k) EXPECT_LT(std::abs(values(k) - 0.5), 1e-2) << k;
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(8, 8);
  companion.diagonal(-1).setOnes();
  companion(0, 7) = 1;
  work = companion;
  ASSERT_TRUE(internal::HessenbergEigenvalues(&work, &values));
  for (Eigen::Index k = 0; k < 8; ++k) {
    EXPECT_NEAR(std::abs(values(k)), 1.0, 1e-12) << k;
    EXPECT_NEAR(std::abs(std::pow(values(k), 8) - 1.0), 0.0, 1e-11) << k;
  }
  Eigen::MatrixXd split(6, 6);
  for (Eigen::Index k = 0; k < split.size(); ++k) split(k) = normal(random);
  for (int j = 0; j < 6; ++j) split.col(j).tail(std::max(0, 6 - j - 2)).setZero();
  split(3, 2) = 0;
  EXPECT_LT(EigenvalueMismatch(split), 1e-12 * split.norm());
  Eigen::MatrixXd broken = companion;
  broken(3, 5) = NAN;
  work = broken;
  if (internal::HessenbergEigenvalues(&work, &values)) {
    EXPECT_TRUE(values.array().isNaN().any());
  }
}

TEST(StochasticSubspace, RefusesImpossibleOptions) {
  const std::vector<TrueMode> truth = {{2.0, 0.05, {1.0, 0.6}}};
  const Correlations c =
      ComputeCorrelations(ModalProcess(truth, 50, 5000, 6, 0.05), 50, 19, 1);
  SsiOptions o = Options(20);  // needs lag 39
  EXPECT_THROW(IdentifyModes(c, o), Error);
  o = Options(10);
  o.max_order = 100;  // > (i - 1) l = 18
  EXPECT_THROW(IdentifyModes(c, o), Error);
  o = Options(10);
  o.band_high_hz = 0.1;
  EXPECT_THROW(IdentifyModes(c, o), Error);
}

TEST(Correlations, ChunkedAccumulationEqualsDirectSums) {
  std::mt19937_64 random(8);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd y(3, 1000);
  for (Eigen::Index k = 0; k < y.size(); ++k) y(k) = normal(random);
  CorrelationAccumulator acc(3, 5, 1000, 3);
  for (int at = 0; at < 1000; at += 37)
    acc.Add(y.middleCols(at, std::min(37, 1000 - at)));
  const Correlations c = acc.Finish(10);
  for (int k = 0; k <= 5; ++k) {
    Eigen::MatrixXd direct = Eigen::MatrixXd::Zero(3, 3);
    for (int t = k; t < 1000; ++t) direct += y.col(t) * y.col(t - k).transpose();
    EXPECT_LT((c.Sum(k) - direct).norm(), 1e-9 * direct.norm()) << k;
  }
  // Block 1 holds the products whose later sample is in [334, 667).
  Eigen::MatrixXd block = Eigen::MatrixXd::Zero(3, 3);
  for (int t = 334; t < 667; ++t) block += y.col(t) * y.col(t - 2).transpose();
  EXPECT_LT((c.block_sums[1][2] - block).norm(), 1e-9 * block.norm());
  EXPECT_EQ(c.head.col(4), y.col(4));
  EXPECT_EQ(c.tail.col(5), y.col(999));
}

// The FFT path (eq. 2.2) against the matrix products, block by block: chunks of odd
// length, which cut runs shorter than the largest lag, and the record's first samples,
// where the products reach before the start.
TEST(Correlations, FftSumsEqualTheMatrixProducts) {
  std::mt19937_64 random(9);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd y(4, 3000);
  for (Eigen::Index k = 0; k < y.size(); ++k) y(k) = normal(random) * (1 + k % 4);
  for (const int blocks : {1, 7, 40}) {  // 40: blocks of 75 samples, lags to 61
    std::vector<Correlations> c;
    for (const CorrelationMethod method :
         {CorrelationMethod::kDirect, CorrelationMethod::kFft,
          CorrelationMethod::kAuto}) {
      CorrelationAccumulator acc(4, 61, 3000, blocks, method);
      for (int at = 0; at < 3000; at += 999)
        acc.Add(y.middleCols(at, std::min(999, 3000 - at)));
      c.push_back(acc.Finish(10));
    }
    for (size_t m = 1; m < c.size(); ++m) {
      for (int b = 0; b < blocks; ++b) {
        const double scale = c[0].block_sums[b][0].norm();
        for (int k = 0; k <= 61; ++k) {
          EXPECT_LT((c[m].block_sums[b][k] - c[0].block_sums[b][k]).norm(), 1e-12 * scale)
              << "method " << m << ", " << blocks << " blocks, block " << b << ", lag "
              << k;
          EXPECT_EQ(c[m].block_counts[b][k], c[0].block_counts[b][k]);
        }
      }
    }
  }
}

TEST(Preprocessing, DecimatorIsChunkInvariantAndLowPass) {
  const double fs = 100;
  Decimator whole(1, fs, 10, 8, 4), chunked(1, fs, 10, 8, 4);
  Eigen::MatrixXd x(1, 4000);
  for (int t = 0; t < 4000; ++t) {
    x(0, t) = std::sin(kTwoPi * 2 * t / fs) + std::sin(kTwoPi * 30 * t / fs);
  }
  Eigen::MatrixXd a, b, piece;
  whole.Process(x, &a);
  for (int at = 0; at < 4000; at += 333) {
    chunked.Process(x.middleCols(at, std::min(333, 4000 - at)), &piece);
    b.conservativeResize(1, b.cols() + piece.cols());
    b.rightCols(piece.cols()) = piece;
  }
  ASSERT_EQ(a.cols(), 1000);
  EXPECT_EQ(a, b);
  // The 2 Hz sine passes with unit gain; 30 Hz (aliasing to 5 Hz at 25 Hz) is gone.
  const double rms = std::sqrt(a.rightCols(800).squaredNorm() / 800);
  EXPECT_NEAR(rms, 1 / std::sqrt(2.0), 0.01);
}

TEST(Assignment, FindsTheMinimumCostPairing) {
  Eigen::MatrixXd cost(3, 4);
  cost << 4, 1, 3, 9,  //
      2, 0, 5, 9,      //
      3, 2, 2, 9;
  const std::vector<int> a = internal::MinimumCostAssignment(cost);
  EXPECT_EQ(a, (std::vector<int>{1, 0, 2}));
  Eigen::MatrixXd tall(3, 2);
  tall << 1, 9, 9, 1, 0.5, 0.6;
  // Rows 2 -> 0 and 1 -> 1 (cost 1.5) beat rows 0 -> 0 and 1 -> 1 (cost 2).
  EXPECT_EQ(internal::MinimumCostAssignment(tall), (std::vector<int>{-1, 1, 0}));
}

}  // namespace
}  // namespace suspcal
