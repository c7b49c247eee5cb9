// Implicit double-shift QR for eigenvalues only, after LAPACK's dlahqr (Anderson et al.,
// LAPACK Users' Guide, 3rd ed. 1999; Golub & Van Loan, Matrix Computations, 4th ed.
// 2013, §7.5). docs/identification.md §3, eq. 3.9.
#include "identification/internal/hessenberg_qr.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

namespace suspcal::internal {
namespace {

constexpr double kUlp = std::numeric_limits<double>::epsilon();

// The largest k in (low, high] whose subdiagonal entry H(k, k-1) is negligible, or low:
// the Ahues-Tisseur test, which compares it with the neighbouring 2 x 2 block.
int DeflationPoint(const Eigen::MatrixXd& h, int low, int high, double small) {
  const int n = static_cast<int>(h.rows());
  for (int k = high; k > low; --k) {
    const double sub = std::abs(h(k, k - 1));
    if (sub <= small) return k;
    double near = std::abs(h(k - 1, k - 1)) + std::abs(h(k, k));
    if (near == 0) {
      if (k - 2 >= 0) near += std::abs(h(k - 1, k - 2));
      if (k + 1 < n) near += std::abs(h(k + 1, k));
    }
    if (sub > kUlp * near) continue;
    const double ab = std::max(sub, std::abs(h(k - 1, k)));
    const double ba = std::min(sub, std::abs(h(k - 1, k)));
    const double gap = std::abs(h(k - 1, k - 1) - h(k, k));
    const double aa = std::max(std::abs(h(k, k)), gap);
    const double bb = std::min(std::abs(h(k, k)), gap);
    const double s = aa + ab;
    if (ba * (ab / s) <= std::max(small, kUlp * (bb * (aa / s)))) return k;
  }
  return low;
}

// The two shifts of a sweep: the eigenvalues of the trailing 2 x 2 block (a real pair is
// replaced by twice the one nearer H(i, i)), or every 10th sweep without deflation an
// exceptional pair from the subdiagonal's size (dlahqr's constants 0.75, -0.4375).
struct Shifts {
  std::complex<double> first, second;
};

Shifts SweepShifts(const Eigen::MatrixXd& h, int low, int i, int sweeps) {
  double h11, h12, h21, h22;
  if (sweeps % 20 == 0) {
    const double s = std::abs(h(i, i - 1)) + std::abs(h(i - 1, i - 2));
    h11 = 0.75 * s + h(i, i), h12 = -0.4375 * s, h21 = s, h22 = h11;
  } else if (sweeps % 10 == 0) {
    const double s = std::abs(h(low + 1, low)) + std::abs(h(low + 2, low + 1));
    h11 = 0.75 * s + h(low, low), h12 = -0.4375 * s, h21 = s, h22 = h11;
  } else {
    h11 = h(i - 1, i - 1), h21 = h(i, i - 1), h12 = h(i - 1, i), h22 = h(i, i);
  }
  const double s = std::abs(h11) + std::abs(h12) + std::abs(h21) + std::abs(h22);
  if (s == 0) return {};
  h11 /= s, h21 /= s, h12 /= s, h22 /= s;
  const double trace = 0.5 * (h11 + h22);
  const double det = (h11 - trace) * (h22 - trace) - h12 * h21;
  const double root = std::sqrt(std::abs(det));
  if (det >= 0) return {{trace * s, root * s}, {trace * s, -root * s}};
  const double a = trace + root, b = trace - root;
  const double nearer = (std::abs(a - h22) <= std::abs(b - h22) ? a : b) * s;
  return {nearer, nearer};
}

// First column of (H - s1 I)(H - s2 I) restricted to rows m .. m+2, scaled to unit
// 1-norm; and where the sweep can start: the largest m >= low at which the bulge it
// creates leaves H(m, m-1) negligible (two consecutive small subdiagonals).
int SweepStart(const Eigen::MatrixXd& h, int low, int i, const Shifts& shifts,
               double v[3]) {
  const double r1 = shifts.first.real(), i1 = shifts.first.imag();
  const double r2 = shifts.second.real(), i2 = shifts.second.imag();
  for (int m = i - 2;; --m) {
    const double s = std::abs(h(m, m) - r2) + std::abs(i2) + std::abs(h(m + 1, m));
    const double h21 = h(m + 1, m) / s;
    v[0] = h21 * h(m, m + 1) + (h(m, m) - r1) * ((h(m, m) - r2) / s) - i1 * (i2 / s);
    v[1] = h21 * (h(m, m) + h(m + 1, m + 1) - r1 - r2);
    v[2] = h21 * h(m + 2, m + 1);
    const double norm = std::abs(v[0]) + std::abs(v[1]) + std::abs(v[2]);
    for (int r = 0; r < 3; ++r) v[r] /= norm;
    if (m == low) return m;
    const double coupling = std::abs(h(m, m - 1)) * (std::abs(v[1]) + std::abs(v[2]));
    const double size = std::abs(v[0]) * (std::abs(h(m - 1, m - 1)) + std::abs(h(m, m)) +
                                          std::abs(h(m + 1, m + 1)));
    if (coupling <= kUlp * size) return m;
  }
}

// A Householder reflector I - tau w w', w = (1, v1, v2) (LAPACK dlarfg), that maps x to
// (beta, 0, 0): returns tau, overwrites x with (beta, v1, v2). `length` 2 or 3. The norm
// is taken of x scaled by its 1-norm, which cannot overflow or underflow; with
// std::hypot the eigenvalue stage of the speed benchmark took 39-40 instead of 32-33 ms
// (docs/results/identification.md §8).
double Reflector(int length, double x[3]) {
  const double tail = length == 3 ? x[2] : 0;
  if (x[1] == 0 && tail == 0) return 0;
  const double scale = std::abs(x[0]) + std::abs(x[1]) + std::abs(tail);
  const double a = x[0] / scale, b = x[1] / scale, c = tail / scale;
  const double beta = -std::copysign(scale * std::sqrt(a * a + b * b + c * c), x[0]);
  const double tau = (beta - x[0]) / beta;
  const double inverse = 1 / (x[0] - beta);
  x[1] *= inverse;
  if (length == 3) x[2] *= inverse;
  x[0] = beta;
  return tau;
}

// H <- P H P on rows and columns k .. k+L-1, P = I - tau w w', w = (1, v1[, v2]), within
// the active block low .. i: from the left on columns k .. i, from the right on rows
// low .. min(k+3, i).
template <int L>
void ApplyReflector(Eigen::MatrixXd* hp, int low, int i, int k, const double v[3],
                    double tau) {
  Eigen::MatrixXd& h = *hp;
  const double w1 = v[1], w2 = L == 3 ? v[2] : 0;
  const double t1 = tau * w1, t2 = tau * w2;
  for (int j = k; j <= i; ++j) {
    double* c = &h(k, j);
    const double sum = c[0] + w1 * c[1] + (L == 3 ? w2 * c[2] : 0);
    c[0] -= sum * tau;
    c[1] -= sum * t1;
    if (L == 3) c[2] -= sum * t2;
  }
  double* c0 = &h(0, k);
  double* c1 = &h(0, k + 1);
  double* c2 = &h(0, k + L - 1);
  for (int r = low, last = std::min(k + 3, i); r <= last; ++r) {
    const double sum = c0[r] + w1 * c1[r] + (L == 3 ? w2 * c2[r] : 0);
    c0[r] -= sum * tau;
    c1[r] -= sum * t1;
    if (L == 3) c2[r] -= sum * t2;
  }
}

// One double-shift sweep on the active block low .. i, chasing the bulge from row m
// down (Golub & Van Loan Algorithm 7.5.1, updates kept within the block).
void Sweep(Eigen::MatrixXd* hp, int low, int i, int m, double v[3]) {
  Eigen::MatrixXd& h = *hp;
  for (int k = m; k < i; ++k) {
    const int length = std::min(3, i - k + 1);
    if (k > m) {
      for (int r = 0; r < length; ++r) v[r] = h(k + r, k - 1);
    }
    const double tau = Reflector(length, v);
    if (k > m) {
      h(k, k - 1) = v[0];
      h(k + 1, k - 1) = 0;
      if (k < i - 1) h(k + 2, k - 1) = 0;
    } else if (m > low) {
      h(k, k - 1) *= 1 - tau;  // dlahqr's form of -H(k, k-1), safe when v underflows
    }
    if (length == 3) {
      ApplyReflector<3>(hp, low, i, k, v, tau);
    } else {
      ApplyReflector<2>(hp, low, i, k, v, tau);
    }
  }
}

// The eigenvalues of [a b; c d], +Im first for a complex pair; a real pair in a stable
// form (no cancellation in the smaller one).
void TwoByTwoEigenvalues(double a, double b, double c, double d, std::complex<double>* e1,
                         std::complex<double>* e2) {
  const double p = 0.5 * (a - d);
  const double scale = std::max({std::abs(p), std::abs(b), std::abs(c)});
  if (scale == 0) {
    *e1 = a, *e2 = d;
    return;
  }
  const double disc = (p / scale) * (p / scale) + (b / scale) * (c / scale);
  if (disc < 0) {
    const double im = scale * std::sqrt(-disc);
    *e1 = {d + p, im}, *e2 = {d + p, -im};
    return;
  }
  const double z = p + std::copysign(scale * std::sqrt(disc), p);
  *e1 = d + z;
  *e2 = z != 0 ? d - (b / z) * c : d;
}

}  // namespace

bool HessenbergEigenvalues(Eigen::MatrixXd* hp, Eigen::VectorXcd* values) {
  Eigen::MatrixXd& h = *hp;
  const int n = static_cast<int>(h.rows());
  values->resize(n);
  for (int j = 0; j < n; ++j) h.col(j).tail(std::max(0, n - j - 2)).setZero();
  const double small =
      std::numeric_limits<double>::min() * (std::max(n, 1) / kUlp);  // dlahqr's smlnum
  const int max_sweeps = 30 * std::max(10, n);
  for (int i = n - 1; i >= 0;) {
    int low = 0;  // the block above low is split off and no sweep touches it
    for (int sweeps = 0;; ++sweeps) {
      low = DeflationPoint(h, low, i, small);
      if (low > 0) h(low, low - 1) = 0;
      if (low >= i - 1) break;  // a 1 x 1 or 2 x 2 block has split off
      if (sweeps == max_sweeps) return false;
      double v[3];
      const Shifts shifts = SweepShifts(h, low, i, sweeps + 1);
      Sweep(&h, low, i, SweepStart(h, low, i, shifts, v), v);
    }
    if (low == i) {
      (*values)(i) = h(i, i);
    } else {
      TwoByTwoEigenvalues(h(i - 1, i - 1), h(i - 1, i), h(i, i - 1), h(i, i),
                          &(*values)(i - 1), &(*values)(i));
    }
    i = low - 1;
  }
  return true;
}

}  // namespace suspcal::internal
