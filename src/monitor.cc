#include "suspcal/monitor.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <functional>

#include "internal/json_io.h"
#include "problems/modal_residual.h"
#include "suspcal/correlation.h"
#include "suspcal/error.h"
#include "suspcal/modal.h"
#include "suspcal/preprocessing.h"

namespace suspcal {
namespace {

constexpr int kFilterOrder = 8;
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
  r.band_low_hz = options.band_low_hz;
  r.band_high_hz = options.band_high_hz;
  r.block_rows = a.block_rows;
  r.first_lag = options.first_lag;
  r.subspace = svd.matrixU().leftCols(options.order);
  r.null_space = svd.matrixU().middleCols(options.order, options.null_vectors);
  r.covariance = ResidualCovariance(a, svd, options.order, r.null_space, r.subspace);
  return r;
}

MonitorResult Test(const MonitorReference& reference, const RecordingInfo& info,
                   const MonitorOptions& options, const Stream& stream) {
  MonitorOptions same = options;
  same.block_rows = reference.block_rows;
  same.first_lag = reference.first_lag;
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
  const Eigen::MatrixXd cov =
      reference.covariance +
      ResidualCovariance(a, svd, n, reference.null_space, reference.subspace);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(cov);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0).all()) {
    ThrowComputation(
        "the covariance of the test residual is singular: the record is too "
        "short or the order too high for the blocks");
  }
  // Hotelling's T² with a covariance estimated from about 2 n_b blocks, scaled to an
  // approximately chi²(p) statistic (eq. 9.5).
  const int p = static_cast<int>(zeta.size());
  const double nu = 2.0 * options.blocks - 2;
  MonitorResult result;
  result.dof = p;
  result.chi2 = zeta.dot(ldlt.solve(zeta)) * (nu - p + 1) / nu;
  result.residual = zeta;
  result.covariance = cov * nu / (nu - p + 1);
  result.p_value = ChiSquareUpperTail(result.chi2, p);
  double lo = 0, hi = 10.0 * p + 100;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (ChiSquareUpperTail(mid, p) > options.false_alarm ? lo : hi) = mid;
  }
  result.threshold = 0.5 * (lo + hi);
  result.alarm = result.chi2 > result.threshold;
  return result;
}

// The real columns of the model's observability matrix in the reference's band
// (eq. 9.6): block row r of O is Phi Lambda^r, Phi the shapes at the sensors of the
// modes whose frequency lies in the band and Lambda their poles at the analysed rate,
// split into real and imaginary columns.
std::vector<Eigen::VectorXd> ModelObservability(const Vehicle& vehicle,
                                                const SensorLayout& layout,
                                                const MonitorReference& reference) {
  const int l = layout.size();
  const int block_rows = reference.block_rows;
  const double rate = reference.sample_rate;
  std::vector<Eigen::VectorXd> columns;
  for (const Mode& m : ComputeModes(vehicle, layout)) {
    if (m.frequency_hz < reference.band_low_hz || m.frequency_hz > reference.band_high_hz)
      continue;
    const std::complex<double> z = std::exp(m.eigenvalue / rate);
    Eigen::VectorXcd o(block_rows * l);
    std::complex<double> power = 1;
    for (int r = 0; r < block_rows; ++r, power *= z)
      o.segment(r * l, l) = m.shape * power;
    columns.push_back(o.real());
    // An overdamped mode's pole is real and gives one column.
    if (o.imag().norm() > 1e-9 * o.real().norm()) columns.push_back(o.imag());
  }
  return columns;
}

// The projector on the span of ModelObservability's columns.
Eigen::MatrixXd ModelProjector(const Vehicle& vehicle, const SensorLayout& layout,
                               const MonitorReference& reference) {
  const std::vector<Eigen::VectorXd> columns =
      ModelObservability(vehicle, layout, reference);
  Eigen::MatrixXd basis(reference.block_rows * layout.size(),
                        static_cast<int>(columns.size()));
  for (size_t k = 0; k < columns.size(); ++k) basis.col(k) = columns[k];
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
  const Eigen::MatrixXd q =
      qr.householderQ() * Eigen::MatrixXd::Identity(basis.rows(), basis.cols());
  return q * q.transpose();
}

// The residual's sensitivity to ln(value) of each corner part (eq. 9.6), by central
// differences of the model's subspace.
Eigen::MatrixXd ResidualSensitivity(const MonitorReference& reference,
                                    const Vehicle& nominal, const SensorLayout& layout,
                                    std::vector<std::string>* names) {
  constexpr double kStep = 1e-3;  // in ln(value)
  const int p = static_cast<int>(reference.null_space.cols() * reference.subspace.cols());
  Eigen::MatrixXd jacobian(p, 2 * kNumCorners);
  int column = 0;
  for (bool damper : {false, true}) {
    for (Corner c : kAllCorners) {
      Eigen::MatrixXd dz =
          Eigen::MatrixXd::Zero(reference.null_space.cols(), reference.subspace.cols());
      const problems::FreeParameter part{damper
                                             ? problems::ParameterKind::kDamperCoefficient
                                             : problems::ParameterKind::kSpringStiffness,
                                         c};
      for (double sign : {1.0, -1.0}) {
        Vehicle v = nominal;
        part.Set(part.Get(nominal) * std::exp(sign * kStep), &v);
        dz += sign / (2 * kStep) * reference.null_space.transpose() *
              ModelProjector(v, layout, reference) * reference.subspace;
      }
      jacobian.col(column++) = Eigen::Map<const Eigen::VectorXd>(dz.data(), dz.size());
      names->push_back(part.Name());
    }
  }
  return jacobian;
}

}  // namespace

ChangeLocation LocateChange(const MonitorReference& reference,
                            const MonitorResult& result, const Vehicle& nominal,
                            const SensorLayout& layout) {
  std::string error;
  if (!nominal.IsValid(&error)) ThrowBadInput("invalid vehicle: " + error);
  if (layout.size() != static_cast<int>(reference.channels.size())) {
    ThrowBadInput(fmt::format("the layout has {} sensors, the reference {} channels",
                              layout.size(), reference.channels.size()));
  }
  const size_t model_order = ModelObservability(nominal, layout, reference).size();
  if (static_cast<Eigen::Index>(model_order) != reference.subspace.cols()) {
    ThrowBadInput(fmt::format(
        "the sensitivity test needs the order {} of the vehicle's modes in the band "
        "{:g}-{:g} Hz, the reference has {}",
        model_order, reference.band_low_hz, reference.band_high_hz,
        reference.subspace.cols()));
  }
  const Eigen::Index p = reference.null_space.cols() * reference.subspace.cols();
  if (result.residual.size() != p || result.covariance.rows() != p ||
      result.covariance.cols() != p) {
    ThrowBadInput(
        fmt::format("the test result has {} residuals, the reference {} gives "
                    "{}: it is not a result of this reference",
                    result.residual.size(), reference.source, p));
  }
  std::vector<std::string> names;
  const Eigen::MatrixXd j = ResidualSensitivity(reference, nominal, layout, &names);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(result.covariance);
  const Eigen::VectorXd weighted = ldlt.solve(result.residual);  // Sigma^-1 zeta
  const Eigen::MatrixXd weighted_j = ldlt.solve(j);              // Sigma^-1 J
  ChangeLocation location;
  for (int k = 0; k < j.cols(); ++k) {
    // eq. 9.7: t = (J' S^-1 zeta)² / (J' S^-1 J), the change J' S^-1 zeta / J' S^-1 J.
    const double information = j.col(k).dot(weighted_j.col(k));
    const double score = j.col(k).dot(weighted);
    PartSensitivity part;
    part.part = names[k];
    part.chi2 = information > 0 ? score * score / information : 0;
    part.p_value = ChiSquareUpperTail(part.chi2, 1);
    part.change = information > 0 ? std::expm1(score / information) : 0;
    location.parts.push_back(part);
  }
  std::sort(
      location.parts.begin(), location.parts.end(),
      [](const PartSensitivity& a, const PartSensitivity& b) { return a.chi2 > b.chi2; });
  if (result.alarm) location.points_to = location.parts.front().part;
  return location;
}

MonitorOptions RideBandMonitorOptions() {
  MonitorOptions options;
  options.band_high_hz = 20;
  options.order = 8;
  options.null_vectors = 4;
  options.block_rows = 10;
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
  return recording.IsValid(error);
}

double ChiSquareUpperTail(double x, int dof) { return UpperGamma(0.5 * dof, 0.5 * x); }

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

void WriteMonitorJson(const std::string& path, const MonitorResult& result,
                      const ChangeLocation* location) {
  nlohmann::ordered_json doc = {{"chi2", result.chi2},
                                {"dof", result.dof},
                                {"p_value", result.p_value},
                                {"threshold", result.threshold},
                                {"alarm", result.alarm}};
  if (location != nullptr) {
    doc["points_to"] = location->points_to.empty()
                           ? nlohmann::ordered_json()
                           : nlohmann::ordered_json(location->points_to);
    doc["sensitivity"] = nlohmann::ordered_json::array();
    for (const PartSensitivity& part : location->parts) {
      doc["sensitivity"].push_back({{"part", part.part},
                                    {"chi2", part.chi2},
                                    {"p_value", part.p_value},
                                    {"change", part.change}});
    }
  }
  internal::WriteTextFileAtomically(path, doc.dump(2) + "\n");
}

}  // namespace suspcal
