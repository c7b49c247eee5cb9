// The spectral matrix of the body accelerations of the 7-DOF model on a random road,
// with its derivatives with respect to the per-corner parameters and the nuisance
// parameters (docs/spectral_fit.md eqs. 10.2-10.3).
#ifndef SUSPCAL_SIMULATION_INTERNAL_VEHICLE_SPECTRUM_H_
#define SUSPCAL_SIMULATION_INTERNAL_VEHICLE_SPECTRUM_H_

#include <Eigen/Core>
#include <vector>

#include "simulation/internal/whittle.h"
#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal::internal {

// How the road drives the wheels.
struct InputModel {
  // At speed, the rear wheels also get an input of their own beside the delayed front
  // track (two more inputs): real rear tyres do not run in the front ones' tracks
  // exactly (docs/spectral_fit.md eq. 11.5).
  bool independent_rear = false;
  // The inputs' covariances are nuisance parameters too (the bound only).
  bool unknown_correlation = false;
  // Four more inputs after the road's: a white force across each suspension, the part
  // of a nonlinear damper's or spring's force that its equivalent linear one leaves
  // (docs/verdict.md eq. 12.7).
  bool suspension_forces = false;
  // The forces' common spectral shape: their densities times exp(s(f)), s linear in
  // ln f between these frequencies (Hz, increasing), constant beyond, 0 at the first;
  // its values at the others are nuisance parameters. Empty: white forces.
  std::vector<double> force_shape_hz;

  // At speed, the rear wheels' delay is a parameter too: its log is the spectrum's last,
  // after the noise. The road's cut-off stays the given speed's (it shapes the spectrum
  // well below any fitted band).
  bool free_delay = false;
  // At speed with the rear wheels' own inputs: the delay spreads over the record (a
  // speed that is not quite steady), with variance σ² a parameter after the delay's, in
  // ms² (docs/spectral_fit.md eq. 11.15): the rear wheels get the front tracks times
  // their coherence exp(-w² σ² / 2), and the rest of the tracks' power as inputs of
  // their own.
  bool delay_spread = false;

  int ShapeParameters() const {
    return suspension_forces && force_shape_hz.size() > 1
               ? static_cast<int>(force_shape_hz.size()) - 1
               : 0;
  }
};

// Parameters of the spectrum beyond the per-corner springs and dampers, with `masses`:
// the ln of each DOF's mass, M_jj: sprung mass, pitch and roll inertia, the unsprung
// masses FL..RR.
inline constexpr int kMassParameters = 7;
// With `tyres`: the ln of each axle's tyre stiffness, front then rear (both tyres of an
// axle scale together).
inline constexpr int kTyreParameters = 2;

// Independent inputs of a random road: one per wheel standing; at speed the left and
// right tracks (the rear wheels follow the front ones after wheelbase / speed), and the
// rear wheels' own inputs with `independent_rear`; then the suspension forces with
// `suspension_forces` (in N, where the road's are in m/s).
int RoadInputs(const RoadOptions& road, const InputModel& inputs);

// Two-sided density of the road velocity, (m/s)²/Hz (eq. 6.2 of docs/model.md).
double InputDensity(const RoadOptions& road);

// The two-sided spectral matrix, (m/s²)²/Hz, of the noise-free accelerations at
// frequency f (Hz) is H(f) Q H(f)ᴴ with Q = diag(input_density) (eq. 10.2):
//   H = -w² P Z⁻¹ (Kt + i w Ct) E(f) / (i w + wc),  Z = K - w² M + i w C,  w = 2 pi f,
// P the sensors' body rows, E(f) the inputs under each wheel, wc the road's cut-off.
// Adding the noise density diag(noise_density) gives S(f).
struct VehicleSpectrum {
  // `derivatives` may be null when only S is wanted.
  SpectralModel model;
  // The parameters, in order: log k FL..RR, log c FL..RR, with `tyres` the log of the
  // axles' tyre stiffnesses (kTyreParameters), with `masses` the log of the 7 masses
  // (kMassParameters), then the nuisance ones: the log level of each input,
  // the forces' shape values, the inputs' covariances when asked, the log noise
  // density of each channel, with a free delay at speed its log, and with a spread
  // its variance (ms²).
  int parameters = 0;
  int nuisance = 0;
};

// The noise-free variance of each channel, (m/s²)², over 0 .. `nyquist` Hz, every input
// at the road's density.
Eigen::VectorXd SignalVariance(const Vehicle& vehicle, const SensorLayout& layout,
                               const RoadOptions& road, double nyquist);

// The readings per unit road height under each wheel, sensors x wheels (FL..RR), at
// frequency f (Hz): -w² P Z⁻¹ (Kt + i w Ct), H(f) of eq. 10.2 before the inputs' E(f)
// and the road's cut-off.
Eigen::MatrixXcd RoadHeightResponse(const Vehicle& vehicle, const SensorLayout& layout,
                                    double f);

// `input_density`: two-sided density of each input, (m/s)²/Hz (RoadInputs entries);
// `noise_density`: two-sided density of each channel's white noise, (m/s²)²/Hz.
// `force_shape`: the shape's values at inputs.force_shape_hz[1..] (ShapeParameters()).
// `delay_s`: the rear wheels' delay with inputs.free_delay at speed (else the road's,
// wheelbase / speed); `spread`: its variance with inputs.delay_spread, ms². `tyres`:
// the derivatives by the axles' tyre stiffnesses too.
VehicleSpectrum MakeVehicleSpectrum(const Vehicle& vehicle, const SensorLayout& layout,
                                    const RoadOptions& road,
                                    const Eigen::VectorXd& input_density,
                                    const Eigen::VectorXd& noise_density,
                                    const InputModel& inputs, bool masses = false,
                                    const Eigen::VectorXd& force_shape = {},
                                    double delay_s = 0, double spread = 0,
                                    bool tyres = false);

// Whether the spectrum on `road` has the delay's parameter, and the spread's.
inline bool HasDelayParameter(const RoadOptions& road, const InputModel& inputs) {
  return inputs.free_delay && road.speed_m_s > 0;
}
inline bool HasSpreadParameter(const RoadOptions& road, const InputModel& inputs) {
  return inputs.delay_spread && inputs.independent_rear && road.speed_m_s > 0;
}
// The spread parameter's unit, s² (ms²).
inline constexpr double kSpreadUnit = 1e-6;

}  // namespace suspcal::internal

#endif  // SUSPCAL_SIMULATION_INTERNAL_VEHICLE_SPECTRUM_H_
