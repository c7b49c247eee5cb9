// The lag correlations of the 7-DOF model's body accelerations as a recording's
// conditioning leaves them: anti-alias filtered and decimated (docs/monitor.md eq. 9.6).
#ifndef SUSPCAL_MONITOR_INTERNAL_MODEL_CORRELATIONS_H_
#define SUSPCAL_MONITOR_INTERNAL_MODEL_CORRELATIONS_H_

#include <Eigen/Core>
#include <vector>

#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal::internal {

// How the recording is conditioned: its rate, the decimation factor q, and the
// Butterworth anti-alias low-pass (Decimator's; cut-off 0: none, with q = 1).
struct Conditioning {
  double recording_rate_hz = 0;  // Hz
  int factor = 1;
  double cutoff_hz = 0;
  int filter_order = 8;
};

// R_k = E[y_{t+k} y_tᵀ] of the conditioned signal, k = 0 .. max_lag analysed samples,
// channels x channels each: the noise-free spectrum of eq. 10.2 of docs/spectral_fit.md
// on `road` (every input at unit density), folded at the recording's rate, times the
// filter's gain, integrated on a 0.05 Hz grid up to fs / 2 or 4 cut-offs, where the
// gain is below 2.3e-10; m²/s⁴ per (m/s)²/Hz of road.
std::vector<Eigen::MatrixXd> ModelLagCorrelations(const Vehicle& vehicle,
                                                  const SensorLayout& layout,
                                                  const RoadOptions& road,
                                                  const Conditioning& conditioning,
                                                  int max_lag);

}  // namespace suspcal::internal

#endif  // SUSPCAL_MONITOR_INTERNAL_MODEL_CORRELATIONS_H_
