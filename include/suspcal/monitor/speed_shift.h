// A test record at another speed than its reference's: the model's shift of the
// residual for the speed change alone, and the test with it taken out (docs/monitor.md
// §4).
#ifndef SUSPCAL_MONITOR_SPEED_SHIFT_H_
#define SUSPCAL_MONITOR_SPEED_SHIFT_H_

#include <Eigen/Core>

#include "suspcal/monitor/subspace_test.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// A test record at another speed than the reference's (eq. 9.9): the residual a healthy
// car shows for the speed change alone, vec(S' (P(v_test) - P(v_ref)) U1) with P the
// nominal model's projector of eq. 9.6 at each speed (m/s). Throws Error (bad input) as
// MakeChangeModel.
Eigen::VectorXd SpeedShift(const MonitorReference& reference, const Vehicle& nominal,
                           const SensorLayout& layout, double reference_speed,
                           double test_speed);

// The test of the residual less `shift` (eq. 9.9): its chi2, p-value and alarm, with
// the result's covariance and threshold. Throws Error (bad input) for a shift of
// another size.
MonitorResult ShiftResidual(const MonitorResult& result, const Eigen::VectorXd& shift);

}  // namespace suspcal

#endif  // SUSPCAL_MONITOR_SPEED_SHIFT_H_
