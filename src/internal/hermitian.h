// Whitening and packing of Hermitian residual matrices into reals for least squares.
#ifndef SUSPCAL_INTERNAL_HERMITIAN_H_
#define SUSPCAL_INTERNAL_HERMITIAN_H_

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <complex>

namespace suspcal::internal {

// The packed order of an m x m Hermitian matrix's entries: the diagonal, then the
// entries above it row by row; visit(e, i, j) for the e-th, m(m + 1)/2 in all.
template <typename Visit>
void ForEachPackedEntry(Eigen::Index m, const Visit& visit) {
  Eigen::Index e = 0;
  for (Eigen::Index i = 0; i < m; ++i) visit(e++, i, i);
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = i + 1; j < m; ++j) visit(e++, i, j);
  }
}

// The m² reals of docs/spectral_fit.md eq. 11.2: each diagonal entry's real part, then
// sqrt(2) Re and sqrt(2) Im of each entry above it, so that their squared sum is
// ||E||_F²; each times `scale`, written `stride` apart. This writes the reals of the
// e-th entry (packed order), v.
inline void WritePackedEntry(Eigen::Index e, Eigen::Index m, std::complex<double> v,
                             double scale, double* out, int stride) {
  if (e < m) {
    out[stride * e] = scale * v.real();
    return;
  }
  const double root2 = std::sqrt(2.0) * scale;
  const Eigen::Index r = m + 2 * (e - m);
  out[stride * r] = root2 * v.real();
  out[stride * (r + 1)] = root2 * v.imag();
}

// All of them, from the m(m + 1)/2 entries in packed order.
inline void PackHermitianEntries(const std::complex<double>* entries, Eigen::Index m,
                                 double scale, double* out, int stride) {
  for (Eigen::Index e = 0; e < m * (m + 1) / 2; ++e)
    WritePackedEntry(e, m, entries[e], scale, out, stride);
}

// All of them, from the matrix.
inline void PackHermitian(const Eigen::MatrixXcd& e, double scale, double* out,
                          int stride) {
  ForEachPackedEntry(e.rows(), [&](Eigen::Index k, Eigen::Index i, Eigen::Index j) {
    WritePackedEntry(k, e.rows(), e(i, j), scale, out, stride);
  });
}

// The whitening W = L⁻¹ of a Hermitian positive definite S = L Lᴴ (Cholesky), so that
// W S Wᴴ = I; false, with *w untouched, when S is not positive definite.
inline bool Whitening(const Eigen::MatrixXcd& s, Eigen::MatrixXcd* w) {
  const Eigen::LLT<Eigen::MatrixXcd> factor(s);
  if (factor.info() != Eigen::Success) return false;
  *w = factor.matrixL().solve(Eigen::MatrixXcd::Identity(s.rows(), s.cols()));
  return true;
}

// The map vec(X) -> the packed entries of W X Wᴴ, as an m(m + 1)/2 x m² matrix: the
// rows of conj(W) ⊗ W (column-major vec) for those entries, entry (i + m j, a + m b)
// of which is W(i, a) conj(W(j, b)). One product with it whitens many matrices at once.
inline Eigen::MatrixXcd PackedWhitening(const Eigen::MatrixXcd& w) {
  const Eigen::Index m = w.rows();
  Eigen::MatrixXcd k(m * (m + 1) / 2, m * m);
  ForEachPackedEntry(m, [&](Eigen::Index r, Eigen::Index i, Eigen::Index j) {
    for (Eigen::Index b = 0; b < m; ++b) {
      for (Eigen::Index a = 0; a < m; ++a) k(r, a + m * b) = w(i, a) * std::conj(w(j, b));
    }
  });
  return k;
}

}  // namespace suspcal::internal

#endif  // SUSPCAL_INTERNAL_HERMITIAN_H_
