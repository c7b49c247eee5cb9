// Which corner's spring or damper a subspace test's residual points to: the model's
// side of the test and the location tests with the directional alarm (docs/monitor.md
// §2, §6).
#ifndef SUSPCAL_MONITOR_CHANGE_LOCATION_H_
#define SUSPCAL_MONITOR_CHANGE_LOCATION_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "suspcal/monitor/subspace_test.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// How each part's change is tested (docs/monitor.md §2).
enum class LocationTest {
  // eq. 9.8: the part changed alone, along the model's curve.
  kSensitivity,
  // eq. 9.10: the part's change with the other seven parts free to change too, each
  // along its curve and their effects added (after Basseville 1997; Döhler, Mevel &
  // Zhang 2016): what the others' changes cannot explain is left to the part.
  kMinMax,
};

// The test of one part (eq. 9.8 or 9.10): how well a change of this part explains the
// residual.
struct PartSensitivity {
  std::string part;  // "FL.damper_coefficient", ...
  double chi2 = 0;   // statistic of the part's change; chi²(1) for a long record
  // P(statistic >= chi2) with no change of the part, its covariance estimated as the
  // test's (eq. 9.14): LocationPValue.
  double p_value = 1;
  double change = 0;  // the change of the part that best explains it (relative)
  // The min-max test's share of the part's first-order information that the other
  // parts' changes cannot mimic, F*_jj / F_jj of eq. 9.10b in [0, 1]; 1 for the
  // sensitivity test.
  double separability = 1;
};

// Which changes of a part the directional alarm (eq. 9.15) looks for.
enum class AlarmSide {
  // A loss only (a worn damper, a weak spring), as calibrate flags: one-sided, each
  // part's level twice Šidák's, since on a healthy record half of a part's large
  // statistics point to a gain (eq. 9.15b).
  kLoss,
  // A loss or a gain.
  kEither,
};

// "loss", "either"; parsing returns false for another name.
const char* AlarmSideName(AlarmSide side);
bool ParseAlarmSide(const std::string& name, AlarmSide* side);

struct ChangeLocation {
  LocationTest test = LocationTest::kSensitivity;
  AlarmSide side = AlarmSide::kLoss;   // of the directional alarm
  std::vector<PartSensitivity> parts;  // the eight corner parts, by decreasing chi2
  // The directional alarm (eqs. 9.15, 9.15b): the largest statistic of the parts whose
  // change is of `side` above `threshold`, the level that the largest of the eight
  // exceeds on a healthy record at most at the result's false-alarm rate. It tests the
  // change along the parts' curves only, and so has more power for a single part's
  // change than the test over all directions (MonitorResult::alarm); docs/monitor.md §6.
  double threshold = 0;
  bool alarm = false;
  // The part that raised the directional alarm; else, when the test raised one, the
  // part whose change explains the residual best; else "" (the residual points nowhere
  // in particular).
  std::string points_to;
};

// The model's side of the sensitivity test (eqs. 9.6-9.8): the projector P on the
// model's subspace in a reference's band and Hankel geometry, nominal and with each
// corner part changed alone on a grid of changes. The subspace is the dominant one of
// the model's own Hankel matrix on the records' road, conditioned as the reference
// (eq. 9.6). It depends on a reference only through that geometry and the speed, so
// the references of a fleet share it.
struct ChangeModel {
  std::vector<std::string> parts;   // "FL.spring_stiffness", ...: springs, then dampers
  std::vector<double> log_changes;  // the grid, ln(1 + change), ascending, 0 included
  Eigen::MatrixXd nominal;          // P of the nominal vehicle
  // projectors[part][k]: P with the part changed by log_changes[k].
  std::vector<std::vector<Eigen::MatrixXd>> projectors;
  double speed_m_s = 0;  // of the model's road, m/s
  // The geometry it is made for.
  double sample_rate_hz = 0, recording_rate_hz = 0, band_low_hz = 0, band_high_hz = 0;
  int block_rows = 0, first_lag = 0, channels = 0, order = 0;
};

// The change model of `nominal` with its sensors at `layout` (in the recordings'
// channel order) for the reference's geometry, on a random road at the records' `speed`
// (m/s): 0 stands, each wheel with its own input; above, the rear wheels follow the
// front ones' tracks after wheelbase / speed. Throws Error (bad input) for an invalid
// vehicle, a layout whose size differs from the reference's channels or a bad speed.
ChangeModel MakeChangeModel(const MonitorReference& reference, const Vehicle& nominal,
                            const SensorLayout& layout, double speed = 0);

// Which corner's spring or damper the change points to (eqs. 9.7-9.10): for each part,
// the change that best explains the residual and the statistic of that explanation, by
// `test`, with its p-value (eq. 9.14); and the directional alarm over the eight parts
// for changes of `side` at the result's false-alarm rate (eqs. 9.15, 9.15b). Throws
// Error (bad input) when the change model was made for another geometry or the result
// is not of this reference, and Error (computation) when the result's covariance is not
// positive definite.
ChangeLocation LocateChange(const MonitorReference& reference,
                            const MonitorResult& result, const ChangeModel& model,
                            LocationTest test = LocationTest::kSensitivity,
                            AlarmSide side = AlarmSide::kLoss);

// The same with the change model made for this call.
ChangeLocation LocateChange(const MonitorReference& reference,
                            const MonitorResult& result, const Vehicle& nominal,
                            const SensorLayout& layout, double speed = 0,
                            LocationTest test = LocationTest::kSensitivity,
                            AlarmSide side = AlarmSide::kLoss);

}  // namespace suspcal

#endif  // SUSPCAL_MONITOR_CHANGE_LOCATION_H_
