// The numerical core of SSI, exposed to the tests: the subspace matrix, the system
// matrices of one order, and the first-order gradient of a pole's f and zeta with
// respect to the subspace matrix. docs/identification.md §3 and §6.
#ifndef SUSPCAL_IDENTIFICATION_INTERNAL_SSI_CORE_H_
#define SUSPCAL_IDENTIFICATION_INTERNAL_SSI_CORE_H_

#include <Eigen/Core>
#include <cmath>
#include <complex>

#include "suspcal/identification/ssi.h"
#include "suspcal/recording/correlation.h"

namespace suspcal::internal {

// H = T W (eq. 3.2 / 3.5): T the block Toeplitz matrix of lags 1..2i-1 (il x il), W the
// identity for SSI-cov (`weight` left empty) or L11^-T of the past Gram for SSI-data.
struct SubspaceMatrix {
  Eigen::MatrixXd h;
  Eigen::MatrixXd weight;  // empty = identity
};

// T(r, c) = R_{i + r - c + s - 1} (eq. 3.1, 3.7) from the whole-record correlations, or
// from block b: lags s .. s + 2i - 2 for first lag s >= 1.
Eigen::MatrixXd BlockToeplitz(const Correlations& c, int block_rows, int first_lag = 1,
                              int block = -1);
// With first lag s, SSI-data's future rows start s - 1 samples after the past ones end.
SubspaceMatrix BuildSubspaceMatrix(const Correlations& c, SsiMethod method,
                                   int block_rows, int first_lag = 1);

// The left singular vectors and singular values of H (square, il x il), shared by all
// orders, from the symmetric eigenproblem H H' = U S² U' (eq. 3.2), at a quarter of a
// full SVD's cost. Squaring limits the relative accuracy of sigma_k to about
// eps (sigma_1 / sigma_k)², which matters only far below the orders' sigma_k.
struct SubspaceSvd {
  Eigen::MatrixXd u;  // il x il, columns by decreasing singular value
  Eigen::VectorXd s;  // il, decreasing
};
SubspaceSvd DecomposeSubspace(const Eigen::MatrixXd& h);

// A and C of order n from the shift invariance of O = U_n S_n^1/2 (eq. 3.3).
struct SystemMatrices {
  Eigen::MatrixXd a;  // n x n
  Eigen::MatrixXd c;  // l x n
};

// All orders up to max_order from one QR (Doehler & Mevel 2012, eq. 3.3): with
// O_up = Q R for the largest order, A_n = R_nn^-1 (Q' O_down)_nn.
class MultiOrderSystems {
 public:
  MultiOrderSystems(const SubspaceSvd& svd, int channels, int max_order);
  SystemMatrices At(int order) const;

 private:
  Eigen::MatrixXd r_;       // max x max, upper triangular
  Eigen::MatrixXd q_down_;  // Q' O_down, max x max
  Eigen::MatrixXd c_;       // l x max
};

// The eigenvalues of A_n and the shapes C_n psi of the chosen ones (eq. 3.4, 3.8, 3.9):
// A's Hessenberg form H = Q' A Q, its eigenvalues by double-shift QR without the Schur
// form (HessenbergEigenvalues), then an eigenvector only where it is asked for, by
// inverse iteration on H. A stabilisation diagram needs the shapes of the poles in the
// band only, about half of them (docs/results/identification.md §8).
class SystemEigenSolver {
 public:
  explicit SystemEigenSolver(const SystemMatrices& m);
  bool converged() const { return converged_; }
  // In the order they deflate, from the bottom of H up; a complex pair has +Im first.
  const Eigen::VectorXcd& eigenvalues() const { return values_; }
  // C psi for the right eigenvector psi of eigenvalue k, unit norm, arbitrary phase.
  Eigen::VectorXcd Shape(Eigen::Index k) const;

 private:
  // n x n upper Hessenberg, by rows: inverse iteration works on rows.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> h_;
  double tiny_ = 0;     // eps ||H||_F, for the inverse iteration's pivots and growth
  Eigen::MatrixXd cq_;  // l x n: C Q
  Eigen::VectorXcd values_;
  bool converged_ = false;
};

// |z|² and |z| of eigenvalues, poles and pivots in the inner loops: libstdc++'s
// std::norm and std::abs of a complex double go through hypot, which guards against
// overflow that these values (at most a few thousand) cannot reach; with them SSI-cov's
// speed benchmark took 50 instead of 47-48 ms (docs/results/identification.md §8).
inline double SquaredModulus(std::complex<double> z) {
  return z.real() * z.real() + z.imag() * z.imag();
}
inline double Modulus(std::complex<double> z) { return std::sqrt(SquaredModulus(z)); }

// Continuous pole and (f, zeta) of a discrete eigenvalue mu at `sample_rate_hz` (eq. 3.4).
std::complex<double> ContinuousPole(std::complex<double> mu, double sample_rate_hz);

// The pole of order n nearest to `target` (continuous, 1/s): its (f, zeta) and the
// gradients dF/dH, dZeta/dH (il x il) such that df = <grad_f, dH> to first order
// (eq. 6.1-6.6), with `svd` the decomposition of `h`.
struct PoleSensitivity {
  std::complex<double> lambda;
  double frequency_hz = 0;
  double damping_ratio = 0;
  Eigen::MatrixXd grad_frequency;
  Eigen::MatrixXd grad_damping;
};
PoleSensitivity PoleGradient(const Eigen::MatrixXd& h, const SubspaceSvd& svd,
                             int channels, int order, double sample_rate_hz,
                             std::complex<double> target);

}  // namespace suspcal::internal

#endif  // SUSPCAL_IDENTIFICATION_INTERNAL_SSI_CORE_H_
