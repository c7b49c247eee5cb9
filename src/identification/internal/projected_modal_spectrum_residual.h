// The modal refinement residual with its linear unknowns projected out (variable
// projection; Golub & Pereyra, SIAM J. Numer. Anal. 10, 1973; the Jacobian of Kaufman,
// BIT 15, 1975). The model spectrum of eq. 6.12 (and 6.19) is linear in the
// participations, the delay terms' vectors and the backgrounds once the poles and shapes
// are given, so at every evaluation those are solved for by linear least squares and
// only the poles and shapes are left to the nonlinear solver: 2l unknowns a mode
// instead of 4l (8l with the delay). Formulas: docs/identification.md §6b, eq. 6.20.
#ifndef SUSPCAL_IDENTIFICATION_INTERNAL_PROJECTED_MODAL_SPECTRUM_RESIDUAL_H_
#define SUSPCAL_IDENTIFICATION_INTERNAL_PROJECTED_MODAL_SPECTRUM_RESIDUAL_H_

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "identification/internal/modal_spectrum_residual.h"

namespace suspcal::internal {

// One parameter block x: per mode, f (Hz), ζ and the shape's 2(l - 1) free reals, in
// the order of ModalSpectrumModel's θ. Residuals: those of `full` (eq. 6.13) at the
// linear unknowns β that minimise them for x,
//   r(x) = P⊥(x) r₀(x),   P⊥ = I - U Uᵀ,
// r₀ the residual at β = 0 and U an orthonormal basis of the columns of ∂r/∂β (scaled
// to unit norm; directions whose singular value is below 10⁻⁸ of the largest are left
// out, and β is the least-norm solution: it stays within 10⁸ times the residual in the
// scaled unknowns, where the nearly redundant delay terms of eq. 6.19 would take any
// value). The Jacobian is P⊥ ∂r/∂x at that β
// (Kaufman's). With no direction left out, Jᵀr is the exact gradient of ½‖r(x)‖² and
// JᵀJ the information of x with β profiled out (the Schur complement of β).
class ProjectedModalSpectrumResidual final : public ceres::CostFunction {
 public:
  // `full` must outlive this; its whitening is the one in use at each evaluation.
  explicit ProjectedModalSpectrumResidual(const ModalSpectrumResidual* full);

  int num_nonlinear() const { return static_cast<int>(nonlinear_.size()); }
  // Index of mode r's f in x.
  int ModeOffset(int r) const { return r * 2 * full_->model().channels(); }
  // x of a full θ.
  std::vector<double> Nonlinear(const std::vector<double>& theta) const;
  // The full θ of x: its poles and shapes, and the linear unknowns that minimise the
  // residual there.
  std::vector<double> Full(const double* x) const;

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  using RowMatrix =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  // The linear least squares at x: r₀, an orthonormal basis U of the independent
  // columns of ∂r/∂β, and β.
  struct Projection {
    std::vector<double> x;
    int whitening = -1;  // ModalSpectrumResidual::whitening() at the time
    Eigen::VectorXd r0;
    Eigen::MatrixXd u;  // residuals x rank
    Eigen::VectorXd beta;
  };
  // θ with x's entries and `linear` (zero when empty).
  std::vector<double> Theta(const double* x, const Eigen::VectorXd& linear) const;
  // The projection at x, kept for the next call: Ceres evaluates a trial point's
  // residuals, then its Jacobian at the same point. Not for concurrent evaluation.
  const Projection& ProjectAt(const double* x) const;
  // P⊥ m = m - U Uᵀ m.
  static Eigen::MatrixXd Project(const Projection& at, const Eigen::MatrixXd& m);

  const ModalSpectrumResidual* full_;
  std::vector<int> nonlinear_, linear_;  // indices into θ
  mutable Projection cached_;
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_IDENTIFICATION_INTERNAL_PROJECTED_MODAL_SPECTRUM_RESIDUAL_H_
