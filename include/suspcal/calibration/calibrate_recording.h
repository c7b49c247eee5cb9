// A recording calibrated in one call, as `suspcal calibrate` does: the modes identified
// from the file, the model fitted to them and, by default, to the recording's whole
// cross-spectrum, streamed from the file (docs/calibration.md, docs/spectral_fit.md).
#ifndef SUSPCAL_CALIBRATION_CALIBRATE_RECORDING_H_
#define SUSPCAL_CALIBRATION_CALIBRATE_RECORDING_H_

#include <optional>
#include <string>

#include "suspcal/calibration/calibration.h"
#include "suspcal/calibration/road_delay.h"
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
  // after wheelbase / speed; 0 asserts a standing record. Unset: from
  // identification.input_delay_s when given (speed = wheelbase / delay), else the
  // recording's speed column's (RecordSpeed), else searched for in the record
  // (FindRoadDelay), none found meaning standing. At speed the spectral fit refines the
  // delay within 2 % of the one given or found, and models its spread over the record
  // when the speed was not steady.
  std::optional<double> speed_m_s;
  // The search's (the spectral fit refines its delay, so its own refinement is off).
  RoadDelayOptions road_delay;

  // The modal and spectral fits' options and how they go together (the identification's
  // and the speed are checked when the calibration runs).
  bool IsValid(std::string* error) const;
};

struct RecordingCalibration {
  IdentificationResult identified;  // unlabelled: the fit pairs the modes itself
  double speed_m_s = 0;             // the speed the fit started from
  // The search for the road's delay, when the speed was not known; a delay it found is
  // the fit's start, and the summary's road_delay the fitted one.
  std::optional<RoadDelay> road_delay;
  CalibrationSummary summary;
  // Why the spectral fit started where it did, when it had to (else empty).
  std::string note;
};

// How fast the car drove while a record was made, when no input delay is given.
struct RecordRoad {
  double speed_m_s = 0;
  // The search for the road's delay, when neither a speed nor a speed column gave it.
  std::optional<RoadDelay> search;
  // The record's cross-spectrum that the search used (spectral's segment and band).
  std::optional<CrossSpectrum> spectrum;
};

// `given` when set (checked against a speed column), else the speed column's
// (RecordSpeed), else searched for in the record's cross-spectrum (FindRoadDelay with
// `search`, over spectral's band): wheelbase / delay when a delay is found, else 0.
// `scanned` is ScanRecording(path, recording) with the channels of `layout`. Throws
// what those throw.
RecordRoad FindRecordRoad(const RecordingInfo& scanned, const RecordingOptions& recording,
                          const Vehicle& vehicle, const SensorLayout& layout,
                          std::optional<double> given,
                          const SpectralCalibrationOptions& spectral,
                          RoadDelayOptions search);

// Calibrates `vehicle`'s per-corner springs and dampers from the recording at `path`,
// its channels placed by `layout`. Throws Error (bad input) for invalid options, a bad
// file or a record too short for the fit, and Error (computation) when a fit cannot be
// made.
RecordingCalibration CalibrateRecording(const std::string& path, const Vehicle& vehicle,
                                        const SensorLayout& layout,
                                        RecordingCalibrationOptions options);

}  // namespace suspcal

#endif  // SUSPCAL_CALIBRATION_CALIBRATE_RECORDING_H_
