#include "suspcal/monitor.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <utility>

#include "internal/json_io.h"
#include "internal/location_statistics.h"
#include "internal/model_correlations.h"
#include "internal/model_hankel.h"
#include "internal/parallel.h"
#include "problems/modal_residual.h"
#include "suspcal/correlation.h"
#include "suspcal/error.h"
#include "suspcal/modal.h"
#include "suspcal/preprocessing.h"
#include "suspcal/road.h"

namespace suspcal {
namespace {

constexpr int kFilterOrder = 8;
// Seeds of the bootstrap's resamples (eq. 9.4b): the reference's and a test record's.
constexpr std::uint64_t kReferenceSeed = 1;
constexpr std::uint64_t kTestSeed = 2;
// A data block must hold at least this many times the block rows of samples.
constexpr int kSamplesPerBlockRow = 10;

struct Analysis {
  Eigen::MatrixXd hankel;               // whole record (eq. 9.1)
  std::vector<Eigen::MatrixXd> blocks;  // each data block's Hankel
  double rate = 0;                      // analysed rate, Hz
  int block_rows = 0;
};

// H(r, c) = R_{r + c + 1}, r, c = 0 .. i-1 (eq. 9.1): lags 1 .. 2i - 1, lag 0 (which
// carries the sensor noise) left out.
Eigen::MatrixXd Hankel(const std::function<Eigen::MatrixXd(int)>& lag, int channels,
                       int block_rows, int first_lag) {
  const int l = channels;
  Eigen::MatrixXd h(block_rows * l, block_rows * l);
  for (int r = 0; r < block_rows; ++r) {
    for (int c = 0; c < block_rows; ++c)
      h.block(r * l, c * l, l, l) = lag(r + c + first_lag);
  }
  return h;
}

// Conditions the record like identification (docs/identification.md §1) for the
// monitor's band and accumulates the block correlations.
Analysis Analyse(
    const RecordingInfo& info, const MonitorOptions& options,
    const std::function<void(
        const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>&)>& stream) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("monitor options: " + error);
  const int channels = static_cast<int>(info.channels.size());
  const int factor = DecimationFactor(info.sample_rate, options.band_high_hz);
  const double rate = info.sample_rate / factor;
  Analysis a;
  a.rate = rate;
  a.block_rows = options.block_rows > 0
                     ? options.block_rows
                     : static_cast<int>(std::ceil(rate / (2 * options.band_low_hz)));
  if (options.order + options.null_vectors > a.block_rows * channels) {
    ThrowBadInput(
        fmt::format("order {} plus {} null vectors exceed the {} rows of the Hankel "
                    "matrix",
                    options.order, options.null_vectors, a.block_rows * channels));
  }
  const std::int64_t samples = (info.samples - 1) / factor + 1;
  const std::int64_t needed =
      static_cast<std::int64_t>(options.blocks) * kSamplesPerBlockRow * a.block_rows;
  if (samples < needed) {
    ThrowBadInput(fmt::format(
        "{}: too short for the test: {} samples at {:g} Hz, {} blocks of "
        "{} block rows need at least {} ({:.0f} s)",
        info.path, samples, rate, options.blocks, a.block_rows, needed, needed / rate));
  }
  Decimator decimator(
      channels, info.sample_rate,
      factor > 1 ? AntiAliasCutoff(info.sample_rate, options.band_high_hz, factor) : 0.0,
      kFilterOrder, factor);
  CorrelationAccumulator accumulator(channels, 2 * a.block_rows - 2 + options.first_lag,
                                     samples, options.blocks);
  Eigen::MatrixXd decimated;
  stream([&](const Eigen::Ref<const Eigen::MatrixXd>& chunk) {
    decimator.Process(chunk, &decimated);
    accumulator.Add(decimated);
  });
  const Correlations c = accumulator.Finish(rate);
  a.hankel =
      Hankel([&](int k) { return c.Lag(k); }, channels, a.block_rows, options.first_lag);
  for (int b = 0; b < c.num_blocks(); ++b) {
    a.blocks.push_back(Hankel([&](int k) { return c.BlockLag(b, k); }, channels,
                              a.block_rows, options.first_lag));
  }
  return a;
}

// First-order change of the residual S' P U1 (eq. 9.3) for a change dH of the Hankel
// matrix whose SVD is (u, s, v): P = u1 u1' moves by u_perp C u1' + u1 C' u_perp' with
// C[k, j] = (s_j M[k, j] + s_k M[j, k]) / (s_j² - s_k²), M = u' dH v.
Eigen::VectorXd ResidualChange(const Eigen::MatrixXd& dh, const Eigen::MatrixXd& u,
                               const Eigen::VectorXd& s, const Eigen::MatrixXd& v, int n,
                               const Eigen::MatrixXd& null_space,
                               const Eigen::MatrixXd& subspace) {
  const int rows = static_cast<int>(u.cols());
  const Eigen::MatrixXd m = u.transpose() * dh * v;
  Eigen::MatrixXd c(rows - n, n);
  for (int k = n; k < rows; ++k) {
    for (int j = 0; j < n; ++j) {
      c(k - n, j) = (s(j) * m(k, j) + s(k) * m(j, k)) / (s(j) * s(j) - s(k) * s(k));
    }
  }
  const Eigen::MatrixXd u1 = u.leftCols(n);
  const Eigen::MatrixXd u_perp = u.rightCols(rows - n);
  const Eigen::MatrixXd dp =
      u_perp * c * u1.transpose() + u1 * c.transpose() * u_perp.transpose();
  const Eigen::MatrixXd dz = null_space.transpose() * dp * subspace;
  return Eigen::Map<const Eigen::VectorXd>(dz.data(), dz.size());
}

// Covariance of the residual from the data blocks (eq. 9.4): each block's Hankel
// deviation from their mean, pushed through ResidualChange.
Eigen::MatrixXd ResidualCovariance(const Analysis& a,
                                   const Eigen::JacobiSVD<Eigen::MatrixXd>& svd, int n,
                                   const Eigen::MatrixXd& null_space,
                                   const Eigen::MatrixXd& subspace) {
  Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(a.hankel.rows(), a.hankel.cols());
  for (const Eigen::MatrixXd& h : a.blocks)
    mean += h / static_cast<double>(a.blocks.size());
  const int nb = static_cast<int>(a.blocks.size());
  const int dim = static_cast<int>(null_space.cols() * subspace.cols());
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(dim, dim);
  for (const Eigen::MatrixXd& h : a.blocks) {
    const Eigen::VectorXd d =
        ResidualChange(h - mean, svd.matrixU(), svd.singularValues(), svd.matrixV(), n,
                       null_space, subspace);
    cov += d * d.transpose();
  }
  return cov / (static_cast<double>(nb) * (nb - 1));
}

// The dominant n-dimensional left subspace of h: the leading eigenvectors of h h'
// (Eigen's eigenvalues ascend), rows x n.
Eigen::MatrixXd DominantLeftSubspace(const Eigen::MatrixXd& h, int n) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(h * h.transpose());
  return eig.eigenvectors().rightCols(n);
}

// Covariance of the residual by the block bootstrap (eq. 9.4b; Efron & Tibshirani, An
// Introduction to the Bootstrap, 1993, ch. 6 and 8): for each replicate, nb data blocks
// drawn with replacement, the projector P* on the dominant subspace of their mean Hankel
// matrix, and zeta* = vec(S' P* U1); the sample covariance of zeta* over the replicates,
// times nb / (nb - 1), which makes it eq. 9.4's for a residual linear in H. The
// resamples come from a fixed seed, so that a test repeats exactly.
Eigen::MatrixXd BootstrapCovariance(const Analysis& a, int n,
                                    const Eigen::MatrixXd& null_space,
                                    const Eigen::MatrixXd& subspace, int replicates,
                                    std::uint64_t seed) {
  const int nb = static_cast<int>(a.blocks.size());
  const Eigen::Index dim = null_space.cols() * subspace.cols();
  std::mt19937_64 rng(seed);
  Eigen::MatrixXd zeta(dim, replicates);
  Eigen::MatrixXd h(a.hankel.rows(), a.hankel.cols());
  for (int r = 0; r < replicates; ++r) {
    h.setZero();
    for (int b = 0; b < nb; ++b) h += a.blocks[rng() % nb];
    const Eigen::MatrixXd u = DominantLeftSubspace(h, n);
    const Eigen::MatrixXd z = null_space.transpose() * u * (u.transpose() * subspace);
    zeta.col(r) = Eigen::Map<const Eigen::VectorXd>(z.data(), dim);
  }
  const Eigen::MatrixXd centred = zeta.colwise() - zeta.rowwise().mean();
  return centred * centred.transpose() *
         (static_cast<double>(nb) / ((nb - 1.0) * (replicates - 1.0)));
}

// The share's covariance by the record's method (eq. 9.4 or 9.4b).
Eigen::MatrixXd ShareCovariance(const Analysis& a,
                                const Eigen::JacobiSVD<Eigen::MatrixXd>& svd,
                                const MonitorOptions& options,
                                const Eigen::MatrixXd& null_space,
                                const Eigen::MatrixXd& subspace, std::uint64_t seed) {
  return options.covariance == CovarianceMethod::kBootstrap
             ? BootstrapCovariance(a, options.order, null_space, subspace,
                                   options.bootstrap_replicates, seed)
             : ResidualCovariance(a, svd, options.order, null_space, subspace);
}

// Degrees of freedom of a share's covariance (eq. 9.5b): the blocks' less one; the
// bootstrap's finite number of replicates adds its own scatter, and the relative
// variances of the two add.
double ShareDof(CovarianceMethod method, int blocks, int replicates) {
  const double nu = blocks - 1.0;
  return method == CovarianceMethod::kBootstrap ? 1 / (1 / nu + 1 / (replicates - 1.0))
                                                : nu;
}

// Regularised upper incomplete gamma Q(a, x) (Numerical Recipes, 3rd ed., §6.2: series
// below a + 1, continued fraction above).
double UpperGamma(double a, double x) {
  if (x <= 0) return 1.0;
  const double log_prefactor = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1) {
    double term = 1 / a, sum = term;
    for (int k = 1; k < 1000 && std::abs(term) > 1e-16 * std::abs(sum); ++k) {
      term *= x / (a + k);
      sum += term;
    }
    return 1 - sum * std::exp(log_prefactor);
  }
  constexpr double kTiny = 1e-300;
  double b = x + 1 - a, c = 1 / kTiny, d = 1 / b, h = d;
  for (int k = 1; k < 1000; ++k) {
    const double an = -k * (k - a);
    b += 2;
    d = an * d + b;
    d = std::abs(d) < kTiny ? kTiny : d;
    c = b + an / c;
    c = std::abs(c) < kTiny ? kTiny : c;
    d = 1 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < 1e-16) break;
  }
  return std::exp(log_prefactor) * h;
}

// Lentz's continued fraction of the incomplete beta function (Numerical Recipes, 3rd ed.,
// §6.4, eq. 6.4.5).
double BetaFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  auto guard = [](double v) { return std::abs(v) < kTiny ? kTiny : v; };
  double c = 1, d = 1 / guard(1 - (a + b) * x / (a + 1)), h = d;
  for (int m = 1; m < 1000; ++m) {
    const double even = m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m));
    d = 1 / guard(1 + even * d);
    c = guard(1 + even / c);
    h *= d * c;
    const double odd = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1));
    d = 1 / guard(1 + odd * d);
    c = guard(1 + odd / c);
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < 1e-15) break;
  }
  return h;
}

// Regularised incomplete beta I_x(a, b), by the fraction on the side where it converges.
double IncompleteBeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1) / (a + b + 2)) return front * BetaFraction(a, b, x) / a;
  return 1 - front * BetaFraction(b, a, 1 - x) / b;
}

// Effective degrees of freedom of v1 + v2, the covariances of two independent means whose
// sample covariances have n1 and n2 degrees of freedom (eq. 9.5b; Krishnamoorthy & Yu,
// Statist. Probab. Lett. 66, 2004, the modified Nel-Van der Merwe solution).
double EffectiveDof(const Eigen::MatrixXd& v1, double n1, const Eigen::MatrixXd& v2,
                    double n2) {
  const Eigen::LDLT<Eigen::MatrixXd> sum(v1 + v2);
  const double p = static_cast<double>(v1.rows());
  double denominator = 0;
  for (const auto& [v, n] : {std::pair{&v1, n1}, std::pair{&v2, n2}}) {
    const Eigen::MatrixXd a = sum.solve(*v);
    denominator += ((a * a).trace() + a.trace() * a.trace()) / n;
  }
  return std::clamp((p + p * p) / denominator, std::min(n1, n2), n1 + n2);
}

void CheckCompatible(const MonitorReference& reference, const RecordingInfo& info,
                     double rate) {
  if (info.channels != reference.channels) {
    ThrowBadInput(fmt::format("{} has other channels than the reference {}", info.path,
                              reference.source));
  }
  if (std::abs(rate - reference.sample_rate) > 1e-9 * rate) {
    ThrowBadInput(fmt::format("{} is analysed at {:g} Hz, the reference {} at {:g} Hz",
                              info.path, rate, reference.source, reference.sample_rate));
  }
}

using Stream = std::function<void(
    const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>&)>;

Stream FileStream(const RecordingInfo& info) {
  return [info](const auto& consume) {
    StreamRecording(info, kStreamChunkSamples, consume);
  };
}

Stream MemoryStream(const Eigen::Ref<const Eigen::MatrixXd>& data) {
  return
      [data](const auto& consume) { StreamMatrix(data, kStreamChunkSamples, consume); };
}

MonitorReference Reference(const RecordingInfo& info, const MonitorOptions& options,
                           const Stream& stream) {
  const Analysis a = Analyse(info, options, stream);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a.hankel,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  MonitorReference r;
  r.source = info.path;
  r.channels = info.channels;
  r.sample_rate = a.rate;
  r.recording_rate = info.sample_rate;
  r.band_low_hz = options.band_low_hz;
  r.band_high_hz = options.band_high_hz;
  r.block_rows = a.block_rows;
  r.first_lag = options.first_lag;
  r.blocks = options.blocks;
  r.covariance_method = options.covariance;
  r.bootstrap_replicates = options.covariance == CovarianceMethod::kBootstrap
                               ? options.bootstrap_replicates
                               : 0;
  r.subspace = svd.matrixU().leftCols(options.order);
  r.null_space = svd.matrixU().middleCols(options.order, options.null_vectors);
  r.covariance =
      ShareCovariance(a, svd, options, r.null_space, r.subspace, kReferenceSeed);
  return r;
}

MonitorResult Test(const MonitorReference& reference, const RecordingInfo& info,
                   const MonitorOptions& options, const Stream& stream) {
  // The test record is analysed as the reference was.
  MonitorOptions same = options;
  same.band_low_hz = reference.band_low_hz;
  same.band_high_hz = reference.band_high_hz;
  same.block_rows = reference.block_rows;
  same.first_lag = reference.first_lag;
  same.order = static_cast<int>(reference.subspace.cols());
  same.null_vectors = static_cast<int>(reference.null_space.cols());
  if (reference.blocks > 0) same.blocks = reference.blocks;
  same.covariance = reference.covariance_method;
  same.bootstrap_replicates = reference.bootstrap_replicates;
  const Analysis a = Analyse(info, same, stream);
  CheckCompatible(reference, info, a.rate);
  const int n = static_cast<int>(reference.subspace.cols());
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a.hankel,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::MatrixXd u1 = svd.matrixU().leftCols(n);
  // The residual (eq. 9.2): S' P U1 with P the projector on the test's own subspace; it
  // is zero for the reference itself and does not change with the excitation level.
  const Eigen::MatrixXd z =
      reference.null_space.transpose() * u1 * u1.transpose() * reference.subspace;
  const Eigen::VectorXd zeta = Eigen::Map<const Eigen::VectorXd>(z.data(), z.size());
  const Eigen::MatrixXd test_cov =
      ShareCovariance(a, svd, same, reference.null_space, reference.subspace, kTestSeed);
  const Eigen::MatrixXd cov = reference.covariance + test_cov;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(cov);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0).all()) {
    ThrowComputation(
        "the covariance of the test residual is singular: the record is too "
        "short or the order too high for the blocks");
  }
  // Hotelling's T² with a covariance summed from the reference's and the record's blocks,
  // of nu effective degrees of freedom, scaled to p F(p, nu - p + 1) (eq. 9.5).
  const int p = static_cast<int>(zeta.size());
  const double share_dof =
      ShareDof(same.covariance, same.blocks, same.bootstrap_replicates);
  const double nu = EffectiveDof(reference.covariance, share_dof, test_cov, share_dof);
  MonitorResult result;
  result.dof = p;
  result.covariance_dof = nu;
  result.chi2 = zeta.dot(ldlt.solve(zeta)) * (nu - p + 1) / nu;
  result.residual = zeta;
  result.covariance = cov * nu / (nu - p + 1);
  result.p_value = MonitorPValue(result.chi2, p, nu);
  result.threshold = MonitorThreshold(p, nu, options.false_alarm);
  result.alarm = result.chi2 > result.threshold;
  result.false_alarm = options.false_alarm;
  return result;
}

// The changes ln(1 + change) of one part on which ChangeModel holds the model's
// subspace: -2.3 (-90 %) to 0.4 (+49 %) in steps of 0.1 (eq. 9.8).
std::vector<double> LogChangeGrid() {
  std::vector<double> grid;
  for (int k = -23; k <= 4; ++k) grid.push_back(0.1 * k);
  return grid;
}

bool SameGeometry(const MonitorReference& reference, const ChangeModel& model) {
  return reference.block_rows == model.block_rows &&
         reference.first_lag == model.first_lag &&
         reference.sample_rate == model.sample_rate &&
         reference.recording_rate == model.recording_rate &&
         reference.band_low_hz == model.band_low_hz &&
         reference.band_high_hz == model.band_high_hz &&
         static_cast<int>(reference.channels.size()) == model.channels &&
         reference.subspace.cols() == model.order;
}

// The model's residual d_j(δ_k) = vec(S' (P(δ_k) - P(0)) U1) of eq. 9.7 for `part` at
// the grid's node k, S'U1-sized.
Eigen::VectorXd CurvePoint(const MonitorReference& reference, const ChangeModel& model,
                           int part, int node) {
  const Eigen::MatrixXd dz = reference.null_space.transpose() *
                             (model.projectors[part][node] - model.nominal) *
                             reference.subspace;
  return Eigen::Map<const Eigen::VectorXd>(dz.data(), dz.size());
}

// The location tests' problem in whitened coordinates (Σ = L L'): z = L^-1 zeta and
// each part's curve L^-1 d_j(δ_k) of eq. 9.7, one S'U1-sized column per grid node.
struct WhitenedLocation {
  Eigen::VectorXd z;
  std::vector<Eigen::MatrixXd> curves;
  int zero = 0;  // the grid's node of no change
};

WhitenedLocation Whiten(const MonitorReference& reference, const MonitorResult& result,
                        const ChangeModel& model) {
  const Eigen::LLT<Eigen::MatrixXd> llt(result.covariance);
  if (llt.info() != Eigen::Success) {
    ThrowComputation(fmt::format(
        "the test's covariance against the reference {} is not positive definite: no "
        "location test",
        reference.source));
  }
  const std::vector<double>& grid = model.log_changes;
  WhitenedLocation w;
  w.zero = static_cast<int>(std::find(grid.begin(), grid.end(), 0.0) - grid.begin());
  if (w.zero == 0 || w.zero + 1 >= static_cast<int>(grid.size())) {
    ThrowBadInput("the change model's grid has no node on each side of no change");
  }
  w.z = llt.matrixL().solve(result.residual);
  const int nodes = static_cast<int>(grid.size());
  for (size_t j = 0; j < model.parts.size(); ++j) {
    Eigen::MatrixXd d(w.z.size(), nodes);
    for (int k = 0; k < nodes; ++k) d.col(k) = CurvePoint(reference, model, j, k);
    w.curves.push_back(llt.matrixL().solve(d));
  }
  return w;
}

// The point of the piecewise-linear curve c (columns at the grid's nodes) nearest to
// r; writes its δ.
Eigen::VectorXd NearestOnCurve(const Eigen::VectorXd& r, const Eigen::MatrixXd& c,
                               const std::vector<double>& grid, double* delta) {
  double best = std::numeric_limits<double>::infinity();
  Eigen::VectorXd point;
  for (Eigen::Index k = 0; k + 1 < c.cols(); ++k) {
    const Eigen::VectorXd step = c.col(k + 1) - c.col(k), from = r - c.col(k);
    const double length = step.squaredNorm();
    const double t = length > 0 ? std::clamp(step.dot(from) / length, 0.0, 1.0) : 0.0;
    const double q = (from - t * step).squaredNorm();
    if (q < best) {
      best = q;
      point = c.col(k) + t * step;
      *delta = grid[k] + t * (grid[k + 1] - grid[k]);
    }
  }
  return point;
}

// Coordinate descent on |z - Σ_j c_j(δ_j)|² over the parts marked free, from the
// changes and curve points given (the others stay), until a sweep lowers it by less
// than 1e-12 of it or after kMaxSweeps; returns the minimum.
constexpr int kMaxSweeps = 500;
double FitAlongCurves(const Eigen::VectorXd& z, const std::vector<Eigen::MatrixXd>& c,
                      const std::vector<double>& grid, const std::vector<bool>& free,
                      std::vector<double>* delta, std::vector<Eigen::VectorXd>* points) {
  Eigen::VectorXd left = z;
  for (const Eigen::VectorXd& p : *points) left -= p;
  double previous = left.squaredNorm();
  for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
    for (size_t j = 0; j < c.size(); ++j) {
      if (!free[j]) continue;
      left += (*points)[j];
      (*points)[j] = NearestOnCurve(left, c[j], grid, &(*delta)[j]);
      left -= (*points)[j];
    }
    const double now = left.squaredNorm();
    if (previous - now <= 1e-12 * (1 + now)) return now;
    previous = now;
  }
  return previous;
}

// eq. 9.8 for every part: |z|² less what is left of it at the part's best point on its
// curve.
std::vector<PartSensitivity> SensitivityTests(const WhitenedLocation& w,
                                              const ChangeModel& model) {
  std::vector<PartSensitivity> parts;
  for (size_t j = 0; j < w.curves.size(); ++j) {
    double log_change = 0;
    const Eigen::VectorXd point =
        NearestOnCurve(w.z, w.curves[j], model.log_changes, &log_change);
    PartSensitivity part;
    part.part = model.parts[j];
    part.chi2 = std::max(0.0, w.z.squaredNorm() - (w.z - point).squaredNorm());
    part.change = std::expm1(log_change);
    parts.push_back(part);
  }
  return parts;
}

// Below this share of its information that the others cannot mimic (eq. 9.10b), a part
// is taken as inseparable from them: its statistic would be rounding.
constexpr double kMinSeparability = 1e-6;

// Each part's separability F*_jj / F_jj (eq. 9.10b) from the whitened sensitivities
// a_j = L^-1 d_j'(0), central differences over the grid's nodes next to 0 (δ = ±0.1):
// |a*_j|² / |a_j|², a*_j = a_j - A_-j A_-j^+ a_j the part of a_j that the other
// columns cannot reproduce.
std::vector<double> Separabilities(const std::vector<Eigen::MatrixXd>& c,
                                   const std::vector<double>& grid, int zero) {
  const Eigen::Index n = static_cast<Eigen::Index>(c.size());
  Eigen::MatrixXd a(c[0].rows(), n);
  for (Eigen::Index j = 0; j < n; ++j) {
    a.col(j) =
        (c[j].col(zero + 1) - c[j].col(zero - 1)) / (grid[zero + 1] - grid[zero - 1]);
  }
  std::vector<double> separability;
  for (Eigen::Index j = 0; j < n; ++j) {
    Eigen::MatrixXd others(a.rows(), n - 1);
    others << a.leftCols(j), a.rightCols(n - 1 - j);
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(others);
    const double own = (a.col(j) - others * cod.solve(a.col(j))).squaredNorm();
    const double whole = a.col(j).squaredNorm();
    separability.push_back(whole > 0 ? std::min(1.0, own / whole) : 0.0);
  }
  return separability;
}

// eq. 9.10 for every part: what the other parts' changes along their curves leave of
// |z|², less what they and part j's leave, the second fit started from the first.
std::vector<PartSensitivity> MinMaxTests(const WhitenedLocation& w,
                                         const ChangeModel& model) {
  const std::vector<Eigen::MatrixXd>& c = w.curves;
  const std::vector<double>& grid = model.log_changes;
  const std::vector<double> separability = Separabilities(c, grid, w.zero);
  std::vector<PartSensitivity> parts;
  for (size_t j = 0; j < c.size(); ++j) {
    PartSensitivity part;
    part.part = model.parts[j];
    part.separability = separability[j];
    if (part.separability > kMinSeparability) {
      // From no change, where every curve is at zero.
      std::vector<double> delta(c.size(), 0.0);
      std::vector<Eigen::VectorXd> points(c.size(), Eigen::VectorXd::Zero(w.z.size()));
      std::vector<bool> free(c.size(), true);
      free[j] = false;
      const double without = FitAlongCurves(w.z, c, grid, free, &delta, &points);
      free[j] = true;
      const double with = FitAlongCurves(w.z, c, grid, free, &delta, &points);
      part.chi2 = std::max(0.0, without - with);
      part.change = std::expm1(delta[j]);
    }
    parts.push_back(part);
  }
  return parts;
}

void CheckResultOf(const MonitorReference& reference, const MonitorResult& result) {
  const Eigen::Index p = reference.null_space.cols() * reference.subspace.cols();
  if (result.residual.size() != p || result.covariance.rows() != p ||
      result.covariance.cols() != p) {
    ThrowBadInput(
        fmt::format("the test result has {} residuals, the reference {} gives "
                    "{}: it is not a result of this reference",
                    result.residual.size(), reference.source, p));
  }
}

// A random road at `speed`, m/s (eq. 9.6): standing, each wheel its own input; above,
// two tracks, the rear wheels following the front ones after wheelbase / speed.
RoadOptions RoadAt(double speed) {
  if (!(speed >= 0 && std::isfinite(speed))) {
    ThrowBadInput(fmt::format("speed must be a finite speed >= 0 m/s, got {}", speed));
  }
  RoadOptions road;
  road.speed = speed;
  return road;
}

void CheckModelInputs(const MonitorReference& reference, const Vehicle& nominal,
                      const SensorLayout& layout) {
  std::string error;
  if (!nominal.IsValid(&error)) ThrowBadInput("invalid vehicle: " + error);
  if (layout.size() != static_cast<int>(reference.channels.size())) {
    ThrowBadInput(fmt::format("the layout has {} sensors, the reference {} channels",
                              layout.size(), reference.channels.size()));
  }
  if (!(reference.recording_rate >= reference.sample_rate && reference.sample_rate > 0)) {
    ThrowBadInput(fmt::format("the reference {} has no recording and analysed rates",
                              reference.source));
  }
}

}  // namespace

ChangeModel MakeChangeModel(const MonitorReference& reference, const Vehicle& nominal,
                            const SensorLayout& layout, double speed) {
  CheckModelInputs(reference, nominal, layout);
  const RoadOptions road = RoadAt(speed);
  ChangeModel model;
  model.speed = speed;
  model.sample_rate = reference.sample_rate;
  model.recording_rate = reference.recording_rate;
  model.band_low_hz = reference.band_low_hz;
  model.band_high_hz = reference.band_high_hz;
  model.block_rows = reference.block_rows;
  model.first_lag = reference.first_lag;
  model.channels = layout.size();
  model.order = static_cast<int>(reference.subspace.cols());
  model.nominal = internal::ModelProjector(nominal, layout, road, reference, model.order);
  model.log_changes = LogChangeGrid();
  const int nodes = static_cast<int>(model.log_changes.size());
  std::vector<problems::FreeParameter> parts;
  for (bool damper : {false, true}) {
    for (Corner c : kAllCorners) {
      parts.push_back({damper ? problems::ParameterKind::kDamperCoefficient
                              : problems::ParameterKind::kSpringStiffness,
                       c});
      model.parts.push_back(parts.back().Name());
    }
  }
  model.projectors.assign(parts.size(), std::vector<Eigen::MatrixXd>(nodes));
  internal::ParallelFor(static_cast<int>(parts.size()) * nodes, [&](int task) {
    const problems::FreeParameter& part = parts[task / nodes];
    const double delta = model.log_changes[task % nodes];
    Vehicle v = nominal;
    part.Set(part.Get(nominal) * std::exp(delta), &v);
    model.projectors[task / nodes][task % nodes] =
        delta == 0 ? model.nominal
                   : internal::ModelProjector(v, layout, road, reference, model.order);
  });
  return model;
}

ChangeLocation LocateChange(const MonitorReference& reference,
                            const MonitorResult& result, const ChangeModel& model,
                            LocationTest test, AlarmSide side) {
  ChangeLocation location;
  location.test = test;
  location.side = side;
  location.parts = internal::LocationStatistics(reference, result, model, test);
  // The min-max test fits the other parts' directions too (eq. 9.14).
  const int parts = static_cast<int>(location.parts.size());
  const int free_directions =
      test == LocationTest::kMinMax ? std::min(parts - 1, result.dof - 1) : 0;
  for (PartSensitivity& part : location.parts) {
    part.p_value =
        LocationPValue(part.chi2, result.dof, result.covariance_dof, free_directions);
  }
  location.threshold =
      DirectionalThreshold(result.dof, result.covariance_dof, result.false_alarm, parts,
                           side, free_directions);
  // The parts come by decreasing chi2: the first of the side's is its largest.
  const auto first = std::find_if(location.parts.begin(), location.parts.end(),
                                  [side](const PartSensitivity& p) {
                                    return side == AlarmSide::kEither || p.change < 0;
                                  });
  location.alarm = first != location.parts.end() && first->chi2 > location.threshold;
  if (location.alarm) {
    location.points_to = first->part;
  } else if (result.alarm) {
    location.points_to = location.parts.front().part;
  }
  return location;
}

ChangeLocation LocateChange(const MonitorReference& reference,
                            const MonitorResult& result, const Vehicle& nominal,
                            const SensorLayout& layout, double speed, LocationTest test,
                            AlarmSide side) {
  CheckResultOf(reference, result);
  return LocateChange(reference, result,
                      MakeChangeModel(reference, nominal, layout, speed), test, side);
}

Eigen::VectorXd SpeedShift(const MonitorReference& reference, const Vehicle& nominal,
                           const SensorLayout& layout, double reference_speed,
                           double test_speed) {
  CheckModelInputs(reference, nominal, layout);
  const int order = static_cast<int>(reference.subspace.cols());
  const Eigen::MatrixXd shift =
      reference.null_space.transpose() *
      (internal::ModelProjector(nominal, layout, RoadAt(test_speed), reference, order) -
       internal::ModelProjector(nominal, layout, RoadAt(reference_speed), reference,
                                order)) *
      reference.subspace;
  return Eigen::Map<const Eigen::VectorXd>(shift.data(), shift.size());
}

MonitorResult ShiftResidual(const MonitorResult& result, const Eigen::VectorXd& shift) {
  if (shift.size() != result.residual.size()) {
    ThrowBadInput(fmt::format("a shift of {} residuals for a test result of {}",
                              shift.size(), result.residual.size()));
  }
  MonitorResult shifted = result;
  shifted.residual = result.residual - shift;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(result.covariance);
  shifted.chi2 = shifted.residual.dot(ldlt.solve(shifted.residual));
  shifted.p_value = MonitorPValue(shifted.chi2, shifted.dof, shifted.covariance_dof);
  shifted.alarm = shifted.chi2 > shifted.threshold;
  return shifted;
}

MonitorOptions RideBandMonitorOptions() {
  MonitorOptions options;
  options.band_high_hz = 20;
  options.order = 8;
  options.null_vectors = 4;
  options.block_rows = 10;
  // Its order sits between singular values 0.281 and 0.246 of the first standing, where
  // the resampled subspaces turn further than the record's own does: the bootstrap
  // overstates the scatter and leaves the test far too cautious (docs/monitor.md §5).
  options.covariance = CovarianceMethod::kFirstOrder;
  return options;
}

bool MonitorOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (!IsValidBand(band_low_hz, band_high_hz, error)) return false;
  if (block_rows < 0 || first_lag < 1 || order < 1 || null_vectors < 1 || blocks < 10) {
    return fail(
        "block rows >= 0 (0 = auto), first lag >= 1, order >= 1, null vectors >= 1 and "
        "blocks >= 10");
  }
  if (order * null_vectors >= blocks) {
    return fail(fmt::format("order x null vectors ({}) must be below the blocks ({})",
                            order * null_vectors, blocks));
  }
  if (!(false_alarm > 0 && false_alarm < 0.5))
    return fail("false_alarm must be in (0, 0.5)");
  if (covariance == CovarianceMethod::kBootstrap &&
      (bootstrap_replicates < 100 || bootstrap_replicates > 100000)) {
    return fail(fmt::format("bootstrap replicates must be in 100 .. 100000, got {}",
                            bootstrap_replicates));
  }
  return recording.IsValid(error);
}

const char* CovarianceMethodName(CovarianceMethod method) {
  return method == CovarianceMethod::kBootstrap ? "bootstrap" : "first-order";
}

bool ParseCovarianceMethod(const std::string& name, CovarianceMethod* method) {
  for (CovarianceMethod m :
       {CovarianceMethod::kBootstrap, CovarianceMethod::kFirstOrder}) {
    if (name == CovarianceMethodName(m)) {
      *method = m;
      return true;
    }
  }
  return false;
}

const char* AlarmSideName(AlarmSide side) {
  return side == AlarmSide::kLoss ? "loss" : "either";
}

bool ParseAlarmSide(const std::string& name, AlarmSide* side) {
  for (AlarmSide s : {AlarmSide::kLoss, AlarmSide::kEither}) {
    if (name == AlarmSideName(s)) {
      *side = s;
      return true;
    }
  }
  return false;
}

double ChiSquareUpperTail(double x, int dof) { return UpperGamma(0.5 * dof, 0.5 * x); }

double MonitorPValue(double chi2, int dof, double covariance_dof) {
  if (!(covariance_dof > dof - 1)) {
    ThrowBadInput(fmt::format("the covariance's {} degrees of freedom are too few for {}",
                              covariance_dof, dof));
  }
  if (!(chi2 > 0)) return 1;
  // chi2 = p F with F ~ F(p, m), m = nu - p + 1: P(F >= f) = I_{m / (m + p f)}(m/2, p/2).
  const double m = covariance_dof - dof + 1;
  return IncompleteBeta(0.5 * m, 0.5 * dof, m / (m + chi2));
}

double MonitorThreshold(int dof, double covariance_dof, double false_alarm) {
  if (!(false_alarm > 0 && false_alarm < 1)) {
    ThrowBadInput(
        fmt::format("a false-alarm rate must be in (0, 1), got {}", false_alarm));
  }
  double lo = 0, hi = 10.0 * dof + 100;
  while (MonitorPValue(hi, dof, covariance_dof) > false_alarm) hi *= 2;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (MonitorPValue(mid, dof, covariance_dof) > false_alarm ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double LocationPValue(double chi2, int dof, double covariance_dof, int free_directions) {
  if (!(dof >= 1 && free_directions >= 0 && free_directions < dof &&
        covariance_dof > dof - 1)) {
    ThrowBadInput(fmt::format(
        "a location statistic needs 0 <= free directions < dof and more than dof - 1 "
        "degrees of freedom of its covariance, got {}, {} and {}",
        free_directions, dof, covariance_dof));
  }
  if (!(chi2 > 0)) return 1;
  const double nu = covariance_dof;
  const int left = dof - free_directions;  // p'
  const double m = nu - dof + 1, m_left = nu - left + 1;
  // The statistic over m / m' is F(1, m') / (1 - b); P(F(1, m') >= y) is MonitorPValue
  // with nu = m'.
  const double scaled = chi2 * m_left / m;
  const int q = left - 1;
  if (q == 0) return MonitorPValue(scaled, 1, m_left);
  // The mean over b ~ Beta(a, c), a = q / 2, c = n / 2, n = nu - q + 1, in its logit
  // y = ln(b / (1 - b)), whose density b^a (1 - b)^c / B(a, c) is smooth and unimodal at
  // ln(a / c) however concentrated b is; composite Simpson over the mode ± 12 of its
  // widths, with room for the tails' exponential decay, exp(a y) and exp(-c y), to
  // e^-40.
  constexpr int kIntervals = 512;
  const double a = 0.5 * q, c = 0.5 * (nu - q + 1);
  const double log_beta = std::lgamma(a) + std::lgamma(c) - std::lgamma(a + c);
  const double mode = std::log(a / c), width = std::sqrt(1 / a + 1 / c);
  const double low = mode - 12 * width - 40 / a, high = mode + 12 * width + 40 / c;
  const double step = (high - low) / kIntervals;
  double sum = 0;
  for (int k = 0; k <= kIntervals; ++k) {
    const double y = low + k * step;
    // ln b and ln(1 - b) without cancellation.
    const double log_b = -std::log1p(std::exp(-y)), log_rest = -std::log1p(std::exp(y));
    const double density = std::exp(a * log_b + c * log_rest - log_beta);
    const double weight = k == 0 || k == kIntervals ? 1 : (k % 2 == 1 ? 4 : 2);
    sum += weight * density * MonitorPValue(scaled * std::exp(log_rest), 1, m_left);
  }
  return std::clamp(sum * step / 3, 0.0, 1.0);
}

double DirectionalThreshold(int dof, double covariance_dof, double false_alarm, int parts,
                            AlarmSide side, int free_directions) {
  if (!(false_alarm > 0 && false_alarm < 1) || parts < 1) {
    ThrowBadInput(
        fmt::format("a directional alarm needs a false-alarm rate in (0, 1) and a part, "
                    "got {} and {}",
                    false_alarm, parts));
  }
  // Šidák's level for each part (eq. 9.15), twice it for losses alone (eq. 9.15b).
  const double per_part =
      -std::expm1(std::log1p(-false_alarm) / parts) * (side == AlarmSide::kLoss ? 2 : 1);
  if (per_part >= 1) return 0;  // every statistic alarms: the rate asked is that high
  // Regula falsi (the Illinois variant) on ln P(x) - ln level, which is nearly linear
  // in x, from a bracket widened until it holds the level.
  auto excess = [&](double x) {
    const double tail = LocationPValue(x, dof, covariance_dof, free_directions);
    return std::log(std::max(tail, 1e-300)) - std::log(per_part);
  };
  double lo = 1, hi = 30;
  double f_lo = excess(lo), f_hi = excess(hi);
  while (f_lo <= 0) f_lo = excess(lo *= 0.5);
  while (f_hi > 0) f_hi = excess(hi *= 2);
  int last_moved = 0;  // the end moved last: 1 lo, -1 hi
  for (int k = 0; k < 100 && hi - lo > 1e-10 * hi; ++k) {
    const double x = hi - f_hi * (hi - lo) / (f_hi - f_lo), f = excess(x);
    if (f > 0) {
      lo = x;
      f_lo = f;
      if (last_moved == 1) f_hi *= 0.5;
      last_moved = 1;
    } else {
      hi = x;
      f_hi = f;
      if (last_moved == -1) f_lo *= 0.5;
      last_moved = -1;
    }
    if (f == 0) return x;
  }
  return 0.5 * (lo + hi);
}

double ShareDegreesOfFreedom(const MonitorReference& reference) {
  if (reference.blocks < 2) {
    ThrowBadInput(fmt::format("the reference {} has {} data blocks", reference.source,
                              reference.blocks));
  }
  return ShareDof(reference.covariance_method, reference.blocks,
                  reference.bootstrap_replicates);
}

MonitorReference BuildMonitorReference(const std::string& path,
                                       const MonitorOptions& options) {
  const RecordingInfo info = ScanRecording(path, options.recording);
  return Reference(info, options, FileStream(info));
}

MonitorReference BuildMonitorReference(const Eigen::Ref<const Eigen::MatrixXd>& data,
                                       const RecordingInfo& info,
                                       const MonitorOptions& options) {
  return Reference(info, options, MemoryStream(data));
}

MonitorResult TestRecording(const MonitorReference& reference, const std::string& path,
                            const MonitorOptions& options) {
  const RecordingInfo info = ScanRecording(path, options.recording);
  return Test(reference, info, options, FileStream(info));
}

MonitorResult TestRecording(const MonitorReference& reference,
                            const Eigen::Ref<const Eigen::MatrixXd>& data,
                            const RecordingInfo& info, const MonitorOptions& options) {
  return Test(reference, info, options, MemoryStream(data));
}

namespace {

// The test's JSON object of WriteMonitorJson.
nlohmann::ordered_json MonitorJson(const MonitorResult& result,
                                   const ChangeLocation* location) {
  nlohmann::ordered_json doc = {{"chi2", result.chi2},
                                {"dof", result.dof},
                                {"covariance_dof", result.covariance_dof},
                                {"p_value", result.p_value},
                                {"threshold", result.threshold},
                                {"alarm", result.alarm}};
  if (location != nullptr) {
    const bool min_max = location->test == LocationTest::kMinMax;
    doc["location_test"] = min_max ? "min-max" : "sensitivity";
    doc["directional_side"] = AlarmSideName(location->side);
    doc["directional_threshold"] = location->threshold;
    doc["directional_alarm"] = location->alarm;
    doc["points_to"] = location->points_to.empty()
                           ? nlohmann::ordered_json()
                           : nlohmann::ordered_json(location->points_to);
    doc["sensitivity"] = nlohmann::ordered_json::array();
    for (const PartSensitivity& part : location->parts) {
      nlohmann::ordered_json entry = {{"part", part.part},
                                      {"chi2", part.chi2},
                                      {"p_value", part.p_value},
                                      {"change", part.change}};
      if (min_max) entry["separability"] = part.separability;
      doc["sensitivity"].push_back(entry);
    }
  }
  return doc;
}

}  // namespace

void WriteMonitorJson(const std::string& path, const MonitorResult& result,
                      const ChangeLocation* location) {
  internal::WriteTextFileAtomically(path, MonitorJson(result, location).dump(2) + "\n");
}

double JointFalseAlarm(double false_alarm, int tests) {
  if (!(false_alarm > 0 && false_alarm < 1) || tests < 1) {
    ThrowBadInput(fmt::format(
        "joint tests need a false-alarm rate in (0, 1) and a test, got {} and {}",
        false_alarm, tests));
  }
  return tests == 1 ? false_alarm : -std::expm1(std::log1p(-false_alarm) / tests);
}

namespace {

// The p-value of the part a location names.
double NamedPartPValue(const ChangeLocation& location) {
  for (const PartSensitivity& part : location.parts) {
    if (part.part == location.points_to) return part.p_value;
  }
  return 1;
}

}  // namespace

JointMonitorResult CombineTests(std::vector<int> orders, std::vector<MonitorResult> tests,
                                std::vector<ChangeLocation> locations) {
  if (tests.empty() || orders.size() != tests.size() ||
      !(locations.empty() || locations.size() == tests.size())) {
    ThrowBadInput(fmt::format(
        "joint tests need one order and none or one location per test, got {} tests, {} "
        "orders and {} locations",
        tests.size(), orders.size(), locations.size()));
  }
  JointMonitorResult joint;
  joint.orders = std::move(orders);
  joint.tests = std::move(tests);
  joint.locations = std::move(locations);
  size_t smallest_p = 0;
  for (size_t t = 0; t < joint.tests.size(); ++t) {
    joint.alarm = joint.alarm || joint.tests[t].alarm;
    if (joint.tests[t].p_value < joint.tests[smallest_p].p_value) smallest_p = t;
  }
  const ChangeLocation* named = nullptr;
  for (const ChangeLocation& location : joint.locations) {
    if (!location.alarm) continue;
    joint.directional_alarm = true;
    if (named == nullptr || NamedPartPValue(location) < NamedPartPValue(*named))
      named = &location;
  }
  if (named == nullptr && joint.alarm && !joint.locations.empty())
    named = &joint.locations[smallest_p];
  if (named != nullptr) joint.points_to = named->points_to;
  return joint;
}

void WriteJointMonitorJson(const std::string& path, const JointMonitorResult& joint) {
  nlohmann::ordered_json doc = {{"alarm", joint.alarm}};
  if (!joint.locations.empty()) {
    doc["directional_alarm"] = joint.directional_alarm;
    doc["points_to"] = joint.points_to.empty() ? nlohmann::ordered_json()
                                               : nlohmann::ordered_json(joint.points_to);
  }
  doc["tests"] = nlohmann::ordered_json::array();
  for (size_t t = 0; t < joint.tests.size(); ++t) {
    nlohmann::ordered_json test = {{"order", joint.orders[t]}};
    test.update(MonitorJson(joint.tests[t],
                            joint.locations.empty() ? nullptr : &joint.locations[t]));
    doc["tests"].push_back(test);
  }
  internal::WriteTextFileAtomically(path, doc.dump(2) + "\n");
}

namespace internal {

Eigen::MatrixXd ModelHankel(const Vehicle& vehicle, const SensorLayout& layout,
                            const RoadOptions& road, const MonitorReference& reference) {
  Conditioning conditioning;
  conditioning.recording_rate = reference.recording_rate;
  conditioning.filter_order = kFilterOrder;
  conditioning.factor =
      static_cast<int>(std::lround(reference.recording_rate / reference.sample_rate));
  if (conditioning.factor > 1) {
    conditioning.cutoff_hz = AntiAliasCutoff(reference.recording_rate,
                                             reference.band_high_hz, conditioning.factor);
  }
  const std::vector<Eigen::MatrixXd> lags =
      ModelLagCorrelations(vehicle, layout, road, conditioning,
                           2 * reference.block_rows - 2 + reference.first_lag);
  return Hankel([&](int k) { return lags[k]; }, layout.size(), reference.block_rows,
                reference.first_lag);
}

std::vector<PartSensitivity> LocationStatistics(const MonitorReference& reference,
                                                const MonitorResult& result,
                                                const ChangeModel& model,
                                                LocationTest test) {
  if (!SameGeometry(reference, model)) {
    ThrowBadInput(fmt::format(
        "the change model was made for another band or Hankel geometry than the "
        "reference {}",
        reference.source));
  }
  CheckResultOf(reference, result);
  const WhitenedLocation w = Whiten(reference, result, model);
  std::vector<PartSensitivity> parts =
      test == LocationTest::kMinMax ? MinMaxTests(w, model) : SensitivityTests(w, model);
  std::sort(
      parts.begin(), parts.end(),
      [](const PartSensitivity& a, const PartSensitivity& b) { return a.chi2 > b.chi2; });
  return parts;
}

Eigen::MatrixXd ModelProjector(const Vehicle& vehicle, const SensorLayout& layout,
                               const RoadOptions& road, const MonitorReference& reference,
                               int order) {
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(
      ModelHankel(vehicle, layout, road, reference), Eigen::ComputeThinU);
  const Eigen::MatrixXd u1 = svd.matrixU().leftCols(order);
  return u1 * u1.transpose();
}

}  // namespace internal
}  // namespace suspcal
