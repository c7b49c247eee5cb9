// The 7-DOF model's own Hankel matrix and its dominant subspace, analysed as a monitor
// reference was (docs/monitor.md eq. 9.6).
#ifndef SUSPCAL_INTERNAL_MODEL_HANKEL_H_
#define SUSPCAL_INTERNAL_MODEL_HANKEL_H_

#include <Eigen/Core>

#include "suspcal/layout.h"
#include "suspcal/monitor.h"
#include "suspcal/road.h"
#include "suspcal/vehicle.h"

namespace suspcal::internal {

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

#endif  // SUSPCAL_INTERNAL_MODEL_HANKEL_H_
