// What the single-vehicle and the joint fleet calibration share: the freed values, the
// targets built from identified modes, the loss and the mode-fit table.
#ifndef SUSPCAL_CALIBRATION_INTERNAL_CALIBRATION_SETUP_H_
#define SUSPCAL_CALIBRATION_INTERNAL_CALIBRATION_SETUP_H_

#include <ceres/loss_function.h>
#include <ceres/problem.h>

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "calibration/internal/modal_residual.h"
#include "suspcal/calibration/calibration.h"

namespace suspcal::internal {

// The values `options` frees: the corner springs, the corner dampers, then the optional
// tyre stiffnesses and inertias.
std::vector<FreeParameter> FreeParametersOf(const CalibrationOptions& options);

// The targets of the modes whose label parses (and is a body mode unless
// options.use_hop_modes), with the options' sigma floors and shape sigma.
std::vector<internal::ModeTarget> TargetsOf(const std::vector<IdentifiedMode>& modes,
                                            const std::vector<std::string>& labels,
                                            const CalibrationOptions& options);

// The Jacobian of all of `problem`'s residuals at its parameters' current values
// (residuals x parameters), dense.
Eigen::MatrixXd DenseJacobian(ceres::Problem* problem);

// The Huber loss of eq. 3.1, or null for plain least squares.
std::unique_ptr<ceres::LossFunction> MakeLoss(const CalibrationOptions& options);

// Every identified mode with its label and the paired mode of `fitted`.
std::vector<ModeFit> ModeFits(const Vehicle& fitted, const SensorLayout& layout,
                              const std::vector<IdentifiedMode>& modes,
                              const std::vector<std::string>& labels,
                              const std::vector<internal::ModeTarget>& targets);

}  // namespace suspcal::internal

#endif  // SUSPCAL_CALIBRATION_INTERNAL_CALIBRATION_SETUP_H_
