#include "suspcal/monitor/subspace_test.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <utility>

#include "internal/parallel.h"
#include "monitor/internal/hankel.h"
#include "suspcal/error.h"
#include "suspcal/monitor/distributions.h"
#include "suspcal/recording/correlation.h"
#include "suspcal/recording/preprocessing.h"

namespace suspcal {
namespace {

using internal::Hankel;
using internal::kFilterOrder;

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

// Conditions the record like identification (docs/identification.md §1) for the
// monitor's band and accumulates the block correlations.
Analysis Analyse(
    const RecordingInfo& info, const MonitorOptions& options,
    const std::function<void(
        const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>&)>& stream) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("monitor options: " + error);
  const int channels = static_cast<int>(info.channels.size());
  const int factor = DecimationFactor(info.sample_rate_hz, options.band_high_hz);
  const double rate = info.sample_rate_hz / factor;
  Analysis a;
  a.rate = rate;
  a.block_rows = options.block_rows > 0
                     ? options.block_rows
                     : static_cast<int>(std::ceil(rate / (2 * options.band_low_hz)));
  if (options.order + options.null_vectors > a.block_rows * channels) {
    ThrowBadInput(fmt::format(
        "--order {} plus --null-vectors {} exceed the {} rows of the Hankel matrix "
        "({} channels x {} block rows): lower them, or raise --block-rows",
        options.order, options.null_vectors, a.block_rows * channels, channels,
        a.block_rows));
  }
  const std::int64_t samples = (info.samples - 1) / factor + 1;
  const std::int64_t needed =
      static_cast<std::int64_t>(options.blocks) * kSamplesPerBlockRow * a.block_rows;
  if (samples < needed) {
    const int fewest = std::max(10, options.order * options.null_vectors + 1);
    ThrowBadInput(fmt::format(
        "{}: too short for the test: {:.0f} s ({} samples at {:g} Hz after decimation); "
        "--blocks {} of {} block rows need {:.0f} s. Record at least that long, or "
        "lower --blocks (at least {}, above --order x --null-vectors: {:.0f} s) or "
        "--block-rows (set by --band's low edge otherwise), at the cost of a less "
        "certain covariance",
        info.path, samples / rate, samples, rate, options.blocks, a.block_rows,
        needed / rate, fewest,
        static_cast<double>(fewest) * kSamplesPerBlockRow * a.block_rows / rate));
  }
  Decimator decimator(
      channels, info.sample_rate_hz,
      factor > 1 ? AntiAliasCutoff(info.sample_rate_hz, options.band_high_hz, factor) : 0.0,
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
  if (std::abs(rate - reference.sample_rate_hz) > 1e-9 * rate) {
    ThrowBadInput(fmt::format("{} is analysed at {:g} Hz, the reference {} at {:g} Hz",
                              info.path, rate, reference.source, reference.sample_rate_hz));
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
  r.sample_rate_hz = a.rate;
  r.recording_rate_hz = info.sample_rate_hz;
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

}  // namespace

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
    return fail(fmt::format(
        "--block-rows must be >= 0 (0 = auto), --first-lag >= 1, --order >= 1, "
        "--null-vectors >= 1 and --blocks >= 10; got {}, {}, {}, {}, {}",
        block_rows, first_lag, order, null_vectors, blocks));
  }
  if (order * null_vectors >= blocks) {
    return fail(fmt::format(
        "--order x --null-vectors ({} x {} = {}) must be below --blocks ({}): the "
        "residual's covariance is estimated from the blocks",
        order, null_vectors, order * null_vectors, blocks));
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

}  // namespace suspcal
