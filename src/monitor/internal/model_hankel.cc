#include "monitor/internal/model_hankel.h"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <cmath>

#include "monitor/internal/hankel.h"
#include "monitor/internal/model_correlations.h"
#include "suspcal/error.h"
#include "suspcal/recording/preprocessing.h"

namespace suspcal::internal {

RoadOptions RoadAt(double speed) {
  if (!(speed >= 0 && std::isfinite(speed))) {
    ThrowBadInput(fmt::format("speed must be a finite speed >= 0 m/s, got {}", speed));
  }
  RoadOptions road;
  road.speed_m_s = speed;
  return road;
}

void CheckModelInputs(const MonitorReference& reference, const Vehicle& nominal,
                      const SensorLayout& layout) {
  std::string error;
  if (!nominal.IsValid(&error)) ThrowBadInput("invalid vehicle: " + error);
  if (layout.size() != static_cast<int>(reference.channels.size())) {
    ThrowBadInput(fmt::format("the layout has {} sensors, the reference {} channels",
                              layout.size(), reference.channels.size()));
  }
  if (!(reference.recording_rate_hz >= reference.sample_rate_hz && reference.sample_rate_hz > 0)) {
    ThrowBadInput(fmt::format("the reference {} has no recording and analysed rates",
                              reference.source));
  }
}

Eigen::MatrixXd ModelHankel(const Vehicle& vehicle, const SensorLayout& layout,
                            const RoadOptions& road, const MonitorReference& reference) {
  Conditioning conditioning;
  conditioning.recording_rate_hz = reference.recording_rate_hz;
  conditioning.filter_order = kFilterOrder;
  conditioning.factor =
      static_cast<int>(std::lround(reference.recording_rate_hz / reference.sample_rate_hz));
  if (conditioning.factor > 1) {
    conditioning.cutoff_hz = AntiAliasCutoff(reference.recording_rate_hz,
                                             reference.band_high_hz, conditioning.factor);
  }
  const std::vector<Eigen::MatrixXd> lags =
      ModelLagCorrelations(vehicle, layout, road, conditioning,
                           2 * reference.block_rows - 2 + reference.first_lag);
  return Hankel([&](int k) { return lags[k]; }, layout.size(), reference.block_rows,
                reference.first_lag);
}

Eigen::MatrixXd ModelProjector(const Vehicle& vehicle, const SensorLayout& layout,
                               const RoadOptions& road, const MonitorReference& reference,
                               int order) {
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(
      ModelHankel(vehicle, layout, road, reference), Eigen::ComputeThinU);
  const Eigen::MatrixXd u1 = svd.matrixU().leftCols(order);
  return u1 * u1.transpose();
}

}  // namespace suspcal::internal
