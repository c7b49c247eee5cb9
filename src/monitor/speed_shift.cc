#include "suspcal/monitor/speed_shift.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>

#include "monitor/internal/model_hankel.h"
#include "suspcal/error.h"
#include "suspcal/monitor/distributions.h"

namespace suspcal {

using internal::CheckModelInputs;
using internal::RoadAt;

Eigen::VectorXd SpeedShift(const MonitorReference& reference, const Vehicle& nominal,
                           const SensorLayout& layout, double reference_speed,
                           double test_speed) {
  CheckModelInputs(reference, nominal, layout);
  const int order = static_cast<int>(reference.subspace.cols());
  const Eigen::MatrixXd shift =
      reference.null_space.transpose() *
      (internal::ModelProjector(nominal, layout, RoadAt(test_speed), reference, order) -
       internal::ModelProjector(nominal, layout, RoadAt(reference_speed), reference,
                                order)) *
      reference.subspace;
  return Eigen::Map<const Eigen::VectorXd>(shift.data(), shift.size());
}

MonitorResult ShiftResidual(const MonitorResult& result, const Eigen::VectorXd& shift) {
  if (shift.size() != result.residual.size()) {
    ThrowBadInput(fmt::format("a shift of {} residuals for a test result of {}",
                              shift.size(), result.residual.size()));
  }
  MonitorResult shifted = result;
  shifted.residual = result.residual - shift;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(result.covariance);
  shifted.chi2 = shifted.residual.dot(ldlt.solve(shifted.residual));
  shifted.p_value = MonitorPValue(shifted.chi2, shifted.dof, shifted.covariance_dof);
  shifted.alarm = shifted.chi2 > shifted.threshold;
  return shifted;
}

}  // namespace suspcal
