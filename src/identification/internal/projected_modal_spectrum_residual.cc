// Variable projection of the modal refinement (docs/identification.md §6b, eq. 6.20).
#include "identification/internal/projected_modal_spectrum_residual.h"

#include <Eigen/SVD>
#include <algorithm>

namespace suspcal::internal {
namespace {

// A singular value of the scaled linear columns below this fraction of the largest is
// a dependent direction, left out.
constexpr double kDependent = 1e-8;

}  // namespace

ProjectedModalSpectrumResidual::ProjectedModalSpectrumResidual(
    const ModalSpectrumResidual* full)
    : full_(full) {
  const ModalSpectrumModel& model = full->model();
  const int shape_and_pole = 2 * model.channels();
  for (int a = 0; a < model.num_parameters(); ++a) {
    const bool mode_part = a < model.BackgroundOffset();
    const bool nonlinear =
        mode_part &&
        a - model.ModeOffset(a / model.parameters_per_mode()) < shape_and_pole;
    (nonlinear ? nonlinear_ : linear_).push_back(a);
  }
  set_num_residuals(full->num_residuals());
  mutable_parameter_block_sizes()->push_back(num_nonlinear());
}

std::vector<double> ProjectedModalSpectrumResidual::Nonlinear(
    const std::vector<double>& theta) const {
  std::vector<double> x;
  for (int a : nonlinear_) x.push_back(theta[a]);
  return x;
}

std::vector<double> ProjectedModalSpectrumResidual::Theta(
    const double* x, const Eigen::VectorXd& linear) const {
  std::vector<double> theta(full_->model().num_parameters(), 0.0);
  for (size_t a = 0; a < nonlinear_.size(); ++a) theta[nonlinear_[a]] = x[a];
  for (Eigen::Index a = 0; a < linear.size(); ++a) theta[linear_[a]] = linear(a);
  return theta;
}

std::vector<double> ProjectedModalSpectrumResidual::Full(const double* x) const {
  return Theta(x, ProjectAt(x).beta);
}

const ProjectedModalSpectrumResidual::Projection&
ProjectedModalSpectrumResidual::ProjectAt(const double* x) const {
  if (cached_.whitening == full_->whitening() && cached_.x.size() == nonlinear_.size() &&
      std::equal(cached_.x.begin(), cached_.x.end(), x)) {
    return cached_;
  }
  const int n = num_residuals(), p = full_->model().num_parameters();
  // The residual is affine in β: its value at β = 0 and ∂r/∂β (independent of β).
  const std::vector<double> theta = Theta(x, Eigen::VectorXd());
  Projection& c = cached_;
  c.x.assign(x, x + nonlinear_.size());
  c.whitening = full_->whitening();
  c.r0.resize(n);
  RowMatrix whole(n, p);
  const double* parameters[] = {theta.data()};
  double* jacobians[] = {whole.data()};
  full_->Evaluate(parameters, c.r0.data(), jacobians);
  Eigen::MatrixXd linear = whole(Eigen::all, linear_);
  const Eigen::VectorXd scale = linear.colwise().norm().transpose().unaryExpr(
      [](double v) { return v > 0 ? 1 / v : 0.0; });
  linear *= scale.asDiagonal();
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(linear,
                                           Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();
  Eigen::Index rank = 0;
  while (rank < s.size() && s(rank) > kDependent * s(0)) ++rank;
  c.u = svd.matrixU().leftCols(rank);
  // β = -J_β⁺ r₀, the least-norm solution in the scaled unknowns.
  const Eigen::VectorXd coefficients =
      (c.u.transpose() * c.r0).cwiseQuotient(s.head(rank));
  c.beta = -(scale.asDiagonal() * (svd.matrixV().leftCols(rank) * coefficients));
  return c;
}

Eigen::MatrixXd ProjectedModalSpectrumResidual::Project(const Projection& at,
                                                        const Eigen::MatrixXd& m) {
  return m - at.u * (at.u.transpose() * m);
}

bool ProjectedModalSpectrumResidual::Evaluate(double const* const* parameters,
                                              double* residuals,
                                              double** jacobians) const {
  const Projection& at = ProjectAt(parameters[0]);
  const int n = num_residuals();
  Eigen::Map<Eigen::VectorXd>(residuals, n) = Project(at, at.r0);
  if (jacobians == nullptr || jacobians[0] == nullptr) return true;
  // Kaufman's Jacobian: P⊥ ∂r/∂x at the solved β.
  const std::vector<double> theta = Theta(parameters[0], at.beta);
  RowMatrix whole(n, full_->model().num_parameters());
  Eigen::VectorXd r(n);
  const double* full_parameters[] = {theta.data()};
  double* full_jacobians[] = {whole.data()};
  full_->Evaluate(full_parameters, r.data(), full_jacobians);
  Eigen::Map<RowMatrix>(jacobians[0], n, num_nonlinear()) =
      Project(at, whole(Eigen::all, nonlinear_));
  return true;
}

}  // namespace suspcal::internal
