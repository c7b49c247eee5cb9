// Refinement of identified modes by maximum likelihood: Whittle's likelihood of the
// record's Welch cross-spectral matrices under a discrete-time modal model started from
// the SSI modes, with the covariance of f, zeta and the shapes from its information.
// Method and equations: docs/identification.md §6b.
#ifndef SUSPCAL_IDENTIFICATION_MODAL_REFINEMENT_H_
#define SUSPCAL_IDENTIFICATION_MODAL_REFINEMENT_H_

#include <string>
#include <vector>

#include "suspcal/identification/ssi.h"
#include "suspcal/recording/spectrum.h"

namespace suspcal {

struct ModalRefinementOptions {
  // Welch segment, s (> 0): its bins are 1 / segment apart. 20.48 s gives 0.05 Hz, a
  // seventh of a 1 Hz mode's half-power bandwidth at zeta 0.18.
  double segment_s = 20.48;
  // Lower end of the refined band, Hz; 0 = the analysis band's.
  double band_low_hz = 0;
  // Upper end of the refined band, Hz. Cars' body modes lie below 5 Hz, their wheel
  // hops near 10-15 Hz; the modes above are left as SSI found them, their tails below
  // it absorbed by the background.
  double band_high_hz = 5;
  // Terms Λ_m (f / f_high)^(2m) of the smooth background (eq. 6.12), >= 1.
  int background_terms = 2;
  // Times the whitening is refreshed from the model (eq. 6.14), >= 1.
  int reweightings = 3;
  // Ceres iterations per reweighting, >= 1.
  int max_iterations = 50;
  // The delay of the rear wheels' input after the front ones', s (wheelbase / speed on
  // a road; 0 standing): > 0 gives each mode the delay terms of eq. 6.19, 4l more
  // unknowns.
  double input_delay_s = 0;
  // Whether two modes of different shapes may share a pole (the wheel hops of a
  // left/right-symmetric axle, an in-phase and an anti-phase mode nearly repeated).
  // Otherwise an added pole closer than 2 % to another counts as one peak fitted twice,
  // and two poles within 0.1 % as merged, whatever their shapes.
  bool repeated_poles = false;
  // Whether the solver moves the poles and shapes alone, the linear unknowns
  // (participations, delay terms, backgrounds) solved for at every step by least squares
  // (variable projection, eq. 6.20). At speed it converges where the direct fit stops at
  // its iteration limit, to a lower deviance, but it takes 1.3-3 times as long, and
  // there the delay terms take over part of the shapes and the errors grow
  // (docs/identification.md §6b): off by default.
  bool project_linear_unknowns = false;
  // With an input delay: whether the delay terms are tied to the participations of two
  // road tracks (eq. 6.21: S = H Hᴴ plus the background, H the response to the left and
  // right tracks, the rear wheels' input delayed), 2l + 8 unknowns a mode instead of the
  // 8l of eq. 6.19's free delay terms; standing (no delay) it changes nothing. Not with
  // `project_linear_unknowns`.
  bool two_track_inputs = false;

  // The channels the likelihood fits (indices, each once; empty: all). The others'
  // shape entries then follow from their cross-spectra with those, the poles held, by
  // linear least squares (eq. 6.22): for bands where some channels carry the modes and
  // the others mostly what the model has no modes for (a wheel hub's road-following
  // response under the body modes, a body's response to its dampers above them).
  // Not with two_track_inputs.
  std::vector<int> channels;

  bool IsValid(std::string* error) const;
};

struct ModalRefinementSummary {
  bool refined = false;  // false: the SSI values were kept, `message` says why
  std::string message;
  // The refined band, Hz (its low end as asked, else the spectrum's first bin).
  double band_low_hz = 0;
  double band_high_hz = 0;
  int bins = 0;              // frequencies fitted
  int channels = 0;          // fitted by the likelihood (ModalRefinementOptions::channels)
  int modes = 0;             // refined (those inside the band, after `dropped`)
  int dropped = 0;           // start modes inside the band the likelihood found
                             // spurious, or the fit moved out of it or to a damping
                             // limit
  bool model_start = false;  // the fit kept started from the model's modes (eq. 6.18)
  bool projected = false;    // its linear unknowns were projected out (eq. 6.20)
  bool two_tracks = false;   // its delay terms were those of two tracks (eq. 6.21)
  int candidates = 0;        // modes of SSI's relaxed selection the likelihood kept
  int added = 0;             // other modes SSI missed that the likelihood found (6.17)
  int parameters = 0;        // unknowns: 4l a mode, 8l with the delay, 2l + 8 with
                             // two tracks, and the background's
  int iterations = 0;        // Ceres iterations, all reweightings
  // Whether every round of the fit kept ended within Ceres' tolerances; false when one
  // stopped at `max_iterations`, and the estimate is then where the solver stopped.
  bool converged = false;
  // Σ r² of eq. 6.13 at the estimate over its number of residuals. The weight N/L of
  // eq. 6.13 counts segments that do not overlap, while Welch's average takes about
  // 2N/L half-overlapping ones: when the model holds this is about 1.056 (N/L) / K =
  // 0.53 (docs/spectral_fit.md eq. 11.7); 0.50 on the shipped record, 0.41-0.44 at
  // speed (docs/identification.md §6b).
  double chi2_per_residual = 0;
  double deviance = 0;  // -2 ln L of the fit kept (eq. 6.15)
};

// The Welch estimator the refinement of a record of `channels` channels at
// `sample_rate_hz` Hz needs, over [low, options.band_high_hz] Hz. Throws Error (bad input)
// for invalid options or a band beyond the Nyquist frequency.
CrossSpectrumEstimator RefinementSpectrumEstimator(int channels, double sample_rate_hz,
                                                   double low,
                                                   const ModalRefinementOptions& options);

// Starts the refinement may try beside SSI's modes.
struct RefinementStarts {
  // SSI's relaxed selection (SsiResult::candidates): each inside the band is added when
  // the likelihood ratio test finds it significant; with no SSI mode in the band, the
  // fit starts from them.
  std::vector<IdentifiedMode> candidates;
  // A model's predicted modes (with a vehicle: its modes at the sensors): a second fit
  // starts from those inside the band, and the likelihood chooses between the two
  // (eq. 6.18).
  std::vector<IdentifiedMode> predicted;
};

// Refines those of `modes` (from SSI) inside the spectrum's band jointly
// by Whittle's maximum likelihood (eqs. 6.12-6.15): frequency, damping ratio, shape,
// their standard deviations, MPC and MPD are replaced; the cluster statistics stay. A
// mode whose removal the likelihood ratio test does not reject (eq. 6.16: a duplicate
// of another, or a spurious pole) is removed from `modes`; modes SSI missed are added
// from `starts` or where the fit falls short when it finds them significant (eq. 6.17).
// When the fit fails (a model spectrum not positive definite, a pole leaving the band
// or the damping range, two poles merging) the modes are left as they were and the
// summary says why. Throws Error (bad input) for invalid options or a spectrum of other
// channels than the modes.
ModalRefinementSummary RefineModes(const CrossSpectrum& spectrum,
                                   const ModalRefinementOptions& options,
                                   std::vector<IdentifiedMode>* modes,
                                   const RefinementStarts& starts = {});

}  // namespace suspcal

#endif  // SUSPCAL_IDENTIFICATION_MODAL_REFINEMENT_H_
