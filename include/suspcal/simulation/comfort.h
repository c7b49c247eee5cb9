// Ride comfort: the ISO 2631-1 Wk frequency weighting and the comfort bands.
// Formulas: docs/model.md §7.
#ifndef SUSPCAL_SIMULATION_COMFORT_H_
#define SUSPCAL_SIMULATION_COMFORT_H_

#include <Eigen/Core>
#include <complex>
#include <string>

namespace suspcal {

// Frequency response of the ISO 2631-1 Wk weighting (vertical, seated) at `f_hz` > 0:
// band limiting Hh Hl (0.4 Hz, 100 Hz) times a-v transition Ht and upward step Hs
// (eq. 7.1). |Wk| is 0.418, 0.482, 0.967, 1.054, 0.902, 0.132 at 0.5, 1, 4, 6.3, 12.5,
// 80 Hz.
std::complex<double> WkWeighting(double f_hz);

// The Wk weighting as a continuous state space (8 states): x' = A x + B a, a_w = C x + D
// a, with a the unweighted acceleration. Used by the simulator to weight exactly.
struct WeightingFilter {
  Eigen::MatrixXd a;     // 8 x 8, 1/s
  Eigen::VectorXd b;     // 8
  Eigen::RowVectorXd c;  // 8
  double d = 0;
};
WeightingFilter WkWeightingFilter();

// ISO 2631-1 Annex C reaction to the weighted RMS acceleration `a_w` (m/s²): "not
// uncomfortable" below 0.315, ..., "extremely uncomfortable" above 2. The bands overlap;
// a value in two bands gets both ("a little uncomfortable to fairly uncomfortable").
std::string ComfortBand(double weighted_rms);

// The study's limits (docs/model.md §7).
inline constexpr double kComfortLimit = 0.315;           // m/s², weighted RMS
inline constexpr double kWheelDeflectionLimit = 0.0508;  // m, road holding
inline constexpr double kSuspensionTravelLimit = 0.127;  // m, rattle space

}  // namespace suspcal

#endif  // SUSPCAL_SIMULATION_COMFORT_H_
