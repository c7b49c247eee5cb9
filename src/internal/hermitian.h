// Packing of Hermitian residual matrices into reals for least squares.
#ifndef SUSPCAL_INTERNAL_HERMITIAN_H_
#define SUSPCAL_INTERNAL_HERMITIAN_H_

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

// The m² reals of docs/spectral_fit.md eq. 11.2 from the entries in packed order: each
// diagonal entry's real part, then sqrt(2) Re and sqrt(2) Im of each entry above it,
// so that their squared sum is ||E||_F²; each times `scale`, written `stride` apart.
inline void PackHermitianEntries(const std::complex<double>* entries, Eigen::Index m,
                                 double scale, double* out, int stride) {
  const double root2 = std::sqrt(2.0) * scale;
  Eigen::Index r = 0, e = 0;
  for (; e < m; ++e) out[stride * r++] = scale * entries[e].real();
  for (; e < m * (m + 1) / 2; ++e) {
    out[stride * r++] = root2 * entries[e].real();
    out[stride * r++] = root2 * entries[e].imag();
  }
}

// The same from the matrix itself.
inline void PackHermitian(const Eigen::MatrixXcd& e, double scale, double* out,
                          int stride) {
  Eigen::VectorXcd entries(e.rows() * (e.rows() + 1) / 2);
  ForEachPackedEntry(e.rows(), [&](Eigen::Index k, Eigen::Index i, Eigen::Index j) {
    entries(k) = e(i, j);
  });
  PackHermitianEntries(entries.data(), e.rows(), scale, out, stride);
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
