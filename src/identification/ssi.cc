// SSI over all orders, stabilisation, clustering, selection and uncertainty
// (docs/identification.md §3-§6).
#include "suspcal/identification/ssi.h"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "identification/internal/ssi_core.h"
#include "internal/parallel.h"
#include "internal/statistics.h"
#include "suspcal/error.h"

namespace suspcal {
namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kDegrees = 57.29577951308232;

// One pole of one order: its stabilisation-diagram entry plus what the later stages
// need.
struct Pole : StabilizationPole {
  std::complex<double> lambda;  // continuous, 1/s
  Eigen::VectorXcd shape;
  double mpd = 0;  // degrees
};

double Mac(const Eigen::VectorXcd& a, const Eigen::VectorXcd& b) {
  return internal::SquaredModulus(a.dot(b)) / (a.squaredNorm() * b.squaredNorm());
}

// Relative eigenvalue distance, shrunk for heavily damped poles whose estimates scatter
// in proportion to their bandwidth, plus shape distance (eq. 5.1).
double Distance(std::complex<double> lambda_p, const Eigen::VectorXcd& shape_p,
                std::complex<double> lambda_q, const Eigen::VectorXcd& shape_q,
                double damping_scale) {
  const double size_p = internal::Modulus(lambda_p), size_q = internal::Modulus(lambda_q);
  const double zeta = -0.5 * (lambda_p.real() / size_p + lambda_q.real() / size_q);
  return internal::Modulus(lambda_p - lambda_q) / std::max(size_p, size_q) /
             (1.0 + damping_scale * zeta) +
         1.0 - Mac(shape_p, shape_q);
}

double PoleDistance(const Pole& p, const Pole& q, double damping_scale) {
  return Distance(p.lambda, p.shape, q.lambda, q.shape, damping_scale);
}

Eigen::VectorXcd Normalize(const Eigen::VectorXcd& shape) {
  Eigen::Index largest = 0;
  shape.cwiseAbs().maxCoeff(&largest);
  return shape / shape(largest);
}

// The poles of one order (eq. 3.4), with the hard criteria applied (eq. 4.1). Only a
// pole within the band and damping limits gets a shape, MPC and MPD (NaN otherwise).
std::vector<Pole> PolesOfOrder(const internal::MultiOrderSystems& systems, int order,
                               double fs, const SsiOptions& options) {
  const internal::SystemEigenSolver eig(systems.At(order));
  std::vector<Pole> poles;
  // An order whose eigenvalues do not converge (a degenerate, noise-free subspace) just
  // contributes no poles to the diagram.
  if (!eig.converged()) return poles;
  for (Eigen::Index k = 0; k < order; ++k) {
    const std::complex<double> mu = eig.eigenvalues()(k);
    if (!(mu.imag() > 0)) continue;  // one of each conjugate pair; real poles do not ring
    Pole p;
    p.order = order;
    p.lambda = internal::ContinuousPole(mu, fs);
    p.frequency_hz = std::abs(p.lambda) / kTwoPi;
    p.damping_ratio = -p.lambda.real() / std::abs(p.lambda);
    p.mpc = p.mpd = NAN;
    const bool candidate =
        p.frequency_hz >= options.band_low_hz && p.frequency_hz <= options.band_high_hz &&
        p.damping_ratio >= options.min_damping && p.damping_ratio <= options.max_damping;
    if (candidate) {
      p.shape = Normalize(eig.Shape(k));
      p.mpc = ModalPhaseCollinearity(p.shape);
      p.mpd = MeanPhaseDeviation(p.shape);
      p.physical = p.mpc >= options.min_mpc && p.mpd <= options.max_mpd;
    }
    poles.push_back(std::move(p));
  }
  return poles;
}

// Stability of each physical pole against the nearest physical pole of the previous
// order (eq. 4.2).
void MarkStable(std::vector<std::vector<Pole>>* orders, const SsiOptions& options) {
  for (size_t o = 1; o < orders->size(); ++o) {
    for (Pole& p : (*orders)[o]) {
      if (p.shape.size() == 0) continue;  // outside the band or damping limits
      const Pole* nearest = nullptr;
      double nearest_distance = INFINITY;
      for (const Pole& q : (*orders)[o - 1]) {
        const double d = internal::SquaredModulus(p.lambda - q.lambda);
        if (q.physical && d < nearest_distance) {
          nearest = &q;
          nearest_distance = d;
        }
      }
      if (nearest == nullptr) continue;
      p.mac_to_previous = Mac(p.shape, nearest->shape);
      // A heavily damped pole scatters more between orders: its frequency tolerance
      // grows with its half-power bandwidth 2 zeta f.
      const double f_tolerance =
          options.stable_frequency + options.stable_bandwidth * 2 * p.damping_ratio;
      p.stable = p.physical &&
                 std::abs(p.frequency_hz - nearest->frequency_hz) <=
                     f_tolerance * p.frequency_hz &&
                 std::abs(p.damping_ratio - nearest->damping_ratio) <=
                     options.stable_damping * p.damping_ratio &&
                 p.mac_to_previous >= options.stable_mac;
    }
  }
}

// Average-linkage hierarchical clustering (Magalhaes, Cunha, Caetano 2009; Reynders,
// Houbrechts, De Roeck 2012) of the stable poles with distance eq. 5.1, never joining
// two poles of one order, cut at `threshold` (eq. 5.2). Single-linkage components under
// the threshold are clustered separately: an average-linkage merge below the threshold
// never joins two of them.
std::vector<std::vector<int>> ClusterPoles(const std::vector<const Pole*>& poles,
                                           double threshold, double damping_scale) {
  const int n = static_cast<int>(poles.size());
  // Components: sort by |lambda|, since |dlambda| >= ||lambda_p| - |lambda_q||.
  std::vector<double> modulus(n);
  for (int k = 0; k < n; ++k) modulus[k] = internal::Modulus(poles[k]->lambda);
  std::vector<int> by_modulus(n);
  std::iota(by_modulus.begin(), by_modulus.end(), 0);
  std::sort(by_modulus.begin(), by_modulus.end(),
            [&](int a, int b) { return modulus[a] < modulus[b]; });
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (int a = 0; a < n; ++a) {
    const Pole& p = *poles[by_modulus[a]];
    for (int b = a + 1; b < n; ++b) {
      const Pole& q = *poles[by_modulus[b]];
      const double q_modulus = modulus[by_modulus[b]];
      if (q_modulus - modulus[by_modulus[a]] > threshold * q_modulus) break;
      if (p.order != q.order && PoleDistance(p, q, damping_scale) < threshold) {
        parent[root(by_modulus[a])] = root(by_modulus[b]);
      }
    }
  }
  std::vector<std::vector<int>> components(n);
  for (int k = 0; k < n; ++k) components[root(k)].push_back(k);

  std::vector<std::vector<int>> clusters;
  for (const auto& component : components) {
    if (component.empty()) continue;
    const int m = static_cast<int>(component.size());
    std::vector<std::vector<int>> members(m);
    Eigen::MatrixXd d(m, m);
    for (int a = 0; a < m; ++a) {
      members[a] = {component[a]};
      for (int b = 0; b < m; ++b) {
        const Pole& p = *poles[component[a]];
        const Pole& q = *poles[component[b]];
        d(a, b) =
            (a == b || p.order == q.order) ? INFINITY : PoleDistance(p, q, damping_scale);
      }
    }
    std::vector<bool> active(m, true);
    while (true) {
      int best_a = -1, best_b = -1;
      double best = threshold;
      for (int a = 0; a < m; ++a) {
        if (!active[a]) continue;
        for (int b = a + 1; b < m; ++b) {
          if (active[b] && d(a, b) < best) {
            best = d(a, b);
            best_a = a;
            best_b = b;
          }
        }
      }
      if (best_a < 0) break;
      const double na = members[best_a].size(), nb = members[best_b].size();
      for (int k = 0; k < m; ++k) {  // Lance-Williams update of average linkage
        d(best_a, k) = d(k, best_a) = (na * d(best_a, k) + nb * d(best_b, k)) / (na + nb);
      }
      d(best_a, best_a) = INFINITY;
      members[best_a].insert(members[best_a].end(), members[best_b].begin(),
                             members[best_b].end());
      active[best_b] = false;
    }
    for (int a = 0; a < m; ++a) {
      if (active[a]) clusters.push_back(members[a]);
    }
  }
  return clusters;
}

using internal::Median;

// Population standard deviation.
double StandardDeviation(const std::vector<double>& values) {
  const double n = static_cast<double>(values.size());
  const double mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  double sum = 0;
  for (double x : values) sum += (x - mean) * (x - mean);
  return std::sqrt(sum / n);
}

IdentifiedMode ModeFromCluster(const std::vector<const Pole*>& poles,
                               const std::vector<int>& cluster, double damping_scale) {
  // Medoid: the pole with the least summed distance to the others.
  int medoid = cluster.front();
  double least = INFINITY;
  for (int a : cluster) {
    double sum = 0;
    for (int b : cluster) {
      sum += a == b ? 0.0 : PoleDistance(*poles[a], *poles[b], damping_scale);
    }
    if (sum < least) {
      least = sum;
      medoid = a;
    }
  }
  const Pole& p = *poles[medoid];
  IdentifiedMode mode;
  mode.eigenvalue = p.lambda;
  mode.shape = p.shape;
  mode.mpc = p.mpc;
  mode.mpd = p.mpd;
  mode.order = p.order;
  mode.poles_in_cluster = static_cast<int>(cluster.size());
  // f and zeta: the cluster medians, which average out part of the scatter between
  // orders (eq. 5.4); shape and order: the medoid pole's.
  std::vector<double> frequencies, dampings;
  for (int a : cluster) {
    frequencies.push_back(poles[a]->frequency_hz);
    dampings.push_back(poles[a]->damping_ratio);
  }
  mode.frequency_hz = Median(frequencies);
  mode.damping_ratio = Median(dampings);
  mode.frequency_spread = StandardDeviation(frequencies);
  mode.damping_spread = StandardDeviation(dampings);
  mode.frequency_std = mode.damping_ratio_std = mode.shape_std = std::nan("");
  return mode;
}

// The clusters of `stable` large enough to be modes (eq. 5.2), largest first, without
// those whose mode lies within the clustering distance of a larger one's or of one
// already in `modes` (the same mode split by the one-pole-per-order rule, eq. 5.3); their
// modes are appended to `modes`.
std::vector<std::vector<int>> SelectClusters(const std::vector<const Pole*>& stable,
                                             double min_size, const SsiOptions& options,
                                             std::vector<IdentifiedMode>* modes) {
  std::vector<std::vector<int>> selected;
  for (const auto& cluster :
       ClusterPoles(stable, options.cluster_distance, options.cluster_damping_scale)) {
    if (cluster.size() >= min_size) selected.push_back(cluster);
  }
  std::sort(selected.begin(), selected.end(),
            [](const auto& a, const auto& b) { return a.size() > b.size(); });
  std::vector<std::vector<int>> kept;
  for (const auto& cluster : selected) {
    IdentifiedMode mode = ModeFromCluster(stable, cluster, options.cluster_damping_scale);
    const bool duplicate =
        std::any_of(modes->begin(), modes->end(), [&](const IdentifiedMode& other) {
          return Distance(mode.eigenvalue, mode.shape, other.eigenvalue, other.shape,
                          options.cluster_damping_scale) < options.cluster_distance;
        });
    if (duplicate) continue;
    modes->push_back(std::move(mode));
    kept.push_back(cluster);
  }
  return kept;
}

// The stable poles of all orders.
std::vector<Pole*> StablePoles(std::vector<std::vector<Pole>>* by_order) {
  std::vector<Pole*> stable;
  for (auto& poles : *by_order) {
    for (Pole& p : poles) {
      if (p.stable) stable.push_back(&p);
    }
  }
  return stable;
}

// The modes of a second selection in which a pole within the band and damping limits
// is physical when its MPC reaches options.candidate_min_mpc, whatever its MPD (eq. 5.5),
// apart from those of `modes`; largest cluster first.
std::vector<IdentifiedMode> CandidateModes(std::vector<std::vector<Pole>> by_order,
                                           double min_size, const SsiOptions& options,
                                           const std::vector<IdentifiedMode>& modes) {
  for (auto& poles : by_order) {
    for (Pole& p : poles) {
      p.physical = p.shape.size() > 0 && p.mpc >= options.candidate_min_mpc;
      p.stable = false;
    }
  }
  MarkStable(&by_order, options);
  const std::vector<Pole*> marked = StablePoles(&by_order);
  const std::vector<const Pole*> stable(marked.begin(), marked.end());
  std::vector<IdentifiedMode> all = modes;
  SelectClusters(stable, min_size, options, &all);
  return {all.begin() + static_cast<std::ptrdiff_t>(modes.size()), all.end()};
}

// <G_H, dH> folded into one l x l gradient per lag: H(r, c) = R_{i+r-c+s-1} (eq. 6.7).
std::vector<Eigen::MatrixXd> FoldToLags(const Eigen::MatrixXd& grad, int i, int l,
                                        int first_lag) {
  const int gap = first_lag - 1;
  std::vector<Eigen::MatrixXd> lags(2 * i + gap, Eigen::MatrixXd::Zero(l, l));
  for (int r = 0; r < i; ++r) {
    for (int c = 0; c < i; ++c) lags[i + r - c + gap] += grad.block(r * l, c * l, l, l);
  }
  return lags;
}

// Standard deviation of <G, dT> over the blocks (eq. 6.8): sigma² = sum_b d_b² /
// (nb (nb - 1)) with d_b = sum_k <g_k, R_k^(b) - mean_b R_k^(b)>.
double BlockStd(const std::vector<Eigen::MatrixXd>& lag_grad,
                const std::vector<std::vector<Eigen::MatrixXd>>& block_lags) {
  const int nb = static_cast<int>(block_lags.size());
  std::vector<double> d(nb, 0.0);
  for (int b = 0; b < nb; ++b) {
    for (size_t k = 1; k < lag_grad.size(); ++k) {
      d[b] += (lag_grad[k].array() * block_lags[b][k].array()).sum();
    }
  }
  const double mean = std::accumulate(d.begin(), d.end(), 0.0) / nb;
  double sum = 0;
  for (double x : d) sum += (x - mean) * (x - mean);
  return std::sqrt(sum / (nb * (nb - 1.0)));
}

// The pole of a cluster at its lowest order: (order, lambda). The first-order variance
// of a pole grows with the model order (the spurious poles of high orders couple to it),
// and the lowest order at which a mode is stable gives the variance closest to the
// scatter of the reported values (docs/identification.md §6).
using UncertaintyPole = std::pair<int, std::complex<double>>;

UncertaintyPole LowestOrderPole(const std::vector<const Pole*>& poles,
                                const std::vector<int>& cluster) {
  const Pole* lowest = poles[cluster.front()];
  for (int a : cluster) {
    if (poles[a]->order < lowest->order) lowest = poles[a];
  }
  return {lowest->order, lowest->lambda};
}

void AddUncertainty(const Correlations& c, const internal::SubspaceSvd& svd,
                    const internal::SubspaceMatrix& subspace, int i, int first_lag,
                    const std::vector<UncertaintyPole>& at,
                    std::vector<IdentifiedMode>* modes) {
  const int l = c.channels, nb = c.num_blocks();
  std::vector<std::vector<Eigen::MatrixXd>> block_lags(nb);
  for (int b = 0; b < nb; ++b) {
    block_lags[b].assign(2 * i + first_lag - 1, Eigen::MatrixXd::Zero(l, l));
    for (int k = first_lag; k < 2 * i + first_lag - 1; ++k)
      block_lags[b][k] = c.BlockLag(b, k);
  }
  internal::ParallelFor(static_cast<int>(modes->size()), [&](int m) {
    IdentifiedMode& mode = (*modes)[m];
    const internal::PoleSensitivity s = internal::PoleGradient(
        subspace.h, svd, l, at[m].first, c.sample_rate_hz, at[m].second);
    // SSI-data: H = T W, so dq/dT = dq/dH W' (the weight held fixed, eq. 6.9).
    auto through_weight = [&](const Eigen::MatrixXd& g) -> Eigen::MatrixXd {
      return subspace.weight.size() == 0 ? g : g * subspace.weight.transpose();
    };
    mode.frequency_std = BlockStd(
        FoldToLags(through_weight(s.grad_frequency), i, l, first_lag), block_lags);
    mode.damping_ratio_std =
        BlockStd(FoldToLags(through_weight(s.grad_damping), i, l, first_lag), block_lags);
  });
}

// The correlations without the blocks of group g of `groups` (consecutive blocks).
Correlations WithoutGroup(const Correlations& c, int g, int groups) {
  Correlations out = c;
  const int nb = c.num_blocks();
  const int first = g * nb / groups, last = (g + 1) * nb / groups;
  std::int64_t removed = 0;
  for (int b = first; b < last; ++b) removed += c.block_counts[b][0];
  out.block_sums.erase(out.block_sums.begin() + first, out.block_sums.begin() + last);
  out.block_counts.erase(out.block_counts.begin() + first,
                         out.block_counts.begin() + last);
  out.samples -= removed;
  return out;
}

// The part of a unit-norm shape estimate outside the unit-norm reference q0, its phase
// aligned with q0's.
Eigen::VectorXcd OutsidePart(const Eigen::VectorXcd& shape, const Eigen::VectorXcd& q0) {
  Eigen::VectorXcd q = shape.normalized();
  const std::complex<double> along = q0.dot(q);
  if (std::abs(along) > 0) q *= std::conj(along) / std::abs(along);
  return q - q0 * q0.dot(q);
}

// Shape uncertainty by a delete-a-group jackknife (eq. 6.11): the SSI of each mode's
// order is repeated with one group of blocks left out, the pole nearest the mode's
// taken, and sigma² = (G - 1)/G sum_g |r_g - r̄|² / (2 (l - 1)) for r_g its shape's part
// outside the mode's shape.
void AddShapeUncertainty(const Correlations& c, const SsiOptions& options,
                         std::vector<IdentifiedMode>* modes) {
  const int groups = std::min(options.shape_jackknife_groups, c.num_blocks());
  const int l = c.channels;
  if (groups < 3 || modes->empty()) return;
  int top = 0;
  for (const IdentifiedMode& m : *modes) top = std::max(top, m.order);
  std::vector<std::vector<Eigen::VectorXcd>> outside(
      modes->size(), std::vector<Eigen::VectorXcd>(groups));
  // char, not bool: the groups' threads write neighbouring entries.
  std::vector<std::vector<char>> found(modes->size(), std::vector<char>(groups, 0));
  internal::ParallelFor(groups, [&](int g) {
    const Correlations loo = WithoutGroup(c, g, groups);
    // Without a group, SSI-data's Gram is no longer exactly one of data and may not
    // factor: that replicate is then missing, and the mode gets no shape sigma.
    internal::SubspaceMatrix subspace;
    try {
      subspace = internal::BuildSubspaceMatrix(loo, options.method, options.block_rows,
                                               options.first_lag);
    } catch (const Error&) {
      return;
    }
    internal::SubspaceSvd svd;
    try {
      svd = internal::DecomposeSubspace(subspace.h);
    } catch (const Error&) {
      return;
    }
    const internal::MultiOrderSystems systems(svd, l, top);
    for (size_t m = 0; m < modes->size(); ++m) {
      const IdentifiedMode& mode = (*modes)[m];
      // The eigenvalues, and the shape of the nearest one alone (eq. 3.8).
      const internal::SystemEigenSolver eig(systems.At(mode.order));
      if (!eig.converged()) continue;
      Eigen::Index best = 0;
      double best_distance = INFINITY;
      for (Eigen::Index k = 0; k < mode.order; ++k) {
        const double d =
            std::abs(internal::ContinuousPole(eig.eigenvalues()(k), c.sample_rate_hz) -
                     mode.eigenvalue);
        if (d < best_distance) {
          best_distance = d;
          best = k;
        }
      }
      outside[m][g] = OutsidePart(eig.Shape(best), mode.shape.normalized());
      found[m][g] = 1;
    }
  });
  for (size_t m = 0; m < modes->size(); ++m) {
    if (std::count(found[m].begin(), found[m].end(), 1) != groups) continue;
    // Robust to a replicate whose nearest pole is another one: per real coordinate the
    // replicates' spread is 1.4826 MAD, and sum_g (x_g - x̄)² = (G - 1) spread².
    double sum = 0;
    for (int k = 0; k < 2 * l; ++k) {
      std::vector<double> x;
      for (const auto& r : outside[m]) x.push_back(k < l ? r(k).real() : r(k - l).imag());
      const double median = Median(x);
      for (double& v : x) v = std::abs(v - median);
      const double spread = 1.4826 * Median(x);
      sum += (groups - 1.0) * spread * spread;
    }
    (*modes)[m].shape_std = std::sqrt((groups - 1.0) / groups * sum / (2.0 * (l - 1)));
  }
}

}  // namespace

const char* SsiMethodName(SsiMethod method) {
  return method == SsiMethod::kCovariance ? "cov" : "data";
}

bool ParseSsiMethod(const std::string& text, SsiMethod* method) {
  if (text == "cov") {
    *method = SsiMethod::kCovariance;
  } else if (text == "data") {
    *method = SsiMethod::kData;
  } else {
    return false;
  }
  return true;
}

bool SsiOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (block_rows < 2)
    return fail(fmt::format("block rows must be >= 2, got {}", block_rows));
  if (shape_jackknife_groups < 0) {
    return fail(fmt::format("shape jackknife groups must be >= 0, got {}",
                            shape_jackknife_groups));
  }
  if (first_lag < 1)
    return fail(fmt::format("first lag must be >= 1, got {}", first_lag));
  if (min_order < 2 || order_step < 1 || (max_order != 0 && max_order < min_order)) {
    return fail(
        fmt::format("orders must satisfy 2 <= min ({}) <= max ({}), step ({}) >= 1",
                    min_order, max_order, order_step));
  }
  if (!(band_low_hz > 0 && band_high_hz > band_low_hz)) {
    return fail(fmt::format("band must be 0 < low < high Hz, got {}:{}", band_low_hz,
                            band_high_hz));
  }
  if (!(min_damping >= 0 && max_damping > min_damping && max_damping < 1)) {
    return fail(fmt::format("damping limits must be 0 <= min < max < 1, got {}..{}",
                            min_damping, max_damping));
  }
  if (!(min_mpc >= 0 && min_mpc <= 1 && candidate_min_mpc >= 0 &&
        candidate_min_mpc <= 1 && max_mpd > 0 && max_mpd <= 90)) {
    return fail("MPC limits must be in [0, 1] and MPD limit in (0, 90] degrees");
  }
  if (!(stable_frequency > 0 && stable_damping > 0 && stable_mac > 0 && stable_mac <= 1 &&
        cluster_distance > 0 && cluster_damping_scale >= 0 && min_cluster_size >= 1 &&
        min_cluster_fraction > 0 && min_cluster_fraction <= 1)) {
    return fail(
        "stability and clustering thresholds must be > 0 (MAC and fraction <= 1)");
  }
  return true;
}

double ModalPhaseCollinearity(const Eigen::Ref<const Eigen::VectorXcd>& shape) {
  const Eigen::VectorXd x = shape.real(), y = shape.imag();
  const double sxx = x.squaredNorm(), syy = y.squaredNorm(), sxy = x.dot(y);
  const double total = sxx + syy;
  if (!(total > 0)) return 0.0;
  return ((sxx - syy) * (sxx - syy) + 4 * sxy * sxy) / (total * total);
}

double MeanPhaseDeviation(const Eigen::Ref<const Eigen::VectorXcd>& shape) {
  Eigen::MatrixXd xy(shape.size(), 2);
  xy.col(0) = shape.real();
  xy.col(1) = shape.imag();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(xy, Eigen::ComputeFullV);
  const Eigen::Vector2d direction = svd.matrixV().col(0);
  double weighted = 0, weight = 0;
  for (Eigen::Index j = 0; j < shape.size(); ++j) {
    const double magnitude = std::abs(shape(j));
    if (magnitude == 0) continue;
    const double cosine = std::min(1.0, std::abs(xy.row(j).dot(direction)) / magnitude);
    weighted += magnitude * std::acos(cosine);
    weight += magnitude;
  }
  return weight > 0 ? kDegrees * weighted / weight : 0.0;
}

SsiResult IdentifyModes(const Correlations& correlations, const SsiOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("identification options: " + error);
  const int i = options.block_rows, l = correlations.channels;
  const int last_lag = 2 * i + options.first_lag - 2;
  if (correlations.max_lag < last_lag) {
    ThrowBadInput(
        fmt::format("{} block rows from lag {} need correlations to lag {}, "
                    "have {}",
                    i, options.first_lag, last_lag, correlations.max_lag));
  }
  const int largest = (i - 1) * l;
  const int max_order =
      options.max_order == 0 ? std::min(120, largest) : options.max_order;
  if (max_order > largest) {
    ThrowBadInput(fmt::format("max order {} exceeds (block rows - 1) x channels = {}",
                              max_order, largest));
  }
  const double fs = correlations.sample_rate_hz;
  const internal::SubspaceMatrix subspace =
      internal::BuildSubspaceMatrix(correlations, options.method, i, options.first_lag);
  const internal::SubspaceSvd svd = internal::DecomposeSubspace(subspace.h);
  const internal::MultiOrderSystems systems(svd, l, max_order);

  std::vector<int> orders;
  for (int n = options.min_order; n <= max_order; n += options.order_step)
    orders.push_back(n);
  std::vector<std::vector<Pole>> by_order(orders.size());
  internal::ParallelFor(static_cast<int>(orders.size()), [&](int k) {
    by_order[k] = PolesOfOrder(systems, orders[k], fs, options);
  });
  MarkStable(&by_order, options);

  // The clustering reads them; their cluster is marked through the mutable ones.
  const std::vector<Pole*> stable_mutable = StablePoles(&by_order);
  const std::vector<const Pole*> stable(stable_mutable.begin(), stable_mutable.end());
  SsiResult result;
  result.method = options.method;
  result.block_rows = i;
  result.first_lag = options.first_lag;
  result.min_order = options.min_order;
  result.max_order = max_order;
  result.order_step = options.order_step;
  result.sample_rate_hz = fs;
  const double min_size = std::max<double>(options.min_cluster_size,
                                           options.min_cluster_fraction * orders.size());
  std::vector<std::vector<int>> selected =
      SelectClusters(stable, min_size, options, &result.modes);
  std::vector<UncertaintyPole> uncertainty_poles;
  for (const auto& cluster : selected)
    uncertainty_poles.push_back(LowestOrderPole(stable, cluster));
  if (options.candidate_min_mpc < options.min_mpc)
    result.candidates = CandidateModes(by_order, min_size, options, result.modes);
  // Order by frequency, and mark the diagram's poles with their mode.
  std::vector<int> rank(selected.size());
  std::iota(rank.begin(), rank.end(), 0);
  std::sort(rank.begin(), rank.end(), [&](int a, int b) {
    return result.modes[a].frequency_hz < result.modes[b].frequency_hz;
  });
  std::vector<IdentifiedMode> sorted;
  std::vector<UncertaintyPole> sorted_poles;
  for (size_t r = 0; r < rank.size(); ++r) {
    sorted.push_back(result.modes[rank[r]]);
    sorted_poles.push_back(uncertainty_poles[rank[r]]);
    for (int member : selected[rank[r]]) {
      stable_mutable[member]->cluster = static_cast<int>(r);
    }
  }
  result.modes = std::move(sorted);
  if (options.uncertainty && correlations.num_blocks() >= 10) {
    AddUncertainty(correlations, svd, subspace, i, options.first_lag, sorted_poles,
                   &result.modes);
    if (l > 1) AddShapeUncertainty(correlations, options, &result.modes);
    result.uncertainty_blocks = correlations.num_blocks();
  }
  for (const auto& poles : by_order) {
    for (const Pole& p : poles) result.poles.push_back(p);  // the diagram part
  }
  return result;
}

}  // namespace suspcal
