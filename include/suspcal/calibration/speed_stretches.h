// A record whose speed varies: its stretches of steady speed pooled by speed, each pool
// fitted with its own road delay, and the fits combined (docs/spectral_fit.md §4).
#ifndef SUSPCAL_CALIBRATION_SPEED_STRETCHES_H_
#define SUSPCAL_CALIBRATION_SPEED_STRETCHES_H_

#include <cstdint>
#include <vector>

#include "suspcal/calibration/calibration.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/recording/recording.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// Stretches of one speed.
struct SpeedGroup {
  double speed_m_s = 0;  // their median speeds weighted by their lengths; 0 standing
  std::vector<SampleRange> samples;  // the stretches', sorted
  double duration_s = 0;
  int stretches = 0;

  // The grid samples of a record of `samples` outside the group, and `excluded` (sorted,
  // disjoint): what the group's spectrum leaves out.
  std::vector<SampleRange> Outside(std::int64_t samples,
                                   const std::vector<SampleRange>& excluded) const;
};

// The stretches of `speed` pooled: the standing ones together, the moving ones in
// increasing speed while within `tolerance` (a fraction) of the pool's slowest.
std::vector<SpeedGroup> GroupBySpeed(const SpeedColumn& speed, double tolerance,
                                     double sample_rate_hz);

// The spectral fits of `groups` (fits[g] of groups[g], each freeing the same vehicle
// values) as one: each value's ln is the mean of the fits' weighted by their inverse
// covariances, its covariance the inverse of their sum (eq. 11.17), which is the joint
// likelihood's to first order, since the stretches are independent records of one car.
// Their disagreement is tested (eq. 11.18), and any fit the model misses, or a
// disagreement, is a finding of the combined adequacy. Throws Error (bad input) for
// fits of different values.
CalibrationSummary CombineSpeedFits(const Vehicle& nominal,
                                    const std::vector<SpeedGroup>& groups,
                                    const std::vector<CalibrationSummary>& fits,
                                    const SpectralCalibrationOptions& options);

}  // namespace suspcal

#endif  // SUSPCAL_CALIBRATION_SPEED_STRETCHES_H_
