// The hierarchical (random-effects) term of the joint fleet fit: one vehicle's log
// parameters tied to the fleet's means. docs/fleet.md §5 (eq. 8.7).
#ifndef SUSPCAL_FLEET_INTERNAL_RANDOM_EFFECT_RESIDUAL_H_
#define SUSPCAL_FLEET_INTERNAL_RANDOM_EFFECT_RESIDUAL_H_

#include <ceres/cost_function.h>

#include <vector>

namespace suspcal::internal {

// Residuals r_j = t_j (theta_j - mu_j) / tau_j, j = 0 .. n-1, where theta is one
// vehicle's ln(value / nominal), mu the fleet's mean of it and tau the fleet's spread
// (the standard deviation of ln value over the vehicles; dimensionless), t_j 1 for a part
// tied to the fleet and 0 for one left untied (an outlier). The spreads are read through
// `spread` at each evaluation, so the caller may update them between solves.
//
// Two parameter blocks: theta (n), mu (n).
class RandomEffectResidual final : public ceres::CostFunction {
 public:
  RandomEffectResidual(const std::vector<double>* spread, std::vector<bool> tied);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const std::vector<double>* spread_;
  std::vector<bool> tied_;
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_FLEET_INTERNAL_RANDOM_EFFECT_RESIDUAL_H_
