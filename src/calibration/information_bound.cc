#include "suspcal/calibration/information_bound.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "simulation/internal/vehicle_spectrum.h"
#include "simulation/internal/whittle.h"
#include "suspcal/error.h"

namespace suspcal {

bool InformationBoundOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (!(std::isfinite(duration_s) && duration_s > 0)) {
    return fail(fmt::format("duration must be > 0 s, got {}", duration_s));
  }
  if (!(std::isfinite(sample_rate_hz) && sample_rate_hz > 0)) {
    return fail(fmt::format("sample rate must be > 0 Hz, got {}", sample_rate_hz));
  }
  if (!std::isfinite(noise_snr_db)) {
    return fail(fmt::format("noise SNR must be finite dB, got {}", noise_snr_db));
  }
  if (!(band_low_hz >= 0 && band_low_hz < band_high_hz &&
        band_high_hz <= sample_rate_hz / 2)) {
    return fail(fmt::format("band must satisfy 0 <= low < high <= {} Hz, got {}:{}",
                            sample_rate_hz / 2, band_low_hz, band_high_hz));
  }
  if (!(frequency_points >= 100 && frequency_points <= 10000000)) {
    return fail(
        fmt::format("frequency points must be in [100, 1e7], got {}", frequency_points));
  }
  return true;
}

InformationBound ComputeInformationBound(const Vehicle& vehicle,
                                         const SensorLayout& layout,
                                         const RoadOptions& road,
                                         const InformationBoundOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("information bound options: " + error);
  if (!vehicle.IsValid(&error))
    ThrowBadInput(fmt::format("vehicle {}: {}", vehicle.name, error));
  if (!layout.IsValid(&error)) ThrowBadInput("sensor layout: " + error);
  if (!road.IsValid(&error)) ThrowBadInput("road: " + error);
  if (road.type == RoadType::kBump) {
    ThrowBadInput("road: the bound needs a stationary random road, not a bump");
  }
  const Eigen::VectorXd noise_density =
      internal::SignalVariance(vehicle, layout, road, options.sample_rate_hz / 2) *
      std::pow(10.0, -options.noise_snr_db / 10) / options.sample_rate_hz;
  internal::InputModel inputs;
  inputs.unknown_correlation = options.unknown_input_correlation;
  const Eigen::VectorXd input_density = Eigen::VectorXd::Constant(
      internal::RoadInputs(road, inputs), internal::InputDensity(road));
  const internal::VehicleSpectrum spectrum = internal::MakeVehicleSpectrum(
      vehicle, layout, road, input_density, noise_density, inputs);
  const Eigen::MatrixXd information = internal::WhittleInformation(
      spectrum.model, spectrum.parameters, options.duration_s, options.band_low_hz,
      options.band_high_hz, options.frequency_points);
  // Scaled to unit diagonal, the information must be well conditioned to be inverted.
  const Eigen::VectorXd scale = information.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd scaled = scale.asDiagonal() * information * scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(scaled);
  if (!scale.allFinite() ||
      eigen.eigenvalues()(0) <= 1e-12 * eigen.eigenvalues().maxCoeff()) {
    ThrowComputation(
        "information bound: the recording's information matrix is singular; some "
        "parameter cannot be determined from it");
  }
  const Eigen::MatrixXd inverse = scale.asDiagonal() * eigen.eigenvectors() *
                                  eigen.eigenvalues().cwiseInverse().asDiagonal() *
                                  eigen.eigenvectors().transpose() * scale.asDiagonal();
  InformationBound bound;
  bound.covariance = inverse.topLeftCorner(2 * kNumCorners, 2 * kNumCorners);
  bound.nuisance_parameters = spectrum.nuisance;
  for (int c = 0; c < kNumCorners; ++c) {
    bound.spring_std[c] = std::sqrt(bound.covariance(c, c));
    bound.damper_std[c] = std::sqrt(bound.covariance(kNumCorners + c, kNumCorners + c));
  }
  return bound;
}

}  // namespace suspcal
