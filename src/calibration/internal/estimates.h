// The estimates of a fit's free vehicle values from its minimum and the covariance of
// their logarithms, shared by the modal, spectral and joint fits.
#ifndef SUSPCAL_CALIBRATION_INTERNAL_ESTIMATES_H_
#define SUSPCAL_CALIBRATION_INTERNAL_ESTIMATES_H_

#include <Eigen/Core>
#include <functional>
#include <utility>
#include <vector>

#include "suspcal/calibration/calibration.h"
#include "suspcal/vehicle/parameters.h"

namespace suspcal::internal {

// How the estimates of `free` are judged.
struct EstimateRules {
  // The bounds of each theta_k = ln(value / nominal), lower and upper.
  std::function<std::pair<double, double>(const FreeParameter&)> log_bounds;
  // A value whose sigma(ln) exceeds this is not determined by the data.
  double max_determined_log_std = 0;
  // Per parameter (or empty): in the null space of the fit's information, so
  // undetermined whatever its sigma, which is then infinite.
  std::vector<bool> in_null_space;
};

// A theta this close to its bound (in ln) is at it.
inline constexpr double kAtBound = 1e-6;

// Appends to summary->parameters the estimate of each of `free` (the head of `theta`,
// in summary->fitted), with sigma(ln) from the diagonal of `log_covariance` (n x n, as
// scaled for the summary), and sets summary->correlation from it.
void FillEstimates(const Vehicle& nominal, const std::vector<FreeParameter>& free,
                   const double* theta, const Eigen::MatrixXd& log_covariance,
                   const EstimateRules& rules, CalibrationSummary* summary);

}  // namespace suspcal::internal

#endif  // SUSPCAL_CALIBRATION_INTERNAL_ESTIMATES_H_
