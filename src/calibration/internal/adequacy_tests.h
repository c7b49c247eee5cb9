// The adequacy tests of the modal and spectral fits (docs/verdict.md §1), shared by
// both fits' summaries.
#ifndef SUSPCAL_CALIBRATION_INTERNAL_ADEQUACY_TESTS_H_
#define SUSPCAL_CALIBRATION_INTERNAL_ADEQUACY_TESTS_H_

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "suspcal/calibration/adequacy.h"
#include "suspcal/calibration/calibration.h"
#include "suspcal/recording/spectrum.h"

namespace suspcal::internal {

// A spectral fit at its solution, per frequency bin of the measured spectrum.
struct SpectralBinFit {
  Eigen::VectorXd chi2;           // ||R_k||², the bin's squared residuals (eq. 11.2)
  Eigen::VectorXd expected_chi2;  // their expectation under the fitted model (eq. 11.7)
  Eigen::MatrixXd model_power;    // bins x channels: the model's S̄_ii(f_k)
};

// The bands the misfit is tested in: octaves of [low, high] from low, a last one of
// less than half an octave joined to the one below (eq. 12.1).
std::vector<std::pair<double, double>> AdequacyBands(double low_hz, double high_hz);

// The spectral fit's tests: the whole band's mismatch, each band's, and each channel's
// power in each band of the fitted band (eqs. 12.1-12.3), with "model_mismatch", "band_misfit" and
// "channel_misfit" findings for those beyond their bounds.
Adequacy SpectralAdequacy(const CrossSpectrum& measured, const SpectralBinFit& fit,
                          const SensorLayout& layout, double band_low_hz,
                          double band_high_hz, const AdequacyOptions& options);

// The modal fit's test: chi² / dof against its bound (eq. 12.4).
Adequacy ModalAdequacy(double chi2, int dof, const AdequacyOptions& options);

// Adds to `summary`'s adequacy an "at_bound" finding for each value the fit pinned to
// its upper bound, or (for a value other than a corner's spring or damper) to either
// bound, and a "not_converged" finding when it did not converge.
void AddValueFindings(CalibrationSummary* summary);

}  // namespace suspcal::internal

#endif  // SUSPCAL_CALIBRATION_INTERNAL_ADEQUACY_TESTS_H_
