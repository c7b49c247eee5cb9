// A record held in memory calibrated as `suspcal calibrate` does by default, for the
// benchmark programs.
#ifndef SUSPCAL_PROBLEMS_CALIBRATED_RECORD_H_
#define SUSPCAL_PROBLEMS_CALIBRATED_RECORD_H_

#include <Eigen/Core>

#include "suspcal/calibration/calibration.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/identification/identification.h"
#include "suspcal/recording/recording.h"
#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal::problems {

// The modal fit to the record's SSI-data modes refined by its cross-spectrum
// (spectral_calibration.h), the wheels driven as `road` says. Throws Error when the
// fit cannot be made.
inline CalibrationSummary CalibrateRecord(
    const Vehicle& nominal, const SensorLayout& layout, const Eigen::MatrixXd& data,
    const RecordingInfo& info, const RoadOptions& road,
    const SpectralCalibrationOptions& spectral = {}) {
  const IdentificationResult id =
      IdentifyData(data, info, CalibrationIdentificationOptions());
  return CalibrateModalThenSpectral(nominal, layout, id.modes,
                                    RecordSpectrum(data, info.sample_rate_hz, spectral),
                                    road, CalibrationOptions(), spectral);
}

}  // namespace suspcal::problems

#endif  // SUSPCAL_PROBLEMS_CALIBRATED_RECORD_H_
