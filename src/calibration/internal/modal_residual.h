// The calibration residual: a 7-DOF model's modes against identified modes, with its
// exact Jacobian from the eigenvalue and eigenvector sensitivities of the first-order
// form. Formulas: docs/calibration.md §2 (eqs. 2.1-2.9).
#ifndef SUSPCAL_CALIBRATION_INTERNAL_MODAL_RESIDUAL_H_
#define SUSPCAL_CALIBRATION_INTERNAL_MODAL_RESIDUAL_H_

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/parameters.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal::internal {

// An identified mode to fit, paired with the model mode of label `label`.
struct ModeTarget {
  ModeLabel label = ModeLabel::kBounce;
  double frequency_hz = 0;       // Hz
  double frequency_std = 0;      // Hz, > 0
  double damping_ratio = 0;      // 1
  double damping_ratio_std = 0;  // 1, > 0
  Eigen::VectorXcd shape;  // at the sensors (any scale, displacement or acceleration)
  double shape_std = 0;    // per component of the unit-norm shape, > 0
};

// Residuals of one target, in this order (eq. 2.7):
//   (f_model - f) / sigma_f,  (zeta_model - zeta) / sigma_zeta,
//   Re r / sigma_shape (sensors), Im r / sigma_shape (sensors),
// with r = (I - P) q the part of the unit-norm identified shape q outside the model
// shapes' span (P its orthogonal projector, eq. 2.5). The model span is the one mode of
// the label for a body mode and the axle's two hop modes for a hop (a nearly repeated
// pair is compared as a subspace); a hop's f and zeta are those of the axle's hop mode
// nearest to it in the complex plane, the two hops of an axle being assigned jointly
// (eq. 2.6).
//
// One parameter block: theta (dim parameters.size()).
class ModalResidual final : public ceres::CostFunction {
 public:
  ModalResidual(const Vehicle& nominal, const SensorLayout& layout,
                std::vector<FreeParameter> parameters, std::vector<ModeTarget> targets);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  // The same with plain arrays: residuals (num_residuals()) and, when not null, the
  // row-major Jacobian d residual / d theta (num_residuals() x parameters). False when
  // theta gives an invalid vehicle or the eigenvalue problem fails.
  bool Compute(const double* theta, double* residuals, double* jacobian) const;

  int num_parameters() const { return static_cast<int>(parameters_.size()); }
  static int ResidualsPerTarget(int sensors) { return 2 + 2 * sensors; }

 private:
  Vehicle nominal_;
  Eigen::MatrixXd sensor_rows_;  // sensors x 14: ModalOutputRows of the layout
  std::vector<FreeParameter> parameters_;
  std::vector<ModeTarget> targets_;
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_CALIBRATION_INTERNAL_MODAL_RESIDUAL_H_
