// Whittle's asymptotic Fisher information of a stationary Gaussian vector process from
// its spectral matrix and the matrix's derivatives (docs/spectral_fit.md eq. 10.1).
#ifndef SUSPCAL_SIMULATION_INTERNAL_WHITTLE_H_
#define SUSPCAL_SIMULATION_INTERNAL_WHITTLE_H_

#include <Eigen/Core>
#include <functional>
#include <vector>

namespace suspcal::internal {

// Writes, at frequency f (Hz), the two-sided spectral matrix S(f) (channels x channels,
// Hermitian positive definite) and its derivative with respect to each parameter.
using SpectralModel = std::function<void(double f, Eigen::MatrixXcd* s,
                                         std::vector<Eigen::MatrixXcd>* derivatives)>;

// F_ab = T ∫ Re tr(S⁻¹ ∂_a S S⁻¹ ∂_b S) df over [low, high] Hz and its mirror image
// (eq. 10.1), by the midpoint rule on `points` points; T = `duration`, s. Returns the
// parameters x parameters information matrix.
Eigen::MatrixXd WhittleInformation(const SpectralModel& model, int parameters,
                                   double duration, double low, double high, int points);

}  // namespace suspcal::internal

#endif  // SUSPCAL_SIMULATION_INTERNAL_WHITTLE_H_
