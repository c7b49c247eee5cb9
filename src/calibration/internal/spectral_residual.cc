#include "calibration/internal/spectral_residual.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <complex>

#include "internal/hermitian.h"
#include "internal/parallel.h"
#include "simulation/internal/vehicle_spectrum.h"

namespace suspcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
// The folded spectrum (eq. 11.10) is evaluated every this many half-bins: between them
// it turns by 2π · 4 bins · delay, 0.23 rad on 20.48 s segments for a 2.8 m wheelbase at
// 15 m/s (0.37 rad for 3 m at 10 m/s), so linear interpolation errs by about θ²/8, under
// 2 % of a term that is itself at the noise's level.
constexpr int kAliasStride = 8;

// The vehicle values in the spectrum's order (internal::MakeVehicleSpectrum): springs,
// dampers, with `tyres` the axles' tyres, then with `masses` those of the bounce,
// pitch, roll and wheel DOFs.
std::vector<FreeParameter> VehicleParameters(bool masses, bool tyres) {
  std::vector<FreeParameter> free;
  for (Corner c : kAllCorners) free.push_back({ParameterKind::kSpringStiffness, c});
  for (Corner c : kAllCorners) free.push_back({ParameterKind::kDamperCoefficient, c});
  if (tyres) {
    free.push_back({ParameterKind::kTyreStiffness, Corner::kFL});
    free.push_back({ParameterKind::kTyreStiffness, Corner::kRL});
  }
  if (!masses) return free;
  free.push_back({ParameterKind::kSprungMass, Corner::kFL});
  free.push_back({ParameterKind::kPitchInertia, Corner::kFL});
  free.push_back({ParameterKind::kRollInertia, Corner::kFL});
  for (Corner c : kAllCorners) free.push_back({ParameterKind::kUnsprungMass, c});
  return free;
}

}  // namespace

SpectralResidual::SpectralResidual(const Vehicle& nominal, const SensorLayout& layout,
                                   const RoadOptions& road, CrossSpectrum measured,
                                   const SpectralModelOptions& options)
    : nominal_(nominal),
      layout_(layout),
      road_(road),
      measured_(std::move(measured)),
      input_model_{options.rear_inputs, false, options.suspension_forces,
                   options.force_shape_hz, options.free_delay, options.delay_spread},
      masses_(options.masses),
      tyres_(options.tyres),
      aliasing_(options.aliasing),
      free_delay_(internal::HasDelayParameter(road, input_model_)),
      delay_spread_(internal::HasSpreadParameter(road, input_model_)),
      free_(VehicleParameters(options.masses, options.tyres)),
      inputs_(internal::RoadInputs(road, input_model_)),
      shapes_(input_model_.ShapeParameters()),
      cross_kernels_(HannCrossKernels(measured_.segment)) {
  const int m = layout.size();
  parameters_ = first_nuisance() + inputs_ + shapes_ + m + (free_delay_ ? 1 : 0) +
                (delay_spread_ ? 1 : 0);
  set_num_residuals(m * m * static_cast<int>(measured_.frequencies.size()));
  mutable_parameter_block_sizes()->push_back(parameters_);
  whitening_.assign(measured_.frequencies.size(), Eigen::MatrixXcd::Identity(m, m));
  packed_whitening_.assign(measured_.frequencies.size(),
                           internal::PackedWhitening(Eigen::MatrixXcd::Identity(m, m)));
}

bool SpectralResidual::GridSpectra(const double* theta, bool derivatives) const {
  const Vehicle v = VehicleAt(theta);
  std::string error;
  if (!v.IsValid(&error)) return false;
  const int m = layout_.size();
  Eigen::VectorXd input(inputs_), noise(m);
  for (int t = 0; t < inputs_; ++t) input(t) = std::exp(theta[first_nuisance() + t]);
  for (int j = 0; j < m; ++j) noise(j) = std::exp(theta[first_noise() + j]);
  const double delay = free_delay_ ? std::exp(theta[delay_index()]) : 0;
  const double spread = delay_spread_ ? theta[spread_index()] : 0;
  if (!input.allFinite() || !noise.allFinite() || !std::isfinite(delay) ||
      !(spread >= 0 && std::isfinite(spread)))
    return false;
  const Eigen::VectorXd shape = Eigen::Map<const Eigen::VectorXd>(theta + first_shape(), shapes_);
  const internal::VehicleSpectrum spectrum = internal::MakeVehicleSpectrum(
      v, layout_, road_, input, noise, input_model_, masses_, shape, delay, spread, tyres_);
  assert(spectrum.parameters == parameters_);
  // Half-bin points from J half-bins below the first bin to J above the last.
  const int half_width = static_cast<int>(measured_.kernel.size()) / 2;
  const int n =
      2 * static_cast<int>(measured_.frequencies.size() - 1) + 2 * half_width + 1;
  const double first =
      measured_.frequencies.front() - half_width * measured_.bin_width() / 2;
  grid_.resize(n);
  if (derivatives) {
    grid_derivatives_.resize(n);
    for (auto& d : grid_derivatives_) d.resize(parameters_);
  }
  internal::ParallelFor(n, [&](int k) {
    spectrum.model(first + k * measured_.bin_width() / 2, &grid_[k],
                   derivatives ? &grid_derivatives_[k] : nullptr);
  });
  if (aliasing_) AddAliases(spectrum, noise, first, derivatives);
  return true;
}

void SpectralResidual::AddAliases(const internal::VehicleSpectrum& spectrum,
                                  const Eigen::VectorXd& noise, double first,
                                  bool derivatives) const {
  const int n = static_cast<int>(grid_.size());
  const int nodes = (n - 1 + kAliasStride - 1) / kAliasStride + 1;
  const double step = measured_.bin_width() / 2;
  const double fs = measured_.sample_rate_hz;
  // The noise-free parameters: the vehicle values, the input levels and the forces'
  // shape, and the delay (the noise's derivatives are not read).
  const int signal_parameters = first_noise();
  const auto folds = [&](int a) {
    return a < signal_parameters || a == delay_index() || a == spread_index();
  };
  std::vector<Eigen::MatrixXcd> folded(nodes);
  std::vector<std::vector<Eigen::MatrixXcd>> folded_derivatives(
      derivatives ? nodes : 0, std::vector<Eigen::MatrixXcd>(parameters_));
  internal::ParallelFor(nodes, [&](int node) {
    const double f = first + std::min(node * kAliasStride, n - 1) * step;
    Eigen::MatrixXcd above;
    std::vector<Eigen::MatrixXcd> above_derivatives(derivatives ? parameters_ : 0);
    spectrum.model(f - fs, &folded[node],
                   derivatives ? &folded_derivatives[node] : nullptr);
    spectrum.model(f + fs, &above, derivatives ? &above_derivatives : nullptr);
    // The noise belongs to the record's own frequencies only (the noise derivatives
    // are not read).
    folded[node] += above;
    folded[node].diagonal() -= 2 * noise.cast<std::complex<double>>();
    for (int a = 0; a < (derivatives ? parameters_ : 0); ++a)
      if (folds(a)) folded_derivatives[node][a] += above_derivatives[a];
  });
  internal::ParallelFor(n, [&](int k) {
    const int node = std::min(k / kAliasStride, nodes - 2);
    const int left = node * kAliasStride;
    const int right = std::min(left + kAliasStride, n - 1);
    const double t = static_cast<double>(k - left) / (right - left);
    grid_[k] += (1 - t) * folded[node] + t * folded[node + 1];
    for (int a = 0; a < (derivatives ? parameters_ : 0); ++a) {
      if (!folds(a)) continue;
      grid_derivatives_[k][a] +=
          (1 - t) * folded_derivatives[node][a] + t * folded_derivatives[node + 1][a];
    }
  });
}

void SpectralResidual::ExpectedAt(int k, int parameter, Eigen::MatrixXcd* out) const {
  const auto& at = [&](size_t j) -> const Eigen::MatrixXcd& {
    return parameter < 0 ? grid_[2 * k + j] : grid_derivatives_[2 * k + j][parameter];
  };
  *out = measured_.kernel[0] * at(0);
  for (size_t j = 1; j < measured_.kernel.size(); ++j)
    *out += measured_.kernel[j] * at(j);
}

bool SpectralResidual::Reweight(const double* theta) {
  if (!GridSpectra(theta, false)) return false;
  Eigen::MatrixXcd expected;
  for (size_t k = 0; k < whitening_.size(); ++k) {
    ExpectedAt(static_cast<int>(k), -1, &expected);
    if (!internal::Whitening(expected, &whitening_[k])) return false;
    packed_whitening_[k] = internal::PackedWhitening(whitening_[k]);
  }
  return true;
}

bool SpectralResidual::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  const bool jacobian = jacobians != nullptr && jacobians[0] != nullptr;
  if (!GridSpectra(parameters[0], jacobian)) return false;
  const int m = layout_.size();
  const int per_frequency = m * m;
  const double scale =
      std::sqrt(static_cast<double>(measured_.samples) / measured_.segment);
  internal::ParallelFor(static_cast<int>(whitening_.size()), [&](int k) {
    const Eigen::MatrixXcd& whiten = packed_whitening_[k];
    Eigen::MatrixXcd expected(m, m);
    ExpectedAt(k, -1, &expected);
    expected = measured_.matrices[k] - expected;
    const Eigen::VectorXcd whitened =
        whiten * Eigen::Map<const Eigen::VectorXcd>(expected.data(), per_frequency);
    internal::PackHermitianEntries(whitened.data(), m, scale,
                                   residuals + k * per_frequency, 1);
    if (!jacobian) return;
    // The derivatives' vec()s as the columns of one m² x parameters matrix, whitened
    // by one product.
    Eigen::MatrixXcd derivatives(per_frequency, parameters_);
    for (int a = 0; a < parameters_; ++a) {
      ExpectedAt(k, a, &expected);
      derivatives.col(a) =
          Eigen::Map<const Eigen::VectorXcd>(expected.data(), per_frequency);
    }
    const Eigen::MatrixXcd all = whiten * derivatives;
    double* rows = jacobians[0] + k * per_frequency * parameters_;
    for (int a = 0; a < parameters_; ++a) {
      internal::PackHermitianEntries(all.col(a).data(), m, -scale, rows + a, parameters_);
    }
  });
  return true;
}

bool SpectralResidual::InformationAt(const double* theta, Information* out) const {
  if (!GridSpectra(theta, true)) return false;
  const int m = layout_.size();
  const int bins = static_cast<int>(whitening_.size());
  // Column a of whitened[k] is vec(A_a(k)), A_a(k) = L⁻¹ ∂S̄(f_k)/∂theta_a L⁻ᴴ, the
  // Jacobian's matrices.
  std::vector<Eigen::MatrixXcd> whitened(bins, Eigen::MatrixXcd(m * m, parameters_));
  internal::ParallelFor(bins, [&](int k) {
    Eigen::MatrixXcd derivative(m, m);
    for (int a = 0; a < parameters_; ++a) {
      ExpectedAt(k, a, &derivative);
      Eigen::Map<Eigen::MatrixXcd>(whitened[k].col(a).data(), m, m).noalias() =
          whitening_[k] * derivative * whitening_[k].adjoint();
    }
  });
  // Per bin k and segment lag: Σ_j tr(A_a(k) G A_b(k + j) Gᴴ), G = L⁻¹(f_k) C
  // L⁻ᴴ(f_k+j) the whitened covariance of the transforms (eq. 11.9), and |tr G|² of
  // j = 0, the expected ||R_k||² (eq. 11.7).
  std::vector<std::array<Eigen::MatrixXd, 2>> sums(bins);
  std::vector<std::array<double, 2>> traces(bins);
  const double hop_phase = -2 * kPi * (measured_.segment / 2) / measured_.segment;
  internal::ParallelFor(bins, [&](int k) {
    const long bin = std::lround(measured_.frequencies[k] / measured_.bin_width());
    Eigen::MatrixXcd c(m, m), g(m, m), kron(m * m, m * m);
    for (int lag : {0, 1}) {
      Eigen::MatrixXd& sum = sums[k][lag];
      sum.setZero(parameters_, parameters_);
      for (int j = -kCrossKernelBins; j <= kCrossKernelBins; ++j) {
        if (k + j < 0 || k + j >= bins) continue;
        const std::vector<std::complex<double>>& kernel =
            cross_kernels_[lag][j + kCrossKernelBins];
        // The kernel's first weight at f_k + (2 min(0, j) - half_width) Δ / 2.
        const int first = 2 * k + 2 * std::min(0, j);
        assert(kernel.size() == 2 * std::abs(j) + measured_.kernel.size());
        c.setZero();
        for (size_t i = 0; i < kernel.size(); ++i) c += kernel[i] * grid_[first + i];
        c *= std::polar(1.0, hop_phase * bin * lag);
        g = whitening_[k] * c * whitening_[k + j].adjoint();
        if (j == 0) traces[k][lag] = std::norm(g.trace());
        // tr(A_a G A_b Gᴴ) = vec(A_a)ᵀ (G ⊗ Ḡ) vec(A_bᵀ), and A_bᵀ = conj(A_b) since
        // the derivatives of a Hermitian spectrum are Hermitian: all (a, b) in two
        // products.
        for (int r = 0; r < m; ++r) {
          for (int s = 0; s < m; ++s)
            kron.block(r * m, s * m, m, m) = g(r, s) * g.conjugate();
        }
        sum += (whitened[k].transpose() * (kron * whitened[k + j].conjugate())).real();
      }
    }
  });
  // Cov(g) = (w / K)² [K S0 + (K - 1)(S1 + S1ᵀ)], w = samples / segment (eq. 11.9).
  Eigen::MatrixXd same = Eigen::MatrixXd::Zero(parameters_, parameters_);
  Eigen::MatrixXd next = same;
  Eigen::MatrixXd& information = out->information;
  information.setZero(parameters_, parameters_);
  const double w = static_cast<double>(measured_.samples) / measured_.segment;
  const double segments = measured_.segments;
  out->expected_chi2_by_bin.resize(bins);
  for (int k = 0; k < bins; ++k) {
    same += sums[k][0];
    next += sums[k][1];
    out->expected_chi2_by_bin(k) =
        w / (segments * segments) *
        (segments * traces[k][0] + 2 * (segments - 1) * traces[k][1]);
    // Σ_ij A_a(k)_ij conj(A_b(k)_ij), all (a, b) at once.
    information += w * (whitened[k].adjoint() * whitened[k]).real();
  }
  out->expected_chi2 = out->expected_chi2_by_bin.sum();
  out->score_covariance = (w / segments) * (w / segments) *
                          (segments * same + (segments - 1) * (next + next.transpose()));
  return true;
}

bool SpectralResidual::BinFitAt(const double* theta, Eigen::VectorXd* chi2,
                                Eigen::MatrixXd* model_power) const {
  std::vector<double> residuals(num_residuals());
  const double* parameters[] = {theta};
  if (!Evaluate(parameters, residuals.data(), nullptr)) return false;
  const int m = layout_.size();
  const int bins = static_cast<int>(whitening_.size());
  chi2->resize(bins);
  model_power->resize(bins, m);
  Eigen::MatrixXcd expected;
  for (int k = 0; k < bins; ++k) {
    (*chi2)(k) = Eigen::Map<const Eigen::VectorXd>(residuals.data() + k * m * m, m * m)
                     .squaredNorm();
    ExpectedAt(k, -1, &expected);
    model_power->row(k) = expected.diagonal().real().transpose();
  }
  return true;
}

std::vector<double> SpectralResidual::NominalStart() const {
  const int m = layout_.size();
  const int forces = input_model_.suspension_forces ? kNumCorners : 0;
  const int road = inputs_ - forces;
  // The model's power in the band with the inputs [from, to) at unit density, the others
  // and the noise off.
  const auto power = [&](int from, int to) {
    std::vector<double> theta(parameters_, -700.0);
    for (int k = 0; k < first_nuisance(); ++k) theta[k] = 0;
    for (int t = from; t < to; ++t) theta[first_nuisance() + t] = 0;
    for (int j = 0; j < shapes_; ++j) theta[first_shape() + j] = 0;
    if (free_delay_) theta[delay_index()] = std::log(InputDelay(road_, nominal_.wheelbase()));
    if (delay_spread_) theta[spread_index()] = 0;
    const bool valid = GridSpectra(theta.data(), false);
    assert(valid);
    (void)valid;
    double sum = 0;
    Eigen::MatrixXcd expected;
    for (size_t k = 0; k < measured_.matrices.size(); ++k) {
      ExpectedAt(static_cast<int>(k), -1, &expected);
      sum += expected.trace().real();
    }
    return sum;
  };
  double measured = 0;
  Eigen::VectorXd floor = Eigen::VectorXd::Constant(m, INFINITY);
  for (const Eigen::MatrixXcd& s : measured_.matrices) {
    measured += s.trace().real();
    floor = floor.cwiseMin(s.diagonal().real());
  }
  std::vector<double> theta(parameters_, 0.0);  // a flat force shape
  // The road's inputs make the record's power; the suspension forces start at a
  // thousandth of it.
  const double road_level = std::log(measured / power(0, road));
  for (int t = 0; t < road; ++t) theta[first_nuisance() + t] = road_level;
  if (forces > 0) {
    const double force_level = std::log(1e-3 * measured / power(road, inputs_));
    for (int t = road; t < inputs_; ++t) theta[first_nuisance() + t] = force_level;
  }
  // The noise starts at a third of each channel's lowest density in the band.
  for (int j = 0; j < m; ++j) theta[first_noise() + j] = std::log(floor(j) / 3);
  if (free_delay_) theta[delay_index()] = std::log(InputDelay(road_, nominal_.wheelbase()));
  if (delay_spread_) theta[spread_index()] = 0;
  return theta;
}

}  // namespace suspcal::internal
