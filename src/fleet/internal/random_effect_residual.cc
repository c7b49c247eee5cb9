#include "fleet/internal/random_effect_residual.h"

#include <algorithm>

namespace suspcal::internal {

RandomEffectResidual::RandomEffectResidual(const std::vector<double>* spread,
                                           std::vector<bool> tied)
    : spread_(spread), tied_(std::move(tied)) {
  const int n = static_cast<int>(tied_.size());
  set_num_residuals(n);
  mutable_parameter_block_sizes()->assign({n, n});
}

bool RandomEffectResidual::Evaluate(double const* const* parameters, double* residuals,
                                    double** jacobians) const {
  const int n = static_cast<int>(tied_.size());
  const double* theta = parameters[0];
  const double* mu = parameters[1];
  for (int j = 0; j < n; ++j) {
    const double weight = tied_[j] ? 1 / (*spread_)[j] : 0;
    residuals[j] = weight * (theta[j] - mu[j]);
    for (int b = 0; b < 2; ++b) {
      if (jacobians == nullptr || jacobians[b] == nullptr) continue;
      double* row = jacobians[b] + j * n;  // row-major n x n
      std::fill(row, row + n, 0.0);
      row[j] = b == 0 ? weight : -weight;
    }
  }
  return true;
}

}  // namespace suspcal::internal
