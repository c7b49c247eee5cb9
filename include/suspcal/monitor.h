// The model-free subspace fault-detection test (Basseville, Abdelghani & Benveniste,
// Automatica 36, 2000; robust variant of Döhler & Mevel, Automatica 49(9), 2013): a
// healthy reference recording against a new one. docs/monitor.md.
#ifndef SUSPCAL_MONITOR_H_
#define SUSPCAL_MONITOR_H_

#include <Eigen/Core>
#include <string>

#include "suspcal/layout.h"
#include "suspcal/recording.h"
#include "suspcal/vehicle.h"

namespace suspcal {

// How each record's share of the residual's covariance is estimated (docs/monitor.md
// §1): by resampling its data blocks and recomputing its subspace (eq. 9.4b), or by the
// first-order perturbation of its SVD (eqs. 9.3-9.4), which misjudges the scatter
// where two singular values at the order are close.
enum class CovarianceMethod { kBootstrap, kFirstOrder };

// "bootstrap", "first-order"; parsing returns false for another name.
const char* CovarianceMethodName(CovarianceMethod method);
bool ParseCovarianceMethod(const std::string& name, CovarianceMethod* method);

struct MonitorOptions {
  RecordingOptions recording;
  // The band tested, Hz: the body modes by default (decimated to 2.5 x band_high_hz).
  double band_low_hz = 0.5;
  double band_high_hz = 5;
  // Block rows i of the Hankel matrix; 0 = ceil(fs_b / (2 band_low_hz)).
  int block_rows = 0;
  // The lag of the Hankel matrix's first block, in analysed samples (eq. 9.1).
  int first_lag = 1;
  // Model order n of the reference subspace (6: the three body modes).
  int order = 6;
  // Left singular vectors beyond the order that make the test (eq. 9.2).
  int null_vectors = 2;
  // Data blocks per record for the covariance of the test residual.
  int blocks = 50;
  // How each record's share of that covariance is estimated (eq. 9.4b or 9.4).
  CovarianceMethod covariance = CovarianceMethod::kBootstrap;
  // Resamples of the blocks per record for kBootstrap (eq. 9.4b), at least 100.
  int bootstrap_replicates = 500;
  // Probability of an alarm on a healthy record.
  double false_alarm = 0.01;

  bool IsValid(std::string* error) const;
};

// The test over the whole ride band (docs/monitor.md §5): 0.5-20 Hz analysed at 50 Hz,
// order 8, 4 null vectors, 10 block rows (lags of 0.02-0.38 s). Its subspace holds the
// body modes and part of the wheel hops, whose damping a damper sets nearly alone: it
// sees damper losses that the body band hardly does. Its covariance is the first order
// (eq. 9.4), which the bootstrap would overstate at its order.
MonitorOptions RideBandMonitorOptions();

// What a reference recording leaves for the test (eq. 9.1-9.2).
struct MonitorReference {
  std::string source;
  std::vector<std::string> channels;
  double band_low_hz = 0;  // the band tested, Hz
  double band_high_hz = 0;
  double sample_rate = 0;     // of the analysed (decimated) signal, Hz
  double recording_rate = 0;  // of the recording, Hz
  int block_rows = 0;
  int first_lag = 1;
  int blocks = 0;  // data blocks of its covariance (0: the options')
  // How its covariance was estimated; a test record's share is estimated alike.
  CovarianceMethod covariance_method = CovarianceMethod::kFirstOrder;
  int bootstrap_replicates = 0;  // for kBootstrap
  Eigen::MatrixXd null_space;    // S: rows x null_vectors, S' U1 = 0
  Eigen::MatrixXd subspace;      // U1: rows x order
  Eigen::MatrixXd covariance;  // of the reference's part of the residual (eq. 9.4b, 9.4)
};

struct MonitorResult {
  double chi2 = 0;            // test statistic (eq. 9.5): p F(p, nu - p + 1) when healthy
  int dof = 0;                // degrees of freedom p
  double covariance_dof = 0;  // nu: effective degrees of freedom of its covariance
  double p_value = 1;         // P(statistic >= chi2) for a healthy record
  double threshold = 0;       // the statistic's quantile at 1 - false_alarm
  bool alarm = false;
  double false_alarm = 0.01;   // the rate the threshold is set for
  Eigen::VectorXd residual;    // zeta (eq. 9.2), dof
  Eigen::MatrixXd covariance;  // of zeta (eq. 9.4), scaled as the statistic (eq. 9.5)
};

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

// Reads a healthy reference recording. Throws Error (bad input) for bad files or options,
// or a record too short for the blocks.
MonitorReference BuildMonitorReference(const std::string& path,
                                       const MonitorOptions& options);

// A reference as a file, so that a recording is analysed once (docs/monitor.md §1):
// JSON with the format's version, the analysis settings and the matrices S, U1 and the
// reference's covariance, full precision; written whole or not at all. Reading it back
// gives the same tests to the last digit. Read throws Error (bad input) naming the file
// and the field for a missing or malformed field, a matrix of the wrong size or a value
// that is not finite.
void WriteMonitorReference(const std::string& path, const MonitorReference& reference);
MonitorReference ReadMonitorReference(const std::string& path);

// References of one recording at several orders (eq. 9.16) as one file:
// {"suspcal_monitor_references", "references": [each as WriteMonitorReference writes
// it]}, whole or not at all. Reading takes either kind of file (one reference gives
// one) and throws as ReadMonitorReference, naming the reference, and when the
// references' channels or rates differ.
void WriteMonitorReferences(const std::string& path,
                            const std::vector<MonitorReference>& references);
std::vector<MonitorReference> ReadMonitorReferences(const std::string& path);

// Tests a recording against the reference, analysed as the reference was (its band,
// Hankel geometry, order, null vectors and blocks; `options` gives the rest). Throws
// Error (bad input) when its channels or rate differ from the reference's, or it is too
// short.
MonitorResult TestRecording(const MonitorReference& reference, const std::string& path,
                            const MonitorOptions& options);

// The same on records in memory (channels x samples, detrended).
MonitorReference BuildMonitorReference(const Eigen::Ref<const Eigen::MatrixXd>& data,
                                       const RecordingInfo& info,
                                       const MonitorOptions& options);
MonitorResult TestRecording(const MonitorReference& reference,
                            const Eigen::Ref<const Eigen::MatrixXd>& data,
                            const RecordingInfo& info, const MonitorOptions& options);

// Degrees of freedom of a record's share of the covariance analysed as `reference` was
// (eq. 9.5b): its blocks less one; for the bootstrap (eq. 9.4b) with its replicates'
// own scatter added, 1 / (1 / (blocks - 1) + 1 / (replicates - 1)).
double ShareDegreesOfFreedom(const MonitorReference& reference);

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
  double speed = 0;  // of the model's road, m/s
  // The geometry it is made for.
  double sample_rate = 0, recording_rate = 0, band_low_hz = 0, band_high_hz = 0;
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

// A test record at another speed than the reference's (eq. 9.9): the residual a healthy
// car shows for the speed change alone, vec(S' (P(v_test) - P(v_ref)) U1) with P the
// nominal model's projector of eq. 9.6 at each speed (m/s). Throws Error (bad input) as
// MakeChangeModel.
Eigen::VectorXd SpeedShift(const MonitorReference& reference, const Vehicle& nominal,
                           const SensorLayout& layout, double reference_speed,
                           double test_speed);

// The test of the residual less `shift` (eq. 9.9): its chi2, p-value and alarm, with
// the result's covariance and threshold. Throws Error (bad input) for a shift of
// another size.
MonitorResult ShiftResidual(const MonitorResult& result, const Eigen::VectorXd& shift);

// {"chi2", "dof", "covariance_dof", "p_value", "threshold", "alarm"} and, when `location`
// is given, "location_test" ("sensitivity" or "min-max"), "directional_side" ("loss" or
// "either"), "directional_threshold", "directional_alarm", "points_to" and "sensitivity":
// [{"part", "chi2", "p_value", "change"}] (with "separability" for the min-max test);
// whole or not at all.
void WriteMonitorJson(const std::string& path, const MonitorResult& result,
                      const ChangeLocation* location = nullptr);

// Tests of one record at several orders, each against a reference of one recording at
// its order (docs/monitor.md eq. 9.16): each order's null vectors hold other faults.
// Each test is run at JointFalseAlarm(false_alarm, tests) = 1 - (1 - false_alarm)^(1 /
// tests), so that on a healthy record any of them alarms with probability at most
// `false_alarm` (Šidák), for the test of eq. 9.5 and for the directional alarm alike.
// Throws Error (bad input) for a rate outside (0, 1) or no test.
double JointFalseAlarm(double false_alarm, int tests);

struct JointMonitorResult {
  std::vector<int> orders;                // of the tests
  std::vector<MonitorResult> tests;       // each at JointFalseAlarm
  std::vector<ChangeLocation> locations;  // each test's, or none without the model
  bool alarm = false;                     // a test's (eq. 9.5)
  bool directional_alarm = false;         // a test's directional alarm (eq. 9.15)
  // The part that raised a directional alarm with the smallest p-value; else, when a
  // test alarms, the part that explains the residual best in the test of the smallest
  // p-value; else "".
  std::string points_to;
};

// The joint verdict of tests made at JointFalseAlarm. Throws Error (bad input) for no
// tests, orders not one per test, or locations neither none nor one per test.
JointMonitorResult CombineTests(std::vector<int> orders, std::vector<MonitorResult> tests,
                                std::vector<ChangeLocation> locations);

// {"alarm", "directional_alarm" and "points_to" (with locations), "tests": [each test's
// WriteMonitorJson object with its "order"]}; whole or not at all.
void WriteJointMonitorJson(const std::string& path, const JointMonitorResult& joint);

// Upper tail of the chi² distribution, P(X >= x) for dof degrees of freedom.
double ChiSquareUpperTail(double x, int dof);

// The test's p-value (eq. 9.5): P(p F >= chi2) with F ~ F(p, nu - p + 1), p = `dof` and
// nu = `covariance_dof` (> p - 1); chi²(p)'s tail as nu grows.
double MonitorPValue(double chi2, int dof, double covariance_dof);

// The chi2 above which the test alarms at `false_alarm` (in (0, 1)): MonitorPValue's
// quantile. Both throw Error (bad input) for arguments out of range.
double MonitorThreshold(int dof, double covariance_dof, double false_alarm);

// The p-value of one part's location statistic (eqs. 9.8, 9.10) with no change of the
// part, the test's covariance estimated with nu = `covariance_dof` (> dof - 1) degrees of
// freedom (eq. 9.14): in the linear limit the statistic is (m / m') F(1, m') / (1 - b),
// m = nu - dof + 1, m' = nu - p' + 1, b ~ Beta((p' - 1) / 2, (nu - p' + 2) / 2)
// independent of the F, where p' = dof - free_directions are the residual's dimensions
// left when the other parts' directions are fitted too (the min-max test:
// free_directions = 7; the sensitivity test: 0). chi²(1)'s tail as nu grows.
double LocationPValue(double chi2, int dof, double covariance_dof,
                      int free_directions = 0);

// The directional alarm's threshold (eq. 9.15): the level at which each of `parts`
// location statistics alone has LocationPValue 1 - (1 - false_alarm)^(1 / parts), so
// that the largest exceeds it with probability at most `false_alarm` (Šidák); for
// AlarmSide::kLoss twice that p-value (eq. 9.15b). Both throw Error (bad input) for
// arguments out of range.
double DirectionalThreshold(int dof, double covariance_dof, double false_alarm, int parts,
                            AlarmSide side, int free_directions = 0);

}  // namespace suspcal

#endif  // SUSPCAL_MONITOR_H_
