#include "monitor/internal/model_correlations.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "simulation/internal/vehicle_spectrum.h"

namespace suspcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
// The frequency grid, Hz: 0.05 Hz changes the monitor's sensitivities by under 1e-6
// of those of 0.005 Hz on the ride band.
constexpr double kFrequencyStep = 0.05;
// How many cut-offs up the grid reaches.
constexpr double kFilterReach = 4;

// The digital Butterworth's |H|² at f (bilinear transform, pre-warped:
// docs/identification.md eq. 1.1).
double FilterGain(double f, const Conditioning& c) {
  if (c.cutoff_hz <= 0) return 1.0;
  const double ratio = std::tan(kPi * f / c.recording_rate_hz) /
                       std::tan(kPi * c.cutoff_hz / c.recording_rate_hz);
  return 1 / (1 + std::pow(ratio, 2 * c.filter_order));
}

}  // namespace

std::vector<Eigen::MatrixXd> ModelLagCorrelations(const Vehicle& vehicle,
                                                  const SensorLayout& layout,
                                                  const RoadOptions& road,
                                                  const Conditioning& conditioning,
                                                  int max_lag) {
  const int l = layout.size();
  const VehicleSpectrum spectrum = MakeVehicleSpectrum(
      vehicle, layout, road, Eigen::VectorXd::Ones(RoadInputs(road, {})),
      Eigen::VectorXd::Zero(l), {});
  const double fs = conditioning.recording_rate_hz;
  // Above 4 cut-offs the filter's gain is below 4^-16 = 2.3e-10: the grid stops there.
  const double top = conditioning.cutoff_hz > 0
                         ? std::min(fs / 2, kFilterReach * conditioning.cutoff_hz)
                         : fs / 2;
  const int points = static_cast<int>(std::ceil(top / kFrequencyStep));
  const double df = top / points;
  std::vector<Eigen::MatrixXd> lags(max_lag + 1, Eigen::MatrixXd::Zero(l, l));
  Eigen::MatrixXcd s, folded;
  for (int j = 0; j < points; ++j) {
    const double f = (j + 0.5) * df;
    folded.setZero(l, l);
    for (double alias : {0.0, -fs, fs}) {
      spectrum.model(f + alias, &s, nullptr);
      folded += s;
    }
    const double weight = 2 * df * FilterGain(f, conditioning);
    // R_k = ∫ S(f) e^{2πi f k q / fs} df over both signs of f = 2 Re ∫_0^{fs/2}.
    for (int k = 0; k <= max_lag; ++k) {
      lags[k] +=
          (weight * std::polar(1.0, 2 * kPi * f * k * conditioning.factor / fs) * folded)
              .real();
    }
  }
  return lags;
}

}  // namespace suspcal::internal
