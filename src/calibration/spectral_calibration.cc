#include "suspcal/calibration/spectral_calibration.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "calibration/internal/adequacy_tests.h"
#include "calibration/internal/estimates.h"
#include "calibration/internal/modal_residual.h"
#include "calibration/internal/spectral_residual.h"
#include "suspcal/error.h"

namespace suspcal {
namespace {

using internal::SpectralResidual;

constexpr int kCornerParameters = 2 * kNumCorners;
// Bounds of the masses when freed (eq. 11.8), factors of nominal.
constexpr double kMassLower = 0.5;
constexpr double kMassUpper = 2.0;
// A free delay stays within this of its start, in ln: the profile of road_delay.h
// found its minimum, and beyond half a period of the band's top frequency lie others.
constexpr double kDelayLogBound = 0.02;

// Whether the fit may add the suspension forces (eq. 12.7 of docs/verdict.md) on `road`.
bool MayAddForces(const SpectralCalibrationOptions& options, const RoadOptions& road) {
  return options.suspension_forces == MassFit::kFree ||
         (options.suspension_forces == MassFit::kFreeAtSpeed && road.speed_m_s > 0);
}

// Whether the fit may model the delay's spread (eq. 11.15) on `road`.
bool MaySpread(const SpectralCalibrationOptions& options, const RoadOptions& road) {
  return options.delay_spread && options.rear_inputs && road.speed_m_s > 0;
}

internal::SpectralModelOptions ModelOptions(const SpectralCalibrationOptions& options,
                                            const SensorLayout& layout,
                                            const RoadOptions& road, bool forces,
                                            bool spread) {
  internal::SpectralModelOptions model;
  model.rear_inputs = options.rear_inputs;
  model.masses = FitsMasses(options, road);
  model.tyres = options.free_tyres;
  model.aliasing = options.aliasing && !layout.HasWheelSensor();
  model.suspension_forces = forces;
  model.free_delay = options.free_delay;
  model.delay_spread = spread;
  // The forces' shape, free at the centres of the adequacy test's bands.
  for (const auto& [low, high] : internal::AdequacyBands(options.band_low_hz,
                                                          options.band_high_hz)) {
    model.force_shape_hz.push_back(std::sqrt(low * high));
  }
  return model;
}

void CheckInputs(const Vehicle& nominal, const SensorLayout& layout,
                 const CrossSpectrum& spectrum, const RoadOptions& road,
                 const SpectralCalibrationOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    ThrowBadInput("invalid spectral calibration options: " + error);
  }
  if (!nominal.IsValid(&error)) ThrowBadInput("invalid vehicle: " + error);
  if (!layout.IsValid(&error)) ThrowBadInput("invalid sensor layout: " + error);
  if (!road.IsValid(&error)) ThrowBadInput("invalid road: " + error);
  if (road.type == RoadType::kBump) {
    ThrowBadInput("the spectral calibration needs a random road, not a bump");
  }
  if (spectrum.frequencies.empty()) {
    ThrowBadInput(fmt::format("the band {}:{} Hz holds no frequency bin of {} s segments",
                              options.band_low_hz, options.band_high_hz,
                              options.segment_s));
  }
  if (spectrum.matrices[0].rows() != layout.size()) {
    ThrowBadInput(fmt::format("the spectrum has {} channels, the layout {} sensors",
                              spectrum.matrices[0].rows(), layout.size()));
  }
  if (spectrum.segments < 2) {
    ThrowBadInput(fmt::format(
        "the record has {} samples; the spectral calibration needs at least {} (two "
        "half-overlapping segments of {} s)",
        spectrum.samples, spectrum.segment + spectrum.segment / 2,
        options.segment_s));
  }
}

// ln(lower), ln(upper) of a vehicle value: the options' factors for the springs and
// dampers, 0.5-2 for the masses (eq. 11.8) and the tyres.
std::pair<double, double> LogBounds(const FreeParameter& p,
                                    const SpectralCalibrationOptions& options) {
  const bool mass =
      p.kind == ParameterKind::kSprungMass || p.kind == ParameterKind::kPitchInertia ||
      p.kind == ParameterKind::kRollInertia || p.kind == ParameterKind::kUnsprungMass ||
      p.kind == ParameterKind::kTyreStiffness;
  return mass ? std::pair(std::log(kMassLower), std::log(kMassUpper))
              : std::pair(std::log(options.lower_factor), std::log(options.upper_factor));
}

// The start: the record's input and noise levels, and the vehicle values of `start`
// within their bounds.
std::vector<double> StartOf(const SpectralResidual& residual, const Vehicle& nominal,
                            const Vehicle& start,
                            const SpectralCalibrationOptions& options) {
  std::vector<double> theta = residual.NominalStart();
  const std::vector<FreeParameter>& free = residual.vehicle_parameters();
  for (size_t k = 0; k < free.size(); ++k) {
    const auto [lower, upper] = LogBounds(free[k], options);
    theta[k] =
        std::clamp(std::log(free[k].Get(start) / free[k].Get(nominal)), lower, upper);
  }
  return theta;
}

// The covariance of theta (eq. 11.6): the sandwich H⁺ V H⁺ of Whittle's information H
// and the score's covariance V (eq. 11.9), or H⁺ alone. By a pseudo-inverse: a channel's
// noise far below the signal in the band is not determined (it drifts to its bound),
// and must not spoil the rest.
Eigen::MatrixXd Covariance(const SpectralResidual::Information& at,
                           const SpectralCalibrationOptions& options) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(at.information);
  const Eigen::VectorXd& values = eigen.eigenvalues();
  // Eigenvalues below 1e-14 of the largest are left out, as ceres::Covariance would.
  constexpr double kRankTolerance = 1e-14;
  const Eigen::Index n = values.size();
  Eigen::MatrixXd inverse = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    if (!(values(k) > kRankTolerance * values(n - 1))) continue;
    inverse +=
        eigen.eigenvectors().col(k) * eigen.eigenvectors().col(k).transpose() / values(k);
  }
  const Eigen::MatrixXd covariance =
      options.covariance == SpectralCovariance::kSandwich
          ? Eigen::MatrixXd(inverse * at.score_covariance * inverse)
          : inverse;
  if (!covariance.allFinite()) {
    ThrowComputation("the spectral fit's covariance could not be computed");
  }
  return covariance;
}

struct Minimum {
  std::vector<double> theta;
  double cost = 0;
  int iterations = 0;
  int reweightings = 0;
  bool converged = false;  // the reweightings settled (within the tolerance)
  std::string termination;
};

// Reweighted least squares from `theta` (eq. 11.4): each round whitens by the model
// spectrum at the current estimate and solves; a fixed point is Whittle's estimate.
Minimum FitFrom(SpectralResidual* residual, std::vector<double> theta,
                const SpectralCalibrationOptions& options) {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  problem.AddResidualBlock(residual, nullptr, theta.data());
  const std::vector<FreeParameter>& free = residual->vehicle_parameters();
  for (size_t k = 0; k < free.size(); ++k) {
    const auto [lower, upper] = LogBounds(free[k], options);
    problem.SetParameterLowerBound(theta.data(), k, lower);
    problem.SetParameterUpperBound(theta.data(), k, upper);
  }
  // The input levels and noise densities within e^-20 .. e^10 of their start, so that no
  // trial step leaves floating point. The suspension forces start at 1e-3 of the
  // record's power: below e^-8 of that they are nothing, and a linear car's would
  // otherwise take reweightings to drift down to e^-20.
  // Their shape stays within e^±6.
  for (size_t k = residual->first_nuisance(); k < theta.size(); ++k) {
    const int at = static_cast<int>(k);
    const bool force = at >= residual->first_force() &&
                       at < residual->first_force() + residual->forces();
    const bool shape = at >= residual->first_shape() &&
                       at < residual->first_shape() + residual->shapes();
    const bool delay = at == residual->delay_index();
    if (at == residual->spread_index()) continue;
    problem.SetParameterLowerBound(
        theta.data(), k, theta[k] - (delay ? kDelayLogBound : force ? 8 : shape ? 6 : 20));
    problem.SetParameterUpperBound(
        theta.data(), k, theta[k] + (delay ? kDelayLogBound : force ? 12 : shape ? 6 : 10));
  }
  // The spread's variance, ms², from none to a tenth of the delay.
  if (const int s = residual->spread_index(); s >= 0) {
    problem.SetParameterLowerBound(theta.data(), s, 0);
    problem.SetParameterUpperBound(theta.data(), s,
                                   std::pow(100 * residual->road_delay(), 2));
  }
  ceres::Solver::Options so;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.logging_type = ceres::SILENT;
  Minimum out;
  ceres::Solver::Summary solved;
  for (int round = 0; round < options.max_reweightings; ++round) {
    const std::vector<double> before = theta;
    if (!residual->Reweight(theta.data())) {
      ThrowComputation("the spectral fit reached a model spectrum that is not positive");
    }
    ceres::Solve(so, &problem, &solved);
    if (!solved.IsSolutionUsable()) {
      ThrowComputation("the spectral fit did not converge: " + solved.message);
    }
    out.iterations += static_cast<int>(solved.iterations.size());
    out.reweightings = round + 1;
    // Settled when no value moves, but the suspension forces' levels and shape: on a
    // car that is the model they are nothing, and wander without changing the weights.
    double moved = 0;
    for (size_t k = 0; k < theta.size(); ++k) {
      const int at = static_cast<int>(k);
      if (at >= residual->first_force() && at < residual->first_shape() + residual->shapes())
        continue;
      moved = std::max(moved, std::abs(theta[k] - before[k]));
    }
    if (moved < options.tolerance) {
      out.converged = true;
      break;
    }
  }
  out.cost = solved.final_cost;
  out.termination = std::string(ceres::TerminationTypeToString(solved.termination_type)) +
                    ": " + solved.message;
  out.theta = theta;
  return out;
}

// The values of `free` in `v`, in order.
std::vector<double> ValuesOf(const std::vector<FreeParameter>& free, const Vehicle& v) {
  std::vector<double> values;
  for (const FreeParameter& p : free) values.push_back(p.Get(v));
  return values;
}

// The estimates of the vehicle values `free` (the head of theta) and their correlation.
void FillEstimates(const Vehicle& nominal, const Minimum& minimum,
                   const Eigen::MatrixXd& theta_covariance,
                   const std::vector<FreeParameter>& free,
                   const SpectralCalibrationOptions& options,
                   CalibrationSummary* summary) {
  const int n = static_cast<int>(free.size());
  internal::EstimateRules rules;
  rules.log_bounds = [&options](const FreeParameter& p) { return LogBounds(p, options); };
  rules.max_determined_log_std = options.max_determined_log_std;
  internal::FillEstimates(
      nominal, free, minimum.theta.data(),
      summary->covariance_scale * theta_covariance.topLeftCorner(n, n), rules, summary);
}

// The summary of `minimum`, with its covariance (eq. 11.6) and its adequacy tests
// (docs/verdict.md), all at its own weights.
CalibrationSummary SummaryOf(const Vehicle& nominal, const SensorLayout& layout,
                             SpectralResidual* residual, const CrossSpectrum& spectrum,
                             const Minimum& minimum,
                             const SpectralCalibrationOptions& options) {
  SpectralResidual::Information information;
  internal::SpectralBinFit bins;
  if (!residual->Reweight(minimum.theta.data()) ||
      !residual->InformationAt(minimum.theta.data(), &information) ||
      !residual->BinFitAt(minimum.theta.data(), &bins.chi2, &bins.model_power)) {
    ThrowComputation("the spectral fit's covariance could not be computed");
  }
  bins.expected_chi2 = information.expected_chi2_by_bin;
  CalibrationSummary summary;
  summary.method = "spectral";
  summary.adequacy = internal::SpectralAdequacy(spectrum, bins, layout,
                                                options.band_low_hz, options.band_high_hz,
                                                options.adequacy);
  summary.adequacy.converged = minimum.converged;
  summary.covariance_scale = std::max(1.0, summary.adequacy.mismatch);
  summary.reweightings = minimum.reweightings;
  summary.record_duration_s = spectrum.samples / spectrum.sample_rate_hz;
  summary.spectrum_segments = spectrum.segments;
  summary.fitted = residual->VehicleAt(minimum.theta.data());
  summary.layout = layout;
  summary.cost = minimum.cost;
  summary.residuals = residual->num_residuals();
  summary.iterations = minimum.iterations;
  summary.termination = minimum.termination;
  const Eigen::MatrixXd covariance = Covariance(information, options);
  FillEstimates(nominal, minimum, covariance, residual->vehicle_parameters(), options,
                &summary);
  if (const int d = residual->delay_index(); d >= 0) {
    ParameterEstimate delay;
    delay.name = "road_delay";
    delay.nominal = residual->road_delay();
    delay.value = std::exp(minimum.theta[d]);
    delay.log_std = std::sqrt(summary.covariance_scale * covariance(d, d));
    delay.std_dev = delay.value * delay.log_std;
    delay.at_bound = std::abs(std::abs(minimum.theta[d] - std::log(delay.nominal)) - kDelayLogBound) <
                     internal::kAtBound;
    delay.determined = !delay.at_bound && delay.log_std <= options.max_determined_log_std;
    summary.road_delay = delay;
  }
  if (const int d = residual->spread_index(); d >= 0) {
    // sigma = sqrt(variance) 1e-3 s, its sigma by the first order (none at zero).
    ParameterEstimate spread;
    spread.name = "road_delay_spread";
    const double variance = minimum.theta[d];
    spread.value = 1e-3 * std::sqrt(variance);
    const double variance_std = std::sqrt(summary.covariance_scale * covariance(d, d));
    spread.at_bound = variance < internal::kAtBound;
    spread.at_lower_bound = spread.at_bound;
    spread.std_dev = spread.at_bound ? 0 : 1e-3 * variance_std / (2 * std::sqrt(variance));
    spread.log_std = spread.at_bound ? 0 : variance_std / (2 * variance);
    spread.determined = !spread.at_bound && spread.log_std <= options.max_determined_log_std;
    summary.road_delay_spread = spread;
  }
  internal::AddValueFindings(&summary);
  return summary;
}

}  // namespace

bool FitsMasses(const SpectralCalibrationOptions& options, const RoadOptions& road) {
  return options.masses == MassFit::kFree ||
         (options.masses == MassFit::kFreeAtSpeed && road.speed_m_s > 0);
}

bool SpectralCalibrationOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (!(segment_s > 0 && std::isfinite(segment_s))) {
    return fail(fmt::format("segment duration must be > 0 s, got {}", segment_s));
  }
  if (!(band_low_hz > 0 && band_low_hz < band_high_hz && std::isfinite(band_high_hz))) {
    return fail(fmt::format("band must satisfy 0 < low < high, got {}:{} Hz", band_low_hz,
                            band_high_hz));
  }
  if (!(lower_factor > 0 && lower_factor < 1 && upper_factor > 1 &&
        std::isfinite(upper_factor))) {
    return fail(fmt::format("bounds must satisfy 0 < lower < 1 < upper, got {} and {}",
                            lower_factor, upper_factor));
  }
  if (max_reweightings < 1 || max_iterations < 1) {
    return fail(fmt::format("reweightings and iterations must be >= 1, got {} and {}",
                            max_reweightings, max_iterations));
  }
  if (!(tolerance > 0))
    return fail(fmt::format("tolerance must be > 0, got {}", tolerance));
  if (!(max_determined_log_std > 0)) {
    return fail(fmt::format("max determined log std must be > 0, got {}",
                            max_determined_log_std));
  }
  if (!(ambiguity_chi2 >= 0)) {
    return fail(fmt::format("ambiguity chi2 must be >= 0, got {}", ambiguity_chi2));
  }
  return adequacy.IsValid(error);
}

CrossSpectrumEstimator SpectrumEstimatorFor(int channels, double sample_rate_hz,
                                            const SpectralCalibrationOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    ThrowBadInput("invalid spectral calibration options: " + error);
  }
  if (!(sample_rate_hz > 0 && options.band_high_hz <= sample_rate_hz / 2)) {
    ThrowBadInput(fmt::format("band {}:{} Hz reaches beyond the Nyquist frequency {} Hz",
                              options.band_low_hz, options.band_high_hz,
                              sample_rate_hz / 2));
  }
  const double samples = options.segment_s * sample_rate_hz;
  if (!(samples >= 8 && samples <= 1 << 24)) {
    ThrowBadInput(fmt::format("a segment of {} s at {} Hz has {} samples (8 .. 2^24)",
                              options.segment_s, sample_rate_hz, samples));
  }
  return CrossSpectrumEstimator(channels, sample_rate_hz,
                                FastSegment(options.segment_s, sample_rate_hz),
                                options.band_low_hz, options.band_high_hz);
}

CrossSpectrum RecordSpectrum(const Eigen::Ref<const Eigen::MatrixXd>& data,
                             double sample_rate_hz,
                             const SpectralCalibrationOptions& options,
                             const std::vector<SampleRange>& excluded) {
  CrossSpectrumEstimator estimator =
      SpectrumEstimatorFor(static_cast<int>(data.rows()), sample_rate_hz, options);
  estimator.Exclude(excluded);
  estimator.Consume(data);
  return estimator.Result();
}

namespace {

// The spectral fit from each of `starts`, with or without the suspension forces: the
// lowest minimum's summary, and another within options.ambiguity_chi2 as an ambiguity.
CalibrationSummary FitFromStarts(const Vehicle& nominal, const SensorLayout& layout,
                                 const CrossSpectrum& spectrum, const RoadOptions& road,
                                 const std::vector<Vehicle>& starts,
                                 const SpectralCalibrationOptions& options, bool forces,
                                 bool spread) {
  SpectralResidual residual(nominal, layout, road, spectrum,
                            ModelOptions(options, layout, road, forces, spread));
  const std::vector<FreeParameter>& free = residual.vehicle_parameters();
  std::vector<Minimum> minima;
  for (const Vehicle& start : starts) {
    minima.push_back(
        FitFrom(&residual, StartOf(residual, nominal, start, options), options));
  }
  std::sort(minima.begin(), minima.end(),
            [](const Minimum& a, const Minimum& b) { return a.cost < b.cost; });
  CalibrationSummary summary =
      SummaryOf(nominal, layout, &residual, spectrum, minima[0], options);
  summary.suspension_forces = forces;
  constexpr double kSameMinimum = 0.05;  // in every ln(value)
  for (size_t k = 1; k < minima.size(); ++k) {
    double distance = 0;
    for (int i = 0; i < kCornerParameters; ++i) {
      distance = std::max(distance, std::abs(minima[k].theta[i] - minima[0].theta[i]));
    }
    if (distance < kSameMinimum ||
        2 * (minima[k].cost - minima[0].cost) >= options.ambiguity_chi2) {
      continue;
    }
    summary.ambiguities.push_back(
        {minima[k].cost, ValuesOf(free, residual.VehicleAt(minima[k].theta.data()))});
  }
  return summary;
}

// The linear model's fit; when the record fails its adequacy test at speed and the
// options allow, the fit again from its solution with the delay's spread (eq. 11.15: a
// speed not quite steady), and then from the better one's with the suspension forces
// beside the spread (eq. 12.7: a car that is not the model leaves what its nonlinear
// forces add beside their linear part). Of the fits made, the one of the lowest
// chi² + 2 x its extra parameters (Akaike's criterion): the forces also take part of a
// linear car's damping, and fitted together with the spread from a spread of none they
// can stop far from the record.
CalibrationSummary FitSpectrum(const Vehicle& nominal, const SensorLayout& layout,
                               const CrossSpectrum& spectrum, const RoadOptions& road,
                               const std::vector<Vehicle>& starts,
                               const SpectralCalibrationOptions& options) {
  CalibrationSummary best =
      FitFromStarts(nominal, layout, spectrum, road, starts, options, false, false);
  if (best.adequacy.adequate()) return best;
  double best_criterion = 2 * best.cost;
  const auto keep_better = [&](CalibrationSummary fit, int extra_parameters) {
    const double criterion = 2 * fit.cost + 2 * extra_parameters;
    if (criterion >= best_criterion) return;
    best_criterion = criterion;
    best = std::move(fit);
  };
  const bool spread = MaySpread(options, road);
  if (spread) {
    keep_better(
        FitFromStarts(nominal, layout, spectrum, road, {best.fitted}, options, false, true),
        1);
  }
  if (MayAddForces(options, road)) {
    const int shapes =
        static_cast<int>(
            ModelOptions(options, layout, road, true, spread).force_shape_hz.size()) -
        1;
    keep_better(FitFromStarts(nominal, layout, spectrum, road, {best.fitted}, options, true,
                              spread),
                kNumCorners + shapes + (spread ? 1 : 0));
  }
  return best;
}

}  // namespace

CalibrationSummary CalibrateFromSpectrum(const Vehicle& nominal,
                                         const SensorLayout& layout,
                                         const CrossSpectrum& spectrum,
                                         const RoadOptions& road, const Vehicle& start,
                                         const SpectralCalibrationOptions& options) {
  CheckInputs(nominal, layout, spectrum, road, options);
  return FitSpectrum(nominal, layout, spectrum, road, {start}, options);
}

CalibrationSummary RefineBySpectrum(const CalibrationSummary& modal,
                                    const Vehicle& nominal, const CrossSpectrum& spectrum,
                                    const RoadOptions& road,
                                    const SpectralCalibrationOptions& options) {
  CheckInputs(nominal, modal.layout, spectrum, road, options);
  if (modal.parameters.size() != kCornerParameters) {
    ThrowBadInput(
        "the spectral refinement fits the springs and dampers only; a modal fit that "
        "also frees tyres or inertias cannot be refined");
  }
  // The modal fit's values are the springs and dampers FL..RR.
  std::vector<FreeParameter> free;
  for (ParameterKind kind : {ParameterKind::kSpringStiffness, ParameterKind::kDamperCoefficient})
    for (Corner c : kAllCorners) free.push_back({kind, c});
  std::vector<Vehicle> starts = {modal.fitted};
  for (const Ambiguity& a : modal.ambiguities) {
    Vehicle v = modal.fitted;
    for (size_t k = 0; k < a.values.size(); ++k) free[k].Set(a.values[k], &v);
    starts.push_back(v);
  }
  CalibrationSummary summary =
      FitSpectrum(nominal, modal.layout, spectrum, road, starts, options);
  summary.global_starts = modal.global_starts;
  summary.modes = modal.modes;
  const std::vector<Mode> model = ComputeModes(summary.fitted, modal.layout);
  for (ModeFit& fit : summary.modes) {
    ModeLabel label;
    if (!ParseModeLabel(fit.label, &label)) continue;
    fit.model_frequency_hz = model[static_cast<int>(label)].frequency_hz;
    fit.model_damping_ratio = model[static_cast<int>(label)].damping_ratio;
  }
  return summary;
}

CalibrationSummary CalibrateModalThenSpectral(
    const Vehicle& nominal, const SensorLayout& layout,
    const std::vector<IdentifiedMode>& modes, const CrossSpectrum& spectrum,
    const RoadOptions& road, const CalibrationOptions& modal_options,
    const SpectralCalibrationOptions& options, std::string* note) {
  CalibrationSummary modal;
  try {
    modal = Calibrate(nominal, layout, modes, modal_options);
  } catch (const Error& e) {
    if (e.kind() != ErrorKind::kComputation) throw;
    const std::string why = fmt::format(
        "The modal fit could not be made ({}); the spectral fit starts from the nominal "
        "values.",
        e.what());
    try {
      CalibrationSummary summary =
          CalibrateFromSpectrum(nominal, layout, spectrum, road, nominal, options);
      if (note) *note = why;
      return summary;
    } catch (const Error& spectral) {
      if (spectral.kind() != ErrorKind::kComputation) throw;
      ThrowComputation(why + " " + spectral.what());
    }
  }
  return RefineBySpectrum(modal, nominal, spectrum, road, options);
}

}  // namespace suspcal
