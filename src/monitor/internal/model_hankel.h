// The 7-DOF model's own Hankel matrix and its dominant subspace, analysed as a monitor
// reference was (docs/monitor.md eq. 9.6).
#ifndef SUSPCAL_MONITOR_INTERNAL_MODEL_HANKEL_H_
#define SUSPCAL_MONITOR_INTERNAL_MODEL_HANKEL_H_

#include <Eigen/Core>

#include "suspcal/monitor/subspace_test.h"
#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal::internal {

// A random road at `speed`, m/s (eq. 9.6): standing, each wheel its own input; above,
// two tracks, the rear wheels following the front ones after wheelbase / speed. Throws
// Error (bad input) for a speed that is negative or not finite.
RoadOptions RoadAt(double speed);

// Throws Error (bad input) for an invalid vehicle, a layout whose size differs from the
// reference's channels, or a reference without its recording's and analysed rates.
void CheckModelInputs(const MonitorReference& reference, const Vehicle& nominal,
                      const SensorLayout& layout);

// H of eq. 9.1 from the model's lag correlations on `road`, conditioned as `reference`
// (its rates, band, block rows and first lag): (block rows x sensors) squared,
// m²/s⁴ per (m/s)²/Hz of road.
Eigen::MatrixXd ModelHankel(const Vehicle& vehicle, const SensorLayout& layout,
                            const RoadOptions& road, const MonitorReference& reference);

// The projector P = U1 U1' on the dominant `order`-dimensional left subspace of that H
// (eq. 9.6): rows x rows, dimensionless.
Eigen::MatrixXd ModelProjector(const Vehicle& vehicle, const SensorLayout& layout,
                               const RoadOptions& road, const MonitorReference& reference,
                               int order);

}  // namespace suspcal::internal

#endif  // SUSPCAL_MONITOR_INTERNAL_MODEL_HANKEL_H_
