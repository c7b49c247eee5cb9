// Output-only stochastic subspace identification: covariance-driven (SSI-cov) and
// data-driven (SSI-data), all model orders from one SVD, stabilisation, automatic mode
// selection by clustering, and first-order uncertainty of f and zeta.
// Method and equations: docs/identification.md §3-§6.
#ifndef SUSPCAL_IDENTIFICATION_SSI_H_
#define SUSPCAL_IDENTIFICATION_SSI_H_

#include <Eigen/Core>
#include <complex>
#include <string>
#include <vector>

#include "suspcal/recording/correlation.h"

namespace suspcal {

enum class SsiMethod { kCovariance, kData };
const char* SsiMethodName(SsiMethod method);  // "cov", "data"
bool ParseSsiMethod(const std::string& text, SsiMethod* method);

struct SsiOptions {
  SsiMethod method = SsiMethod::kCovariance;
  // i: block rows of the Toeplitz matrix (il x il). Must be >= 2 and the correlations
  // must reach lag 2i + first_lag - 2.
  int block_rows = 60;
  // The Toeplitz matrix holds lags first_lag .. first_lag + 2i - 2 (eq. 3.7). 1 = all
  // but lag 0 (which carries the sensor noise). A larger first lag skips the lags that
  // an input delayed by fewer than first_lag - 1 samples (rear wheels following the
  // front ones) adds outside the system's own correlation structure.
  int first_lag = 1;
  // Model orders analysed: min_order, min_order + order_step, ..., max_order (even,
  // <= (i - 1) l). 0 = min(120, (i - 1) l).
  int min_order = 4;
  int max_order = 0;
  int order_step = 2;
  // Analysis band, Hz: poles outside it are spurious.
  double band_low_hz = 0.5;
  double band_high_hz = 20;
  // Damping range of a physical pole. Cars' body modes are heavily damped (0.2-0.45),
  // their hop modes up to 0.5; a worn damper's hop mode may fall to 0.05. Harmonics
  // and numerical poles have near-zero damping.
  double min_damping = 0.01;
  double max_damping = 0.8;
  // Modal phase collinearity (0..1) and mean phase deviation (degrees) limits.
  double min_mpc = 0.5;
  double max_mpd = 35;
  // A second, relaxed selection (eq. 5.5) takes a pole as physical when its MPC reaches
  // this limit, whatever its MPD: two heavily damped, overlapping body modes give poles
  // of MPC 0.2-0.4. Its modes apart from the first selection's are
  // SsiResult::candidates, which the refinement tests by likelihood. >= min_mpc: none.
  double candidate_min_mpc = 0.2;
  // Stability against the nearest pole of the previous order (eq. 4.2): relative
  // frequency change <= stable_frequency + stable_bandwidth x 2 zeta (a heavily damped
  // pole scatters more), relative damping change <= stable_damping, MAC >= stable_mac.
  double stable_frequency = 0.01;
  double stable_bandwidth = 0.15;
  double stable_damping = 0.3;
  double stable_mac = 0.8;
  // Clustering (eq. 5.1-5.2): poles closer than cluster_distance in
  // |dlambda| / (|lambda| (1 + cluster_damping_scale zeta)) + (1 - MAC) may join one
  // cluster (average linkage; never two poles of one order). The damping scale lets the
  // estimates of a heavily damped mode, which scatter with its bandwidth, stay together.
  double cluster_distance = 0.1;
  double cluster_damping_scale = 20;
  // A cluster is a mode when it holds at least this fraction of the analysed orders and
  // at least min_cluster_size poles.
  double min_cluster_fraction = 0.2;
  int min_cluster_size = 5;
  // Compute sigma_f and sigma_zeta from the block correlations (needs >= 10 blocks).
  bool uncertainty = true;
  // Groups of blocks left out in turn for the shapes' jackknife (eq. 6.11), with the
  // uncertainty; 0 = no shape uncertainty.
  int shape_jackknife_groups = 10;

  bool IsValid(std::string* error) const;
};

// One pole of the stabilisation diagram.
struct StabilizationPole {
  int order = 0;
  double frequency_hz = 0;
  double damping_ratio = 0;
  double mpc = 0;              // NaN outside the band or damping limits (no shape)
  double mac_to_previous = 0;  // with the nearest pole of the previous order, 0 if none
  bool physical = false;       // passes band, damping, MPC and MPD limits
  bool stable = false;         // physical and stable against the previous order
  int cluster = -1;            // index into SsiResult::modes, -1 if in no selected mode
};

// One identified mode: the median frequency and damping of its cluster, with the shape
// of the cluster's medoid pole and the uncertainty of its lowest-order pole.
struct IdentifiedMode {
  double frequency_hz = 0;
  double frequency_std = 0;  // Hz, first-order uncertainty (NaN if not computed)
  double damping_ratio = 0;
  double damping_ratio_std = 0;  // NaN if not computed
  // Standard deviation of one real component of the unit-norm shape outside itself (the
  // part a calibration compares, eq. 6.11), by a delete-a-group jackknife; NaN if not
  // computed.
  double shape_std = 0;
  std::complex<double> eigenvalue;  // continuous-time pole, 1/s
  Eigen::VectorXcd shape;           // at the channels, largest entry 1 + 0i
  double mpc = 0;
  double mpd = 0;  // degrees
  int order = 0;   // model order of the medoid pole
  int poles_in_cluster = 0;
  double frequency_spread = 0;  // Hz, standard deviation over the cluster
  double damping_spread = 0;    // standard deviation over the cluster
};

struct SsiResult {
  SsiMethod method = SsiMethod::kCovariance;
  int block_rows = 0;
  int first_lag = 1;
  int min_order = 0, max_order = 0, order_step = 0;
  double sample_rate_hz = 0;
  int uncertainty_blocks = 0;         // 0 when no uncertainty was computed
  std::vector<IdentifiedMode> modes;  // by frequency
  // The relaxed selection's other modes (SsiOptions::candidate_min_mpc), largest
  // cluster first, without uncertainty.
  std::vector<IdentifiedMode> candidates;
  std::vector<StabilizationPole> poles;
};

// Identifies the modes from `correlations` (which must reach lag 2i - 1). Throws Error
// (bad input) on invalid options or correlations too short for them, and Error
// (computation) when the decomposition fails.
SsiResult IdentifyModes(const Correlations& correlations, const SsiOptions& options);

// Modal phase collinearity (Pappa, Elliott, Schenk 1993), in [0, 1].
double ModalPhaseCollinearity(const Eigen::Ref<const Eigen::VectorXcd>& shape);
// Mean phase deviation from the best straight line through the shape, degrees.
double MeanPhaseDeviation(const Eigen::Ref<const Eigen::VectorXcd>& shape);

}  // namespace suspcal

#endif  // SUSPCAL_IDENTIFICATION_SSI_H_
