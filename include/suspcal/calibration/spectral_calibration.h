// Calibration from the record's spectrum: each corner's spring and damper fitted to the
// Welch cross-spectral matrix of the accelerations by Whittle maximum likelihood, with
// the road's input level and each channel's noise estimated alongside. It uses the whole
// band, not only the identified modes: standing, its scatter is the Cramér-Rao bound's
// of information_bound.h, where the modal fit's errors are 4-25 times it
// (docs/spectral_fit.md §2, docs/results/calibration.md §7).
#ifndef SUSPCAL_CALIBRATION_SPECTRAL_CALIBRATION_H_
#define SUSPCAL_CALIBRATION_SPECTRAL_CALIBRATION_H_

#include <Eigen/Core>
#include <string>

#include "suspcal/calibration/calibration.h"
#include "suspcal/recording/spectrum.h"
#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// How the spectral fit's covariance is computed (docs/spectral_fit.md eqs. 11.6, 11.9).
enum class SpectralCovariance {
  // H⁻¹ V H⁻¹, with V the score's covariance under the Welch estimate's correlations
  // between neighbouring bins and overlapping segments: the estimator's variance.
  kSandwich,
  // H⁻¹, Whittle's information alone, as if each bin were worth samples / segment
  // independent spectra: right for spectra smooth over a few bins, conservative at
  // speed.
  kInformation,
};

// Whether the spectral fit estimates the masses beside the springs and dampers. Freed,
// the 7 masses and inertias are fitted within 0.5-2x nominal (eq. 11.8 of
// docs/spectral_fit.md), for cars whose load or wheel assemblies are not known exactly,
// and reported as the parameters "sprung_mass", "pitch_inertia", "roll_inertia" and
// "FL.unsprung_mass" .. "RR.unsprung_mass".
enum class MassFit {
  kKnown,        // the vehicle file's masses, as given
  kFree,         // fitted, standing and at speed
  kFreeAtSpeed,  // fitted on a road driven at speed (speed > 0), known standing
};

struct SpectralCalibrationOptions {
  // Welch segments (Hann window, 50 % overlap), s; the resolution is 1 / segment.
  double segment_s = 20.48;
  // The band fitted, Hz (0 < low < high <= Nyquist).
  double band_low_hz = 0.5;
  double band_high_hz = 20;
  // At speed, give the rear wheels inputs of their own beside the delayed front tracks
  // (eq. 11.5 of docs/spectral_fit.md).
  bool rear_inputs = true;
  // When the linear model misses the record (its adequacy test fails), the fit is made
  // again with a force across each suspension beside the road's inputs, of a common
  // spectral shape (eq. 12.7 of docs/verdict.md): what a nonlinear damper's force leaves
  // beside its equivalent linear one, which at speed fills the channel combinations the
  // road does not drive. kFreeAtSpeed (the default): at speed only; kFree: standing
  // too; kKnown: never.
  MassFit suspension_forces = MassFit::kFreeAtSpeed;
  // Which masses are fitted too (eq. 11.8): by default at speed, where a mass a few
  // percent off biases the springs and dampers (docs/spectral_fit.md §2).
  MassFit masses = MassFit::kFreeAtSpeed;
  // Fit each axle's tyre stiffness too (both tyres of an axle scale together), within
  // 0.5-2x nominal, reported as "front.tyre_stiffness" and "rear.tyre_stiffness": a
  // wheel accelerometer makes it identifiable (docs/spectral_fit.md §2).
  bool free_tyres = false;
  // The record was sampled with no anti-alias filter (as the simulator samples body
  // sensors): the model adds the spectrum folded from f - fs and f + fs (eq. 11.10).
  // Off for a record low-pass filtered before sampling, and for any layout with a wheel
  // accelerometer (whose reading no logger samples unfiltered, nor the simulator).
  bool aliasing = true;
  // At speed, fit the rear wheels' delay too, from the road's wheelbase / speed within
  // 2 % of it: for a delay found from the record (road_delay.h), whose sigma the fit
  // then gives with the vehicle's values free (CalibrationSummary::road_delay).
  bool free_delay = false;
  // When the linear model misses a record at speed, the fit is made again with the
  // delay's spread over the record (a speed that is not quite steady, eq. 11.15 of
  // docs/spectral_fit.md), before the suspension forces are added.
  bool delay_spread = true;
  // Bounds of each spring and damper, as factors of its nominal value.
  double lower_factor = 0.2;
  double upper_factor = 5.0;
  // Reweightings of the least squares (eq. 11.4), until no ln(value) moves by more than
  // `tolerance` in a round.
  int max_reweightings = 30;
  double tolerance = 1e-4;
  // Levenberg-Marquardt iterations of each reweighted solve (Ceres): few, since the
  // weights are refreshed after them (fewer iterations in all than solving each round
  // to convergence, docs/spectral_fit.md §2).
  int max_iterations = 3;
  // A value whose sigma of ln(value) exceeds this is reported as not determined.
  double max_determined_log_std = 0.7;
  // Two refined minima whose chi² (2 x cost) differ by less than this are an ambiguity.
  double ambiguity_chi2 = 4.0;
  SpectralCovariance covariance = SpectralCovariance::kSandwich;
  // The fit's chi² over its expected value (eq. 11.7) scales the covariance when above
  // 1; this tests it, by band and channel too, for a verdict (docs/verdict.md).
  AdequacyOptions adequacy;

  bool IsValid(std::string* error) const;
};

// Whether a fit with `options` on `road` estimates the masses.
bool FitsMasses(const SpectralCalibrationOptions& options, const RoadOptions& road);

// The estimator of the record's spectrum with `options`' segment and band, for a record
// of `channels` channels at `sample_rate_hz` Hz. Throws Error (bad input) for invalid
// options or a band beyond the Nyquist frequency.
CrossSpectrumEstimator SpectrumEstimatorFor(int channels, double sample_rate_hz,
                                            const SpectralCalibrationOptions& options);

// The same estimator run over a record in memory (channels x samples, m/s²), the
// samples of `excluded` (a transient screen's) left out.
CrossSpectrum RecordSpectrum(const Eigen::Ref<const Eigen::MatrixXd>& data,
                             double sample_rate_hz,
                             const SpectralCalibrationOptions& options,
                             const std::vector<SampleRange>& excluded = {});

// Fits `nominal`'s per-corner springs and dampers to `spectrum` (from
// SpectrumEstimatorFor; channels in the order of `layout`, m/s²). `road` says how the
// wheels are driven: standing (speed 0) each wheel by its own input; at speed the rear
// wheels by the front ones' tracks after wheelbase / speed, plus inputs of their own.
// The fit starts from the springs and dampers of `start` (for example a modal
// calibration's fitted vehicle). The summary's modes are left empty. Throws Error (bad
// input) for invalid options, vehicle, layout or road, a spectrum of other channels or
// of fewer than two segments, and Error (computation) when the fit does not converge.
CalibrationSummary CalibrateFromSpectrum(const Vehicle& nominal,
                                         const SensorLayout& layout,
                                         const CrossSpectrum& spectrum,
                                         const RoadOptions& road, const Vehicle& start,
                                         const SpectralCalibrationOptions& options);

// A modal calibration refined by the spectrum: CalibrateFromSpectrum from its fitted
// vehicle and from each of its ambiguities; the lowest minimum wins and another within
// options.ambiguity_chi2 is reported as an ambiguity. The modal fit's identified modes
// are kept, with the refined model's f and zeta beside them, and its global starts.
CalibrationSummary RefineBySpectrum(const CalibrationSummary& modal,
                                    const Vehicle& nominal, const CrossSpectrum& spectrum,
                                    const RoadOptions& road,
                                    const SpectralCalibrationOptions& options);

// calibrate's default pipeline: the modal fit (Calibrate) of `modes`, refined by the
// spectrum (RefineBySpectrum). When the modal fit cannot be made (no body mode pairs
// with the model), the spectral fit alone from the nominal values, and `note` (if not
// null) says why. Throws what those throw.
CalibrationSummary CalibrateModalThenSpectral(
    const Vehicle& nominal, const SensorLayout& layout,
    const std::vector<IdentifiedMode>& modes, const CrossSpectrum& spectrum,
    const RoadOptions& road, const CalibrationOptions& modal_options,
    const SpectralCalibrationOptions& options, std::string* note = nullptr);

}  // namespace suspcal

#endif  // SUSPCAL_CALIBRATION_SPECTRAL_CALIBRATION_H_
