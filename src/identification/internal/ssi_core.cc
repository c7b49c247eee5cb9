// The numerical core of SSI (docs/identification.md §3, §6).
#include "identification/internal/ssi_core.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "identification/internal/hessenberg_qr.h"
#include "internal/parallel.h"
#include "suspcal/error.h"

namespace suspcal::internal {
namespace {

constexpr double kTwoPi = 6.283185307179586;

// Sum of y_{s+d} y_s' over s in [from, to] (inclusive, possibly empty) using the stored
// first or last samples of the record (eq. 3.6).
Eigen::MatrixXd EdgeSum(const Correlations& c, int d, std::int64_t from,
                        std::int64_t to) {
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(c.channels, c.channels);
  const std::int64_t tail_start = c.samples - (c.max_lag + 1);
  for (std::int64_t s = from; s <= to; ++s) {
    auto sample = [&](std::int64_t t) -> Eigen::VectorXd {
      return t <= c.max_lag ? Eigen::VectorXd(c.head.col(t))
                            : Eigen::VectorXd(c.tail.col(t - tail_start));
    };
    sum += sample(s + d) * sample(s).transpose();
  }
  return sum;
}

// G(a, b) = sum_{t=0}^{N'-1} y_{t+a} y_{t+b}' / N' for a >= b (eq. 3.6), N' = N - span +
// 1 for a data Hankel spanning `span` samples per column.
Eigen::MatrixXd HankelGramBlock(const Correlations& c, int a, int b, int span) {
  const std::int64_t columns = c.samples - span + 1;
  const int d = a - b;
  Eigen::MatrixXd g =
      c.Sum(d) - EdgeSum(c, d, 0, b - 1) - EdgeSum(c, d, b + columns, c.samples - 1 - d);
  return g / static_cast<double>(columns);
}

}  // namespace

Eigen::MatrixXd BlockToeplitz(const Correlations& c, int block_rows, int first_lag,
                              int block) {
  const int i = block_rows, l = c.channels, gap = first_lag - 1;
  std::vector<Eigen::MatrixXd> lags(2 * i + gap);
  for (int k = first_lag; k < 2 * i + gap; ++k)
    lags[k] = block < 0 ? c.Lag(k) : c.BlockLag(block, k);
  Eigen::MatrixXd t(i * l, i * l);
  for (int r = 0; r < i; ++r) {
    for (int col = 0; col < i; ++col)
      t.block(r * l, col * l, l, l) = lags[i + r - col + gap];
  }
  return t;
}

SubspaceMatrix BuildSubspaceMatrix(const Correlations& c, SsiMethod method,
                                   int block_rows, int first_lag) {
  SubspaceMatrix m;
  if (method == SsiMethod::kCovariance) {
    m.h = BlockToeplitz(c, block_rows, first_lag);
    return m;
  }
  // SSI-data: the L factor of the LQ decomposition of the data Hankel [Y_p; Y_f] is the
  // Cholesky factor of its Gram; the projection Y_f / Y_p has the column space and
  // singular values of L21 = G_fp L11^-T (eq. 3.5).
  const int i = block_rows, l = c.channels, gap = first_lag - 1;
  const int span = 2 * i + gap;
  Eigen::MatrixXd past(i * l, i * l), future_past(i * l, i * l);
  for (int a = 0; a < i; ++a) {
    for (int b = 0; b <= a; ++b) {
      const Eigen::MatrixXd block = HankelGramBlock(c, a, b, span);
      past.block(a * l, b * l, l, l) = block;
      past.block(b * l, a * l, l, l) = block.transpose();
    }
    for (int b = 0; b < i; ++b) {
      future_past.block(a * l, b * l, l, l) = HankelGramBlock(c, i + gap + a, b, span);
    }
  }
  // A band-limited record without sensor noise (a simulation, after the anti-alias
  // filter) makes the Gram singular to rounding: a diagonal load far below any sensor's
  // noise floor keeps the factor defined and leaves noisy records unchanged.
  constexpr double kRelativeLoad = 1e-10;
  past.diagonal().array() += kRelativeLoad * past.diagonal().mean();
  Eigen::LLT<Eigen::MatrixXd> llt(past);
  if (llt.info() != Eigen::Success) {
    ThrowComputation(
        "SSI-data: the past data Hankel is rank deficient (channels linearly "
        "dependent?)");
  }
  const Eigen::MatrixXd l11 = llt.matrixL();
  // W = L11^-T: solve L11 W' = I.
  m.weight = l11.triangularView<Eigen::Lower>()
                 .solve(Eigen::MatrixXd::Identity(i * l, i * l))
                 .transpose();
  m.h = future_past * m.weight;
  return m;
}

SubspaceSvd DecomposeSubspace(const Eigen::MatrixXd& h) {
  // The lower triangle of H H' on two cores: its first 30 % of columns as a rectangle,
  // the rest as a triangle, about equal work.
  const Eigen::Index n = h.rows(), split = 3 * n / 10;
  Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(n, n);
  ParallelFor(2, [&](int part) {
    if (part == 0) {
      gram.leftCols(split).noalias() = h * h.topRows(split).transpose();
    } else {
      gram.bottomRightCorner(n - split, n - split)
          .selfadjointView<Eigen::Lower>()
          .rankUpdate(h.bottomRows(n - split));
    }
  });
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
  if (eig.info() != Eigen::Success)
    ThrowComputation("the decomposition of the subspace matrix failed");
  // Ascending eigenvalues; rounding can leave the smallest slightly negative.
  return {eig.eigenvectors().rowwise().reverse(),
          eig.eigenvalues().reverse().cwiseMax(0.0).cwiseSqrt()};
}

MultiOrderSystems::MultiOrderSystems(const SubspaceSvd& svd, int channels,
                                     int max_order) {
  const Eigen::Index shifted = svd.u.rows() - channels;
  const Eigen::MatrixXd o =
      svd.u.leftCols(max_order) * svd.s.head(max_order).cwiseSqrt().asDiagonal();
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(o.topRows(shifted));
  r_ = qr.matrixQR().topRows(max_order).triangularView<Eigen::Upper>();
  // Q' O_down without forming Q.
  q_down_ = (qr.householderQ().transpose() * o.bottomRows(shifted)).topRows(max_order);
  c_ = o.topRows(channels);
}

SystemMatrices MultiOrderSystems::At(int order) const {
  SystemMatrices m;
  m.a = r_.topLeftCorner(order, order)
            .triangularView<Eigen::Upper>()
            .solve(q_down_.topLeftCorner(order, order));
  m.c = c_.leftCols(order);
  return m;
}

SystemEigenSolver::SystemEigenSolver(const SystemMatrices& m) {
  const Eigen::HessenbergDecomposition<Eigen::MatrixXd> hessenberg(m.a);
  Eigen::MatrixXd work = hessenberg.matrixH();
  h_ = work;
  tiny_ = std::numeric_limits<double>::epsilon() * h_.norm();
  cq_ = m.c * hessenberg.matrixQ();
  converged_ = HessenbergEigenvalues(&work, &values_);
}

namespace {

// A complex vector as separate real and imaginary parts, so that the inner loops of the
// inverse iteration below run on plain doubles.
struct SplitComplex {
  explicit SplitComplex(Eigen::Index n) : re(Eigen::VectorXd::Zero(n)), im(re) {}
  Eigen::VectorXd re, im;
};

// The LU factors of the Hessenberg matrix H - mu I with partial pivoting between
// neighbouring rows (as LAPACK's dlaein): U by rows, packed, row j holding columns
// j .. n-1 at offset j n - j (j - 1) / 2; the multiplier and row swap of each step; and
// the reciprocals of U's pivots, a zero pivot replaced by eps ||H||.
struct HessenbergLu {
  Eigen::VectorXd u_re, u_im;
  std::vector<std::complex<double>> multiplier, inverse_pivot;
  std::vector<char> swapped;
  static Eigen::Index Offset(Eigen::Index n, Eigen::Index j) {
    return j * n - j * (j - 1) / 2;
  }
};

// `tiny`: eps ||H||_F, the size a zero pivot is given.
template <typename RowMajorMatrix>
HessenbergLu FactorShifted(const RowMajorMatrix& h, std::complex<double> mu,
                           double tiny) {
  using Complex = std::complex<double>;
  const Eigen::Index n = h.rows();
  HessenbergLu lu;
  lu.u_re.resize(HessenbergLu::Offset(n, n));
  lu.u_im.resize(lu.u_re.size());
  lu.multiplier.assign(n, 0.0);
  lu.inverse_pivot.assign(n, 0.0);
  lu.swapped.assign(n, 0);
  // The row being eliminated, by column (columns < j unused): row 0 of H - mu I first.
  SplitComplex carry(n);
  carry.re.head(n) = h.row(0).transpose();
  carry.re(0) -= mu.real();
  carry.im(0) = -mu.imag();
  auto guarded_inverse = [&](Complex pivot) {
    const double size = SquaredModulus(pivot);
    return size < tiny * tiny ? Complex(1 / tiny) : std::conj(pivot) / size;
  };
  for (Eigen::Index j = 0; j + 1 < n; ++j) {
    double* ur = lu.u_re.data() + HessenbergLu::Offset(n, j) - j;  // ur[c], c >= j
    double* ui = lu.u_im.data() + HessenbergLu::Offset(n, j) - j;
    double* cr = carry.re.data();
    double* ci = carry.im.data();
    const double* next = h.row(j + 1).data();  // row j+1 of H; its diagonal less mu
    const Complex top(cr[j], ci[j]);
    if (next[j] * next[j] > SquaredModulus(top)) {  // row j+1 becomes U's row j
      lu.swapped[j] = 1;
      const Complex m = top / next[j];
      lu.multiplier[j] = m;
      lu.inverse_pivot[j] = 1.0 / next[j];
      ur[j] = next[j], ui[j] = 0;
      for (Eigen::Index c = j + 1; c < n; ++c) {
        ur[c] = next[c], ui[c] = 0;
        cr[c] -= m.real() * next[c];
        ci[c] -= m.imag() * next[c];
      }
      ur[j + 1] -= mu.real(), ui[j + 1] = -mu.imag();
      const Complex correction = m * mu;  // carry(j+1) -= m (-mu)
      cr[j + 1] += correction.real(), ci[j + 1] += correction.imag();
    } else {  // the carried row stays
      lu.inverse_pivot[j] = guarded_inverse(top);
      const Complex m = next[j] * lu.inverse_pivot[j];
      lu.multiplier[j] = m;
      ur[j] = cr[j], ui[j] = ci[j];
      for (Eigen::Index c = j + 1; c < n; ++c) {
        const double re = cr[c], im = ci[c];
        ur[c] = re, ui[c] = im;
        cr[c] = next[c] - (m.real() * re - m.imag() * im);
        ci[c] = -(m.real() * im + m.imag() * re);
      }
      cr[j + 1] -= mu.real(), ci[j + 1] -= mu.imag();
    }
  }
  const Eigen::Index last = HessenbergLu::Offset(n, n - 1);
  lu.u_re(last) = carry.re(n - 1), lu.u_im(last) = carry.im(n - 1);
  lu.inverse_pivot[n - 1] = guarded_inverse({carry.re(n - 1), carry.im(n - 1)});
  return lu;
}

// x <- U^-1 x, row by row from the bottom.
void SolveUpper(const HessenbergLu& lu, SplitComplex* x) {
  const Eigen::Index n = x->re.size();
  for (Eigen::Index r = n - 1; r >= 0; --r) {
    const Eigen::Index right = n - 1 - r, at = HessenbergLu::Offset(n, r) + 1;
    const auto ur = lu.u_re.segment(at, right), ui = lu.u_im.segment(at, right);
    const auto xr = x->re.tail(right), xi = x->im.tail(right);
    const std::complex<double> sum(ur.dot(xr) - ui.dot(xi), ur.dot(xi) + ui.dot(xr));
    const std::complex<double> value =
        (std::complex<double>(x->re(r), x->im(r)) - sum) * lu.inverse_pivot[r];
    x->re(r) = value.real(), x->im(r) = value.imag();
  }
}

}  // namespace

Eigen::VectorXcd SystemEigenSolver::Shape(Eigen::Index k) const {
  // Inverse iteration (Wilkinson, The Algebraic Eigenvalue Problem, 1965, ch. 9; LAPACK
  // dlaein): the LU of H - mu I, a first solve U x = e (the start vector L^-1 P e), then
  // a full solve only if x has not grown enough (eq. 3.8).
  const Eigen::Index n = h_.rows();
  const HessenbergLu lu = FactorShifted(h_, values_(k), tiny_);
  SplitComplex x(n);
  x.re.setOnes();
  SolveUpper(lu, &x);
  // Accepted once the solve has grown the start vector by 1 / (10 sqrt(n) eps ||H||), as
  // LAPACK's dlaein accepts it; otherwise one more full solve.
  auto norm = [&] { return std::sqrt(x.re.squaredNorm() + x.im.squaredNorm()); };
  const double growth = (x.re.array().square() + x.im.array().square()).sqrt().sum();
  if (growth < 0.1 / (std::sqrt(static_cast<double>(n)) * tiny_)) {
    const double scale = 1 / norm();
    x.re *= scale, x.im *= scale;
    for (Eigen::Index j = 0; j + 1 < n; ++j) {
      if (lu.swapped[j]) {
        std::swap(x.re(j), x.re(j + 1));
        std::swap(x.im(j), x.im(j + 1));
      }
      const std::complex<double> m = lu.multiplier[j];
      x.re(j + 1) -= m.real() * x.re(j) - m.imag() * x.im(j);
      x.im(j + 1) -= m.real() * x.im(j) + m.imag() * x.re(j);
    }
    SolveUpper(lu, &x);
  }
  const double scale = 1 / norm();
  Eigen::VectorXcd shape(cq_.rows());
  shape.real() = cq_ * x.re * scale;
  shape.imag() = cq_ * x.im * scale;
  return shape;
}

std::complex<double> ContinuousPole(std::complex<double> mu, double sample_rate_hz) {
  return std::log(mu) * sample_rate_hz;
}

PoleSensitivity PoleGradient(const Eigen::MatrixXd& h, const SubspaceSvd& svd,
                             int channels, int order, double sample_rate_hz,
                             std::complex<double> target) {
  using Complex = std::complex<double>;
  const int n = order, l = channels;
  const Eigen::Index rows = svd.u.rows(), shifted = rows - l;
  const Eigen::VectorXd sqrt_s = svd.s.head(n).cwiseSqrt();
  const Eigen::MatrixXd o = svd.u.leftCols(n) * sqrt_s.asDiagonal();
  const Eigen::MatrixXd o_up = o.topRows(shifted), o_down = o.bottomRows(shifted);
  // Least squares A = P O_down, P = (O_up' O_up)^-1 O_up', residual E (eq. 6.2).
  const Eigen::MatrixXd gram_inverse = (o_up.transpose() * o_up).inverse();
  const Eigen::MatrixXd p = gram_inverse * o_up.transpose();
  const Eigen::MatrixXd a = p * o_down;
  const Eigen::MatrixXd e = o_down - o_up * a;

  Eigen::EigenSolver<Eigen::MatrixXd> eig(a);
  if (eig.info() != Eigen::Success) ThrowComputation("eigenvalues of A did not converge");
  const Eigen::MatrixXcd right = eig.eigenvectors();
  const Eigen::MatrixXcd left = right.inverse();  // rows: left eigenvectors, w' psi = 1
  Eigen::Index best = 0;
  double best_distance = INFINITY;
  for (Eigen::Index k = 0; k < n; ++k) {
    const double d = std::abs(ContinuousPole(eig.eigenvalues()(k), sample_rate_hz) - target);
    if (d < best_distance) {
      best_distance = d;
      best = k;
    }
  }
  const Complex mu = eig.eigenvalues()(best);
  const Complex lambda = ContinuousPole(mu, sample_rate_hz);
  const double w = std::abs(lambda);
  PoleSensitivity result;
  result.lambda = lambda;
  result.frequency_hz = w / kTwoPi;
  result.damping_ratio = -lambda.real() / w;
  // d mu = b' dA a; d lambda = fs d mu / mu; df = Re(alpha_f d mu), dzeta = Re(alpha_z d
  // mu) (eq. 6.1).
  const Eigen::MatrixXcd outer = left.row(best).transpose() * right.col(best).transpose();
  const Complex to_lambda = sample_rate_hz / mu;
  const Complex alpha_f = std::conj(lambda) / (kTwoPi * w) * to_lambda;
  const Complex alpha_z =
      (-1.0 / w + lambda.real() * std::conj(lambda) / (w * w * w)) * to_lambda;

  auto gradient = [&](Complex alpha) -> Eigen::MatrixXd {
    const Eigen::MatrixXd g_a = (alpha * outer).real();  // d q / d A (n x n)
    // Through the least squares (eq. 6.3).
    const Eigen::MatrixXd g_up =
        -p.transpose() * g_a * a.transpose() + e * g_a.transpose() * gram_inverse;
    const Eigen::MatrixXd g_down = p.transpose() * g_a;
    Eigen::MatrixXd g_o = Eigen::MatrixXd::Zero(rows, n);
    g_o.topRows(shifted) += g_up;
    g_o.bottomRows(shifted) += g_down;
    // Through the singular vectors: only the part of dU_n outside span(U_n) moves the
    // poles (eq. 6.4-6.5).
    const Eigen::MatrixXd g_c =
        svd.u.rightCols(rows - n).transpose() * g_o * sqrt_s.asDiagonal();
    Eigen::MatrixXd d(rows - n, n);  // G_C[k, j] / (sigma_j² - sigma_k²), k > n >= j
    for (Eigen::Index k = 0; k < rows - n; ++k) {
      const double sk = svd.s(n + k);
      for (int j = 0; j < n; ++j) {
        const double sj = svd.s(j);
        d(k, j) = g_c(k, j) / (sj * sj - sk * sk);
      }
    }
    // dq/dH = U G_M V' (eq. 6.6) with V S = H' U, so that V is never needed:
    // X H + X' H for X = U_perp D U_n' (eq. 6.6b).
    const Eigen::MatrixXd x =
        svd.u.rightCols(rows - n) * d * svd.u.leftCols(n).transpose();
    return (x + x.transpose()) * h;
  };
  result.grad_frequency = gradient(alpha_f);
  result.grad_damping = gradient(alpha_z);
  return result;
}

}  // namespace suspcal::internal
