// Whether a fit's model explains the recording, judged by the fit's own statistics: its
// misfit against the misfit the model itself predicts (overall, by band and by
// channel), its convergence and the values it pinned to their bounds. A fit that fails
// gives no verdict on the car, however its values come out (docs/verdict.md).
#ifndef SUSPCAL_CALIBRATION_ADEQUACY_H_
#define SUSPCAL_CALIBRATION_ADEQUACY_H_

#include <string>
#include <vector>

namespace suspcal {

struct AdequacyOptions {
  // The probability that a record of a car that is exactly the model fails one of the
  // tests by chance, all of one fit's tests together (Bonferroni).
  double false_rejection = 0.01;
  // A real car is not exactly the 7-DOF model (its dampers are not linear, its body is
  // not rigid): these are the model errors tolerated beyond the statistical bounds. The
  // whole fit's mismatch (chi² over its expectation) may exceed its bound by
  // `mismatch_allowance`, one band's by `band_allowance`, and one channel's power in a
  // band may differ from the model's by `power_allowance_db` beyond its bound.
  double mismatch_allowance = 0.5;
  double band_allowance = 1.0;
  double power_allowance_db = 3.0;

  bool IsValid(std::string* error) const;
};

// The spectral fit's misfit in one band (docs/verdict.md eqs. 12.1-12.3).
struct BandAdequacy {
  double low_hz = 0;
  double high_hz = 0;
  // Σ r² over the band's bins against its expectation under the fitted model.
  double mismatch = 1;
  double mismatch_limit = 0;
  // Per channel (the layout's order): 10 log10 of the measured auto-spectrum's power in
  // the band over the fitted model's, and the bound on its size.
  std::vector<double> power_db;
  double power_limit_db = 0;
};

// Why a fit's values cannot carry a verdict: a machine-readable reason and its words.
struct AdequacyFinding {
  // "not_converged", "model_mismatch", "band_misfit", "channel_misfit", "at_bound".
  std::string reason;
  std::string message;
};

struct Adequacy {
  bool converged = true;
  // The whole fit's chi² over its expectation under the fitted model: eq. 11.7 of
  // docs/spectral_fit.md for the spectral fit, chi² / (residuals - unknowns) for the
  // modal one; and the bound it is held to.
  double mismatch = 1;
  double mismatch_limit = 0;
  std::vector<BandAdequacy> bands;  // the spectral fit's; empty for the modal fit
  std::vector<AdequacyFinding> findings;

  bool adequate() const { return findings.empty(); }
};

}  // namespace suspcal

#endif  // SUSPCAL_CALIBRATION_ADEQUACY_H_
