#include "simulation/internal/whittle.h"

#include <Eigen/Cholesky>
#include <cassert>

namespace suspcal::internal {

Eigen::MatrixXd WhittleInformation(const SpectralModel& model, int parameters,
                                   double duration, double low, double high, int points) {
  assert(parameters > 0 && points > 0 && high > low);
  Eigen::MatrixXd information = Eigen::MatrixXd::Zero(parameters, parameters);
  Eigen::MatrixXcd spectrum;
  std::vector<Eigen::MatrixXcd> derivatives(parameters);
  std::vector<Eigen::MatrixXcd> whitened(parameters);  // S⁻¹ ∂_a S
  const double step = (high - low) / points;           // Hz
  for (int k = 0; k < points; ++k) {
    model(low + (k + 0.5) * step, &spectrum, &derivatives);
    const Eigen::LLT<Eigen::MatrixXcd> factor(spectrum);
    assert(factor.info() == Eigen::Success);
    for (int a = 0; a < parameters; ++a) whitened[a] = factor.solve(derivatives[a]);
    for (int a = 0; a < parameters; ++a) {
      for (int b = 0; b <= a; ++b) {
        // tr(W_a W_b) = sum_ij W_a(i, j) W_b(j, i).
        information(a, b) +=
            whitened[a].cwiseProduct(whitened[b].transpose()).sum().real();
      }
    }
  }
  const Eigen::MatrixXd symmetric = information.selfadjointView<Eigen::Lower>();
  return duration * step * symmetric;
}

}  // namespace suspcal::internal
