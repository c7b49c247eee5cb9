// The modal refinement residual: the record's Welch cross-spectral matrices against
// those of a discrete-time modal model (poles, shapes, participation vectors and a
// constant term), whitened by a model spectrum held fixed between reweightings, so that
// the reweighted least squares converge to Whittle's maximum-likelihood estimate of the
// modes. Formulas: docs/identification.md §6b (eqs. 6.12-6.15).
#ifndef SUSPCAL_IDENTIFICATION_INTERNAL_MODAL_SPECTRUM_RESIDUAL_H_
#define SUSPCAL_IDENTIFICATION_INTERNAL_MODAL_SPECTRUM_RESIDUAL_H_

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <complex>
#include <vector>

#include "suspcal/recording/spectrum.h"

namespace suspcal::internal {

// The two-sided spectral matrix of l channels sampled at fs (eq. 6.12):
//   S(f) = Σ_m Λ_m (f / f_ref)^(2m) + P(z) + P(z)ᴴ,  P(z) = Σ_r φ_r γ_rᵀ / (z - μ_r) +
//   φ̄_r γ̄_rᵀ / (z - μ̄_r), z = exp(2πi f / fs),  μ_r = exp(λ_r / fs),  λ_r = ω_r (-ζ_r + i
//   √(1 - ζ_r²)),
// ω_r = 2π f_r: the spectrum of y_t whose correlations are R_k = C A^(k-1) G (k >= 1)
// with A in modal form, plus a smooth background (m = 0 .. terms - 1): the sensors'
// white noise and the tails of modes outside the fitted band. Parameters of mode r, 4l
// in all: f_r (Hz), ζ_r, the shape φ_r (complex, l entries, the one at `reference`
// fixed to 1, so 2(l - 1) reals: Re, Im of the others in channel order) and its
// participation vector γ_r (complex, 2l reals: Re, Im per channel); then each Λ_m (real
// symmetric, its l(l + 1)/2 entries on and above the diagonal, row by row).
// With an input delay τ > 0 (rear wheels following the front ones on a road, eq. 6.19)
//   S(f) += e^(2πi f τ) X(z) + e^(-2πi f τ) X(z)ᴴ,
//   X(z) = Σ_r φ_r c_rᵀ / (z - μ_r) + φ̄_r c̄_rᵀ / (z - μ̄_r) + d_r φ_rᴴ / (z̄ - μ̄_r) +
//          d̄_r φ_rᵀ / (z̄ - μ_r),
// and each mode has 4l more parameters after γ_r: c_r, then d_r (complex, Re, Im per
// channel); and after the Λ_m the delayed background
//   S(f) += Σ_m (f / f_ref)^(2m) (e^(2πi f τ) K_m + e^(-2πi f τ) K_mᵀ),
// each K_m real l x l (row by row): the products' constant parts, the correlation of the
// front and rear responses at lag τ.
// With `two_tracks` (τ > 0, eq. 6.21) the delay terms are instead tied to the inputs of
// two road tracks, white and independent, the rear wheels' delayed by τ:
//   S(f) = H(f) H(f)ᴴ + Σ_m Λ_m (f / f_ref)^(2m),
//   H(f) = Σ_r φ_r β_rᵀ / (z - μ_r) + φ̄_r β̃_rᵀ / (z - μ̄_r) + Σ_m (i f / f_ref)^m (E_m +
//          e^(-2πi f τ) F_m),
//   β_r = u_r + e^(-2πi f τ) v_r,  β̃_r = ū_r + e^(-2πi f τ) v̄_r,
// H (l x 2) the response to the two tracks: mode r's participations u_r of the front
// wheels and v_r of the rear ones (complex 2-vectors, Re, Im per track, after φ_r: 2l + 8
// parameters a mode), and after the Λ_m the real l x 2 E_m (front) and F_m (rear), row
// by row: the tails of the modes outside the band.
class ModalSpectrumModel {
 public:
  // `references`: per mode, the channel whose shape entry is 1. `reference_hz`: f_ref.
  // `delay_s`: τ, s (0: no delay terms). `two_tracks` (with τ > 0): eq. 6.21.
  ModalSpectrumModel(int channels, double sample_rate_hz, std::vector<int> references,
                     int background_terms, double reference_hz, double delay_s = 0,
                     bool two_tracks = false);

  int channels() const { return channels_; }
  int modes() const { return static_cast<int>(references_.size()); }
  bool two_tracks() const { return two_tracks_; }
  // Unknowns of one mode: 4l (eq. 6.12), 8l with the delay (6.19), 2l + 8 with two
  // tracks (6.21).
  static int ParametersPerMode(int channels, double delay_s, bool two_tracks) {
    if (two_tracks && delay_s > 0) return 2 * channels + 8;
    return (delay_s > 0 ? 8 : 4) * channels;
  }
  int parameters_per_mode() const {
    return ParametersPerMode(channels_, delay_s_, two_tracks_);
  }
  int num_parameters() const {
    if (two_tracks_) return DelayedBackgroundOffset() + background_terms_ * 4 * channels_;
    return DelayedBackgroundOffset() +
           (delay_s_ > 0 ? background_terms_ * channels_ * channels_ : 0);
  }
  // Index of mode r's first parameter (its f), of Λ₀'s first entry and of K₀'s (E₀'s
  // with two tracks).
  int ModeOffset(int r) const { return r * parameters_per_mode(); }
  int BackgroundOffset() const { return modes() * parameters_per_mode(); }
  int DelayedBackgroundOffset() const {
    return BackgroundOffset() + background_terms_ * channels_ * (channels_ + 1) / 2;
  }

  // Mode r's shape from theta (the reference entry 1).
  Eigen::VectorXcd Shape(const double* theta, int r) const;

  // Σ_j w_j S(f_j) over the points f_j with weights w_j (one point with weight 1 for S
  // itself, a window's kernel for the expected Welch estimate) and, when `derivatives`
  // is not null, its derivatives by every θ_a side by side (l x l num_parameters(),
  // resized). The modes enter through scalars only (φγᵀ does not depend on f), so the
  // weighted sum is taken over those scalars, not over l x l matrices.
  void Evaluate(const double* theta, const std::vector<double>& f,
                const std::vector<double>& w, Eigen::MatrixXcd* s,
                Eigen::MatrixXcd* derivatives) const;

 private:
  // The modes' causal part P (eq. 6.12, and eq. 6.19's delay terms), weighted over the
  // points z (at f), added to `half`, and the derivatives of that part to `derivatives`
  // when it is not null (S = half + halfᴴ, made Hermitian by Evaluate).
  void AddModes(const double* theta, const std::vector<std::complex<double>>& z,
                const std::vector<double>& f, const std::vector<double>& w,
                Eigen::MatrixXcd* half, Eigen::MatrixXcd* derivatives) const;
  // Mode r's delay terms (eq. 6.19) added to `half` (the weighted sum of the causal part
  // P + X over the points z = exp(2πi f / fs)), and their derivatives to `derivatives`
  // when it is not null; dμ/df and dμ/dζ of its pole μ.
  void AddDelayTerms(const double* theta, int r,
                     const std::vector<std::complex<double>>& z,
                     const std::vector<double>& f, const std::vector<double>& w,
                     std::complex<double> mu, std::complex<double> dmu_df,
                     std::complex<double> dmu_dzeta, Eigen::MatrixXcd* half,
                     Eigen::MatrixXcd* derivatives) const;
  // The part H Hᴴ of eq. 6.21, weighted over the points z (at f), set in `s`, and its
  // derivatives in `derivatives` when it is not null (as Evaluate's).
  void EvaluateTwoTracks(const double* theta, const std::vector<std::complex<double>>& z,
                         const std::vector<double>& f, const std::vector<double>& w,
                         Eigen::MatrixXcd* s, Eigen::MatrixXcd* derivatives) const;

  int channels_;
  double sample_rate_;
  std::vector<int> references_;
  int background_terms_;
  double reference_hz_;
  double delay_s_;
  bool two_tracks_;
};

// Residuals (l² per bin): the entries of
//   sqrt(w) L⁻¹ (Ŝ(f_k) - S̄(f_k; θ)) L⁻ᴴ,  L Lᴴ = S̄(f_k; θ_w)  (eq. 6.13),
// S̄ the model spectrum smoothed by the window's kernel (the expected Welch estimate),
// w = samples / segment, diagonal entries as they are, each pair above the diagonal as
// sqrt(2) Re and sqrt(2) Im. θ_w is the last Reweight, or the measured spectrum itself
// before any. One parameter block: θ of ModalSpectrumModel.
class ModalSpectrumResidual final : public ceres::CostFunction {
 public:
  ModalSpectrumResidual(ModalSpectrumModel model, CrossSpectrum measured);

  // Whitens by the model spectrum at θ from now on. False when it is not positive
  // definite at some bin.
  bool Reweight(const double* theta);
  // Counts the whitenings taken by Reweight: 0 for the measured spectrum's.
  int whitening() const { return whitening_count_; }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  // Whittle's -2 ln L at θ, Σ_k w (ln det S̄_k + tr(S̄_k⁻¹ Ŝ_k)) (eq. 6.15); +inf when
  // S̄ is not positive definite at some bin.
  double Deviance(const double* theta) const;

  // Ŝ_k - S̄_k(θ) at every bin.
  std::vector<Eigen::MatrixXcd> Misfit(const double* theta) const;

  // The smoothed model spectrum S̄ at bin k and, when `derivatives` is not null, its
  // derivatives (as ModalSpectrumModel's).
  void Expected(const double* theta, int k, Eigen::MatrixXcd* s,
                Eigen::MatrixXcd* derivatives) const;

  const ModalSpectrumModel& model() const { return model_; }
  const CrossSpectrum& measured() const { return measured_; }
  int bins() const { return static_cast<int>(measured_.frequencies.size()); }

 private:
  // S̄ at every bin, the bins spread over the cores.
  std::vector<Eigen::MatrixXcd> ExpectedAll(const double* theta) const;

  ModalSpectrumModel model_;
  CrossSpectrum measured_;
  // Per bin, vec(X) -> the packed entries of L⁻¹ X L⁻ᴴ (l(l + 1)/2 x l²).
  std::vector<Eigen::MatrixXcd> whitening_;
  int whitening_count_ = 0;
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_IDENTIFICATION_INTERNAL_MODAL_SPECTRUM_RESIDUAL_H_
