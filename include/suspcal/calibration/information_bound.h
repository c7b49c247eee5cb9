// The Cramér-Rao bound of each corner's spring and damper from one output-only recording:
// how well any unbiased estimator could know them, whatever its method. Whittle's
// asymptotic Fisher information of a stationary Gaussian process (docs/spectral_fit.md
// §1).
#ifndef SUSPCAL_CALIBRATION_INFORMATION_BOUND_H_
#define SUSPCAL_CALIBRATION_INFORMATION_BOUND_H_

#include <Eigen/Core>
#include <array>
#include <string>

#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

struct InformationBoundOptions {
  // Length of the recording, s (> 0). The bound falls like 1 / sqrt(duration).
  double duration_s = 600;
  // Sampling rate, Hz (> 0); sets the band of the sensor noise (0 .. rate / 2).
  double sample_rate_hz = 100;
  // White sensor noise per channel: noise RMS = signal RMS / 10^(snr / 20), dB (finite).
  double noise_snr_db = 30;
  // The band whose information is counted, Hz: 0 <= low < high <= sample_rate_hz / 2.
  double band_low_hz = 0.5;
  double band_high_hz = 20;
  // Midpoint-rule points over the band (>= 100).
  int frequency_points = 4000;
  // Nuisance parameters, estimated along with the 8 and so widening their bound: the
  // noise level of each channel and the road input's level under each wheel (standing)
  // or on each track (at speed). With `unknown_input_correlation` the input's whole
  // covariance is unknown (standing: 10 entries; at speed: the two tracks' 3), as it is
  // to an output-only modal method.
  bool unknown_input_correlation = false;

  bool IsValid(std::string* error) const;
};

struct InformationBound {
  // Lower bounds of the standard deviation of the relative error (of the log) of each
  // corner's spring stiffness and damper coefficient, order FL, FR, RL, RR.
  std::array<double, kNumCorners> spring_std{};
  std::array<double, kNumCorners> damper_std{};
  // The bound's 8 x 8 covariance of [log k FL..RR, log c FL..RR].
  Eigen::MatrixXd covariance;
  // How many nuisance parameters were estimated along with the 8.
  int nuisance_parameters = 0;
};

// The bound for `vehicle` (true parameters) with accelerometers at `layout`, driven by
// the random road `road` (white or ISO 8608; the rear wheels follow the front ones at
// speed). The masses, inertias, geometry and tyres are taken as known, as calibrate
// does. Throws Error (bad input) on invalid options, vehicle, layout or a bump road, and
// Error (computation) when the information matrix is singular (a parameter the
// recording cannot determine).
InformationBound ComputeInformationBound(const Vehicle& vehicle,
                                         const SensorLayout& layout,
                                         const RoadOptions& road,
                                         const InformationBoundOptions& options);

}  // namespace suspcal

#endif  // SUSPCAL_CALIBRATION_INFORMATION_BOUND_H_
