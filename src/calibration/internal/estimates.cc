#include "calibration/internal/estimates.h"

#include <cmath>
#include <limits>

namespace suspcal::internal {

void FillEstimates(const Vehicle& nominal, const std::vector<FreeParameter>& free,
                   const double* theta, const Eigen::MatrixXd& log_covariance,
                   const EstimateRules& rules, CalibrationSummary* summary) {
  const int n = static_cast<int>(free.size());
  const Eigen::VectorXd log_std =
      log_covariance.diagonal().head(n).cwiseMax(0).cwiseSqrt();
  for (int k = 0; k < n; ++k) {
    const bool null = !rules.in_null_space.empty() && rules.in_null_space[k];
    ParameterEstimate p;
    p.name = free[k].Name();
    p.nominal = free[k].Get(nominal);
    p.value = free[k].Get(summary->fitted);
    p.log_std = null ? std::numeric_limits<double>::infinity() : log_std(k);
    p.std_dev = p.value * p.log_std;
    p.determined = !null && p.log_std <= rules.max_determined_log_std;
    const auto [lower, upper] = rules.log_bounds(free[k]);
    p.at_lower_bound = theta[k] <= lower + kAtBound;
    p.at_bound = p.at_lower_bound || theta[k] >= upper - kAtBound;
    summary->parameters.push_back(p);
  }
  summary->correlation = Eigen::MatrixXd::Identity(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double d = log_std(i) * log_std(j);
      if (i != j && d > 0 && std::isfinite(d))
        summary->correlation(i, j) = log_covariance(i, j) / d;
    }
  }
}

}  // namespace suspcal::internal
