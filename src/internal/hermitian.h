// Packing of Hermitian residual matrices into reals for least squares.
#ifndef SUSPCAL_INTERNAL_HERMITIAN_H_
#define SUSPCAL_INTERNAL_HERMITIAN_H_

#include <Eigen/Core>
#include <cmath>

namespace suspcal::internal {

// The entries of a Hermitian matrix as m² reals (docs/spectral_fit.md eq. 11.2): the
// diagonal, then sqrt(2) Re and sqrt(2) Im of each entry above it, so that their
// squared sum is ||E||_F²; each times `scale`, written `stride` apart.
inline void PackHermitian(const Eigen::MatrixXcd& e, double scale, double* out,
                          int stride) {
  const int m = static_cast<int>(e.rows());
  const double root2 = std::sqrt(2.0) * scale;
  int r = 0;
  for (int i = 0; i < m; ++i) out[stride * r++] = scale * e(i, i).real();
  for (int i = 0; i < m; ++i) {
    for (int j = i + 1; j < m; ++j) {
      out[stride * r++] = root2 * e(i, j).real();
      out[stride * r++] = root2 * e(i, j).imag();
    }
  }
}

}  // namespace suspcal::internal

#endif  // SUSPCAL_INTERNAL_HERMITIAN_H_
