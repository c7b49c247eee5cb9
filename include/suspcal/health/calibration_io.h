// The calibration file: a calibration and its health assessment as JSON, and the record
// read back from it that baselines and the joint fleet fit take.
#ifndef SUSPCAL_HEALTH_CALIBRATION_IO_H_
#define SUSPCAL_HEALTH_CALIBRATION_IO_H_

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "suspcal/calibration/calibration.h"
#include "suspcal/calibration/road_delay.h"
#include "suspcal/health/health.h"
#include "suspcal/recording/recording.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// Writes the calibration and its health assessment as JSON, whole or not at all:
// {"vehicle", "recording", "verdict", "reasons": [{"reason", "message"}], "advice",
// "corners": {"FL": {"spring_stiffness", "spring_stiffness_std",
// "damper_coefficient", "damper_coefficient_std"}, ...}, "health": {"FL": {"damper":
// {"change", "change_std", "determined", "at_lower_bound", "at_upper_bound",
// "unresolved", "above_reference", "flagged", "severity"}, "spring": {...}}, ...}, "modes": [...], "fit":
// {"cost", "residuals", "iterations", "termination", "global_starts", "pairing_rounds",
// "ambiguities", "adequacy": {"mismatch", "bands", "findings", ...}}, "parameters":
// [...], "correlation": [[...]]}.
// A value the data did not determine has a null standard deviation. With `record`,
// also "record": {"samples", "sample_rate_hz", "duration_s", "transients": [{"start_s",
// "end_s", "channel", "level_ratio"}], "non_stationary"}.
// With `road_delay` (the search for the road's delay when the speed was not known) or a
// fitted delay, also "road": {"search": {"found", "delay_s", "delay_std_s",
// "deviance_gain", "at_range_end"}, "fitted_delay_s", "fitted_delay_std_s",
// "delay_spread_s", "delay_spread_std_s"} (the fitted ones when the fit had them); for a
// record whose speed varies "road": {"speeds": [{"speed_m_s", "duration_s", "stretches",
// "mismatch", "adequate", "fitted_delay_s", "fitted_delay_std_s"}]}.
void WriteCalibration(const std::string& path, const std::string& recording,
                      const CalibrationSummary& calibration, const HealthAssessment& health,
                      const RecordingInfo* record = nullptr,
                      const RoadDelay* road_delay = nullptr);

// One calibration as read back from its JSON (WriteCalibration).
struct CalibrationRecord {
  std::string source;     // the file
  std::string vehicle;    // the vehicle model's name
  std::string recording;  // the recording it was fitted to ("" if not stated)
  // "healthy", "faults" or "no_verdict" ("" when the file predates verdicts), and its
  // reasons.
  std::string verdict;
  std::vector<AdequacyFinding> reasons;
  // Per corner: k, sigma_k (N/m), c, sigma_c (N s/m). A sigma the calibration could not
  // determine is +inf.
  std::array<double, kNumCorners> spring_stiffness{}, spring_stiffness_std{};
  std::array<double, kNumCorners> damper_coefficient{}, damper_coefficient_std{};
  // What a joint fleet fit needs (joint_calibration.h): the sensors, every identified
  // mode with its label and shape (ModeFit::identified's frequency, damping, their
  // sigmas and shape; the model fields are not read back), and the fit's covariance
  // scale. Empty when the file predates them.
  SensorLayout layout;
  std::vector<ModeFit> modes;
  double covariance_scale = 1;
  // The fit's method ("modal", "spectral"; "" when the file does not say) and the
  // correlation of its 8 corner values (springs FL..RR, then dampers FL..RR), which the
  // joint fit of spectral calibrations needs (their block, when the fit freed the
  // masses too); empty when the file has none.
  std::string method;
  Eigen::MatrixXd correlation;
};

// Reads a calibration JSON. Throws Error (bad input) naming the file and the missing or
// malformed field ("sensors", "modes" and "fit" are optional, but checked when
// present).
CalibrationRecord ReadCalibration(const std::string& path);

// The record of a calibration in memory.
CalibrationRecord RecordOf(const CalibrationSummary& calibration,
                           const std::string& source);

}  // namespace suspcal

#endif  // SUSPCAL_HEALTH_CALIBRATION_IO_H_
