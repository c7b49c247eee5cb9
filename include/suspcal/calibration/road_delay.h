// Whether a record was made on the road, and the delay after which the rear wheels
// repeat the front ones' input (wheelbase / speed), found from the record itself when
// its speed is not known: the 7-DOF model's Whittle likelihood of the record's
// cross-spectrum, profiled over the delay with the vehicle's values held, against the
// standing model's, where each wheel has an input of its own (docs/spectral_fit.md §3).
#ifndef SUSPCAL_CALIBRATION_ROAD_DELAY_H_
#define SUSPCAL_CALIBRATION_ROAD_DELAY_H_

#include <string>
#include <vector>

#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/recording/spectrum.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

struct RoadDelayOptions {
  // The speeds searched, m/s: delays from wheelbase / max to wheelbase / min.
  double min_speed_m_s = 2;
  double max_speed_m_s = 60;
  // The delayed model must explain the record better than the standing one by this
  // much deviance (2 Δ ln L) for a delay to be found.
  double min_deviance_gain = 25;
  // A found delay is refined by the spectral fit with the delay and the springs and
  // dampers free (spectral_calibration.h), so that its sigma allows for a car that is not
  // the vehicle file's; off, the sigma is the profile's, given the file's values.
  bool refine = true;
  // The band searched, Hz (the spectral fit's).
  double band_low_hz = SpectralCalibrationOptions().band_low_hz;
  double band_high_hz = SpectralCalibrationOptions().band_high_hz;

  bool IsValid(std::string* error) const;
};

struct RoadDelay {
  // The rear wheels repeat the front ones' input: the delayed model beats the standing
  // one by options.min_deviance_gain, at a delay inside the searched range.
  bool found = false;
  double delay_s = 0;  // the delay that explains the record best, found or not
  // Its standard deviation (0 when not found): the refining fit's, or with `refine` off
  // the profile's curvature given the vehicle's values.
  double std_s = 0;
  bool refined = false;  // delay_s and std_s are the refining fit's
  // The standing model's deviance less the delayed one's at delay_s.
  double deviance_gain = 0;
  // The best delay is at an end of the searched range (then not found).
  bool at_range_end = false;
  // The profile: each delay of the search's grid, s, and the delayed model's deviance
  // there less the standing model's.
  std::vector<double> grid_delays_s;
  std::vector<double> grid_deviances;

  // wheelbase / delay when found, else 0 (standing).
  double SpeedFor(double wheelbase) const { return found ? wheelbase / delay_s : 0; }
  // One line: the delay with its sigma and the speed it means, or why none was found.
  std::string Report(double wheelbase) const;
};

// Searches `spectrum` (channels in the order of `layout`, m/s² and rad/s, as
// SpectrumEstimatorFor gives it, over options' band or wider) for the rear wheels' delay
// on `vehicle`. Throws Error
// (bad input) for invalid options, vehicle or layout, a spectrum of other channels or of
// fewer than two segments, and Error (computation) when no model could be fitted.
RoadDelay FindRoadDelay(const Vehicle& vehicle, const SensorLayout& layout,
                        const CrossSpectrum& spectrum, const RoadDelayOptions& options = {});

}  // namespace suspcal

#endif  // SUSPCAL_CALIBRATION_ROAD_DELAY_H_
