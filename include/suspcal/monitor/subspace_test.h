// The model-free subspace fault-detection test (Basseville, Abdelghani & Benveniste,
// Automatica 36, 2000; robust variant of Döhler & Mevel, Automatica 49(9), 2013): a
// healthy reference recording against a new one, its options, reference and result.
// docs/monitor.md §1.
#ifndef SUSPCAL_MONITOR_SUBSPACE_TEST_H_
#define SUSPCAL_MONITOR_SUBSPACE_TEST_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "suspcal/recording/recording.h"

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
  double sample_rate_hz = 0;     // of the analysed (decimated) signal, Hz
  double recording_rate_hz = 0;  // of the recording, Hz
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

// Reads a healthy reference recording. Throws Error (bad input) for bad files or options,
// or a record too short for the blocks.
MonitorReference BuildMonitorReference(const std::string& path,
                                       const MonitorOptions& options);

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

}  // namespace suspcal

#endif  // SUSPCAL_MONITOR_SUBSPACE_TEST_H_
