// The spectral calibration residual: the record's Welch cross-spectral matrices against
// the 7-DOF model's, whitened by a model spectrum held fixed between reweightings, so
// that the reweighted least squares converge to Whittle's maximum-likelihood estimate.
// Formulas: docs/spectral_fit.md §2 (eqs. 11.1-11.5).
#ifndef SUSPCAL_CALIBRATION_INTERNAL_SPECTRAL_RESIDUAL_H_
#define SUSPCAL_CALIBRATION_INTERNAL_SPECTRAL_RESIDUAL_H_

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "calibration/internal/modal_residual.h"
#include "simulation/internal/vehicle_spectrum.h"
#include "suspcal/recording/spectrum.h"
#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal::internal {

// What the model frees beyond the springs and dampers.
struct SpectralModelOptions {
  // At speed, the rear wheels get inputs of their own beside the delayed front tracks
  // (eq. 11.5).
  bool rear_inputs = true;
  // The 7 masses (sprung mass, pitch and roll inertia, unsprung masses FL..RR) are
  // unknowns too (eq. 11.8).
  bool masses = false;
  // The two axles' tyre stiffnesses are unknowns too (both tyres of an axle scale
  // together): a wheel accelerometer makes them identifiable.
  bool tyres = false;
  // The record was sampled at instants, with no anti-alias filter: the spectrum folded
  // from f - fs and f + fs is added to the model's (eq. 11.10).
  bool aliasing = true;
  // A white force across each suspension is an input too (eq. 12.7), its density a
  // nuisance parameter.
  bool suspension_forces = false;
  // Their common spectral shape's nodes, Hz (InputModel::force_shape_hz).
  std::vector<double> force_shape_hz;
  // At speed, the rear wheels' delay is an unknown too (its log theta's last entry),
  // starting from the road's wheelbase / speed.
  bool free_delay = false;
  // At speed, the delay spreads over the record (a speed not quite steady): its
  // variance, ms², is theta's last entry (eq. 11.15).
  bool delay_spread = false;
};

// Residuals (16 per frequency for 4 channels): the entries of
//   sqrt(w) L⁻¹ (Ŝ(f) - S̄(f; theta)) L⁻ᴴ,  L Lᴴ = S̄(f; theta_w)
// (eq. 11.2), S̄ the model spectrum smoothed by the window's kernel (the expected Welch
// estimate, eq. 11.3), w = samples / segment, the independent spectra each bin is worth
// (eq. 11.2), diagonal ones as they are, each pair above the diagonal as sqrt(2) Re and
// sqrt(2) Im. theta = [ln k / k0 (FL..RR), ln c / c0 (FL..RR), with options.tyres
// ln kt / kt0 (front, rear), with options.masses
// ln m / m0, ln Iy / Iy0, ln Ix / Ix0, ln mu / mu0 (FL..RR), then ln of each road
// input's density (and of each suspension force's), the forces' shape values, ln of
// each channel's noise density, with a free delay at speed ln of the delay (s), with
// the spread its variance (ms²)];
// theta_w is the last Reweight.
// One parameter block: theta.
class SpectralResidual final : public ceres::CostFunction {
 public:
  SpectralResidual(const Vehicle& nominal, const SensorLayout& layout,
                   const RoadOptions& road, CrossSpectrum measured,
                   const SpectralModelOptions& options = {});

  // Whitens by the model spectrum at `theta` from now on. False when theta gives an
  // invalid vehicle.
  bool Reweight(const double* theta);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  // At theta, with the current whitening, for a record whose spectrum is the model's
  // there (eq. 11.9): Whittle's information JᵀJ, the covariance of the score Jᵀr that
  // the Welch estimate's correlations between neighbouring bins and overlapping
  // segments give it (both p x p, p = num_parameters()), and the expected Σ r².
  struct Information {
    Eigen::MatrixXd information;
    Eigen::MatrixXd score_covariance;
    double expected_chi2 = 0;
    Eigen::VectorXd expected_chi2_by_bin;  // its terms, E ||R_k||² per frequency
  };
  // False for an invalid vehicle.
  bool InformationAt(const double* theta, Information* out) const;

  // At theta, with the current whitening, per frequency: ||R_k||² (the bin's squared
  // residuals) and each channel's model auto-spectrum S̄_ii (bins x channels). False for
  // an invalid vehicle.
  bool BinFitAt(const double* theta, Eigen::VectorXd* chi2,
                Eigen::MatrixXd* model_power) const;

  int num_parameters() const { return parameters_; }
  // The vehicle values at the head of theta, in order; the nuisance ones follow.
  const std::vector<FreeParameter>& vehicle_parameters() const { return free_; }
  int first_nuisance() const { return static_cast<int>(free_.size()); }
  // The suspension forces' log densities, when modelled: theta[first_force() ..
  // first_force() + forces()).
  int forces() const { return input_model_.suspension_forces ? kNumCorners : 0; }
  int first_force() const { return first_nuisance() + inputs_ - forces(); }
  // The forces' shape values: theta[first_shape() .. first_shape() + shapes()).
  int shapes() const { return shapes_; }
  int first_shape() const { return first_nuisance() + inputs_; }
  // The channels' log noise densities: theta[first_noise() .. + channels).
  int first_noise() const { return first_shape() + shapes_; }
  // The log delay's index when it is free, else -1; the spread's, when modelled.
  int delay_index() const {
    return free_delay_ ? first_noise() + static_cast<int>(layout_.size()) : -1;
  }
  int spread_index() const { return delay_spread_ ? parameters_ - 1 : -1; }
  // The road's delay, s: wheelbase / speed at speed (a free delay's start), else 0.
  double road_delay() const { return InputDelay(road_, nominal_.wheelbase()); }
  // `nominal` with the vehicle values of theta.
  Vehicle VehicleAt(const double* theta) const {
    return ApplyParameters(nominal_, free_, theta);
  }
  // theta's input and noise entries that make the model's power match the record's at
  // the nominal springs and dampers: a start.
  std::vector<double> NominalStart() const;

 private:
  // The model spectrum and, when `derivatives` is set, its derivatives, on the half-bin
  // grid that the kernel smooths, into grid_ and grid_derivatives_. False for an invalid
  // vehicle.
  bool GridSpectra(const double* theta, bool derivatives) const;
  // Adds the noise-free spectrum at f - fs and f + fs (and its derivatives) to grid_,
  // evaluated every kAliasStride grid points and interpolated linearly between them.
  void AddAliases(const internal::VehicleSpectrum& spectrum, const Eigen::VectorXd& noise,
                  double first, bool derivatives) const;
  // The kernel-smoothed value of grid[.][parameter] (parameter -1: grid_) at bin k.
  void ExpectedAt(int k, int parameter, Eigen::MatrixXcd* out) const;

  Vehicle nominal_;
  SensorLayout layout_;
  RoadOptions road_;
  CrossSpectrum measured_;
  internal::InputModel input_model_;
  bool masses_ = false;
  bool tyres_ = false;
  bool aliasing_ = true;
  bool free_delay_ = false;
  bool delay_spread_ = false;
  std::vector<FreeParameter> free_;
  int inputs_ = 0;
  int shapes_ = 0;
  int parameters_ = 0;
  CrossKernels cross_kernels_;               // of measured_.segment
  std::vector<Eigen::MatrixXcd> whitening_;  // L⁻¹ per frequency
  // Per frequency, vec(X) -> the packed entries of L⁻¹ X L⁻ᴴ (internal::PackedWhitening).
  std::vector<Eigen::MatrixXcd> packed_whitening_;
  // Workspace of the evaluations, kept to save allocations (so one residual object must
  // not be evaluated from two threads at once; Ceres evaluates one block serially).
  mutable std::vector<Eigen::MatrixXcd> grid_;
  mutable std::vector<std::vector<Eigen::MatrixXcd>> grid_derivatives_;
};

}  // namespace suspcal::internal

#endif  // SUSPCAL_CALIBRATION_INTERNAL_SPECTRAL_RESIDUAL_H_
