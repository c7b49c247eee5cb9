// A recording calibrated in one call, as `suspcal calibrate` does: the modes identified
// from the file, the model fitted to them and, by default, to the recording's whole
// cross-spectrum, streamed from the file (docs/calibration.md, docs/spectral_fit.md).
#ifndef SUSPCAL_CALIBRATION_CALIBRATE_RECORDING_H_
#define SUSPCAL_CALIBRATION_CALIBRATE_RECORDING_H_

#include <optional>
#include <string>

#include "suspcal/calibration/calibration.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/identification/identification.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// What the model is fitted to.
enum class CalibrationFit {
  kSpectral,  // the modal fit refined by the record's cross-spectrum (Whittle likelihood)
  kModal,     // the identified modes alone
};

// "spectral", "modal"; parsing returns false for another name.
const char* CalibrationFitName(CalibrationFit fit);
bool ParseCalibrationFit(const std::string& name, CalibrationFit* fit);

struct RecordingCalibrationOptions {
  IdentificationOptions identification = CalibrationIdentificationOptions();
  CalibrationFit fit = CalibrationFit::kSpectral;
  CalibrationOptions calibration;
  // The spectral fit's band and bounds are the identification's band and the modal
  // fit's bounds; the rest is its own.
  SpectralCalibrationOptions spectral;
  // The car's speed on the road, m/s: the rear wheels repeat the front ones' input
  // after wheelbase / speed. Unset: the recording's speed column's (RecordSpeed), else
  // standing, unless identification.input_delay_s gives the delay (then speed =
  // wheelbase / delay); 0 asserts a standing record.
  std::optional<double> speed_m_s;

  // The modal and spectral fits' options and how they go together (the identification's
  // and the speed are checked when the calibration runs).
  bool IsValid(std::string* error) const;
};

struct RecordingCalibration {
  IdentificationResult identified;  // unlabelled: the fit pairs the modes itself
  double speed_m_s = 0;             // the speed the fit assumed
  CalibrationSummary summary;
  // Why the spectral fit started where it did, when it had to (else empty).
  std::string note;
};

// Calibrates `vehicle`'s per-corner springs and dampers from the recording at `path`,
// its channels placed by `layout`. Throws Error (bad input) for invalid options, a bad
// file or a record too short for the fit, and Error (computation) when a fit cannot be
// made.
RecordingCalibration CalibrateRecording(const std::string& path, const Vehicle& vehicle,
                                        const SensorLayout& layout,
                                        RecordingCalibrationOptions options);

}  // namespace suspcal

#endif  // SUSPCAL_CALIBRATION_CALIBRATE_RECORDING_H_
