// The eigenvalues of an upper Hessenberg matrix by the implicit double-shift QR
// algorithm, without its Schur form (docs/identification.md §3, eq. 3.9).
#ifndef SUSPCAL_IDENTIFICATION_INTERNAL_HESSENBERG_QR_H_
#define SUSPCAL_IDENTIFICATION_INTERNAL_HESSENBERG_QR_H_

#include <Eigen/Core>

namespace suspcal::internal {

// Francis' double-shift QR on H (n x n, upper Hessenberg; the entries below its
// subdiagonal are ignored), as LAPACK's dlahqr computes eigenvalues only (wantt =
// false): each sweep updates only the active, not yet deflated block, not the whole
// Schur form. With the Hessenberg forms, 0.64 of the time of Eigen's RealSchur on the
// SSI benchmark's system matrices (docs/results/identification.md §8). Deflation by the
// criterion of Ahues & Tisseur (LAPACK Working Note 122, 1997). Overwrites `h`. Returns
// false, leaving `values` unspecified, when an eigenvalue has not converged in
// 30 max(10, n) sweeps. A complex pair is stored +Im first; the eigenvalues are in the
// order they deflate, from the bottom of H up. O(n³); NaN or inf in H gives a NaN
// eigenvalue or non-convergence.
bool HessenbergEigenvalues(Eigen::MatrixXd* h, Eigen::VectorXcd* values);

}  // namespace suspcal::internal

#endif  // SUSPCAL_IDENTIFICATION_INTERNAL_HESSENBERG_QR_H_
