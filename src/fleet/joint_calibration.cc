#include "suspcal/fleet/joint_calibration.h"

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <thread>

#include "calibration/internal/calibration_setup.h"
#include "calibration/internal/estimates.h"
#include "calibration/internal/modal_residual.h"
#include "fleet/internal/random_effect_residual.h"
#include "internal/json_io.h"
#include "internal/parallel.h"
#include "internal/statistics.h"
#include "suspcal/error.h"
#include "suspcal/health/health.h"

namespace suspcal {
namespace {

using internal::ModalResidual;
using internal::ModeTarget;

constexpr double kInf = std::numeric_limits<double>::infinity();

// One vehicle of the joint problem.
struct JointVehicle {
  std::vector<IdentifiedMode> modes;
  std::vector<std::string> labels;  // the separate fit's, "" for a mode it did not use
  std::vector<ModeTarget> targets;
  // Its data: the modal residuals of its modes, or for a spectral calibration the
  // Gaussian summary of its likelihood (eq. 8.11).
  std::unique_ptr<ceres::CostFunction> owned;  // until the Ceres problem takes it
  ceres::CostFunction* residual = nullptr;
  bool spectral = false;
  double covariance_scale = 1;   // of the separate fit; weights modal data by 1/it
  std::vector<double> theta;     // ln(value / nominal)
  std::vector<bool> determined;  // by the separate fit
  std::vector<bool> tied;
  Eigen::MatrixXd posterior;  // covariance of theta given the fleet (eq. 8.10)
};

using internal::Median;

// A spectral calibration with the correlation of its corner values: the joint fit takes
// its likelihood as the Gaussian about its estimates (eq. 8.11).
bool IsSpectral(const CalibrationRecord& r) {
  return r.method == "spectral" && r.correlation.rows() == 2 * kNumCorners;
}

// Evaluates a vehicle's data term at theta (jacobian row-major, may be null).
bool EvaluateData(const ceres::CostFunction& data, const double* theta, double* residuals,
                  double* jacobian) {
  const double* parameters[] = {theta};
  double* jacobians[] = {jacobian};
  return data.Evaluate(parameters, residuals, jacobian ? jacobians : nullptr);
}

// The Gaussian summary of a spectral calibration's likelihood (eq. 8.11): ½ ||A (theta -
// theta_hat)||² with AᵀA = Σ⁺, Σ = D R D its covariance of ln values (sigmas D, the
// correlation R); a value it did not determine (infinite sigma) gets no weight.
std::unique_ptr<ceres::CostFunction> GaussianSummary(const CalibrationRecord& r,
                                                     const std::vector<double>& theta) {
  const int n = 2 * kNumCorners;
  Eigen::VectorXd log_std(n);
  for (int i = 0; i < kNumCorners; ++i) {
    log_std(i) = r.spring_stiffness_std[i] / r.spring_stiffness[i];
    log_std(kNumCorners + i) = r.damper_coefficient_std[i] / r.damper_coefficient[i];
  }
  std::vector<int> determined;
  for (int i = 0; i < n; ++i)
    if (std::isfinite(log_std(i)) && log_std(i) > 0) determined.push_back(i);
  const int d = static_cast<int>(determined.size());
  Eigen::MatrixXd sub(d, d);
  for (int i = 0; i < d; ++i) {
    for (int j = 0; j < d; ++j) {
      const int a = determined[i], b = determined[j];
      sub(i, j) = log_std(a) * log_std(b) * (a == b ? 1.0 : r.correlation(a, b));
    }
  }
  // A = Λ^-1/2 Uᵀ of the determined block's eigen-decomposition, zero elsewhere.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(sub);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  const double tolerance = 1e-12 * eigen.eigenvalues().cwiseAbs().maxCoeff();
  for (int k = 0; k < d; ++k) {
    const double lambda = eigen.eigenvalues()(k);
    if (!(lambda > tolerance)) continue;
    for (int i = 0; i < d; ++i)
      a(k, determined[i]) = eigen.eigenvectors()(i, k) / std::sqrt(lambda);
  }
  return std::make_unique<ceres::NormalPrior>(
      a, Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(theta.data(), n)));
}

void CheckInputs(const Vehicle& nominal, const std::vector<CalibrationRecord>& separate,
                 const CalibrationOptions& calibration,
                 const JointCalibrationOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("invalid joint fit options: " + error);
  if (!calibration.IsValid(&error))
    ThrowBadInput("invalid calibration options: " + error);
  if (calibration.free_tyre_stiffness || calibration.free_inertias) {
    ThrowBadInput(
        "the joint fit frees the corner springs and dampers only, not the tyres or "
        "inertias");
  }
  if (!nominal.IsValid(&error)) ThrowBadInput("invalid vehicle: " + error);
  constexpr int kMinVehicles = 3;
  if (static_cast<int>(separate.size()) < kMinVehicles) {
    ThrowBadInput(fmt::format("a joint fit needs at least {} calibrations, got {}",
                              kMinVehicles, separate.size()));
  }
  for (const CalibrationRecord& r : separate) {
    if (r.vehicle != nominal.name) {
      ThrowBadInput(fmt::format("{} is a calibration of {}, not of {}", r.source,
                                r.vehicle, nominal.name));
    }
    if (IsSpectral(r)) continue;
    if (r.layout.size() == 0 || r.modes.empty()) {
      ThrowBadInput(r.source +
                    ": has no sensors or identified modes; recalibrate it with this "
                    "version to fit it jointly");
    }
  }
}

JointVehicle MakeVehicle(const Vehicle& nominal, const CalibrationRecord& r,
                         const std::vector<FreeParameter>& free,
                         const CalibrationOptions& calibration) {
  JointVehicle v;
  for (const ModeFit& m : r.modes) {
    v.modes.push_back(m.identified);
    v.labels.push_back(m.used ? m.label : "");
  }
  const int n = static_cast<int>(free.size());
  v.covariance_scale = r.covariance_scale;
  const double lower = std::log(calibration.lower_factor);
  const double upper = std::log(calibration.upper_factor);
  for (Corner c : kAllCorners) {
    const int i = Index(c);
    v.theta.push_back(
        std::log(r.spring_stiffness[i] / nominal.corners[i].spring_stiffness));
    v.determined.push_back(std::isfinite(r.spring_stiffness_std[i]));
  }
  for (Corner c : kAllCorners) {
    const int i = Index(c);
    v.theta.push_back(
        std::log(r.damper_coefficient[i] / nominal.corners[i].damper_coefficient));
    v.determined.push_back(std::isfinite(r.damper_coefficient_std[i]));
  }
  for (double& t : v.theta) t = std::clamp(t, lower, upper);
  v.spectral = IsSpectral(r);
  if (v.spectral) {
    v.owned = GaussianSummary(r, v.theta);
  } else {
    v.targets = internal::TargetsOf(v.modes, v.labels, calibration);
    if (static_cast<int>(v.targets.size()) *
            ModalResidual::ResidualsPerTarget(r.layout.size()) <
        n) {
      ThrowBadInput(
          fmt::format("{}: its {} used modes give fewer residuals than its {} "
                      "unknowns",
                      r.source, v.targets.size(), n));
    }
    v.owned = std::make_unique<ModalResidual>(nominal, r.layout, free, v.targets);
  }
  v.residual = v.owned.get();
  v.tied.assign(n, true);
  return v;
}

// Initial fleet means and spreads from the separate estimates, and the outliers left
// untied (eq. 8.2): median and MAD of the determined estimates of each part.
void InitialFleet(const std::vector<std::string>& sources,
                  const std::vector<FreeParameter>& free,
                  const JointCalibrationOptions& options,
                  std::vector<JointVehicle>* vehicles, std::vector<double>* mu,
                  std::vector<double>* tau,
                  std::vector<JointCalibrationSummary::Untied>* untied) {
  const int n = static_cast<int>(free.size());
  constexpr double kMadToStd = 1.4826;
  constexpr double kDefaultSpread = 0.1;
  mu->assign(n, 0.0);
  tau->assign(n, kDefaultSpread);
  for (int j = 0; j < n; ++j) {
    std::vector<double> values;
    for (const JointVehicle& v : *vehicles) {
      if (v.determined[j]) values.push_back(v.theta[j]);
    }
    if (values.size() < 3) continue;
    const double median = Median(values);
    for (double& x : values) x = std::abs(x - median);
    const double spread = kMadToStd * Median(values);
    (*mu)[j] = median;
    if (!(spread > 0)) continue;
    (*tau)[j] = std::max(spread, options.min_spread);
    for (size_t k = 0; k < vehicles->size(); ++k) {
      JointVehicle& v = (*vehicles)[k];
      const double z = (v.theta[j] - median) / spread;
      if (v.determined[j] && std::abs(z) > options.outlier_z) {
        v.tied[j] = false;
        untied->push_back({sources[k], free[j].Name(), z});
      }
    }
  }
}

ceres::Solver::Options SolverOptions(const JointCalibrationOptions& options) {
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = options.linear_solver == JointLinearSolver::kSparseSchur
                              ? ceres::SPARSE_SCHUR
                              : ceres::SPARSE_NORMAL_CHOLESKY;
  so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  so.max_num_iterations = options.max_iterations;
  // The cost of a large fleet is large, and a change of the spreads moves it by little:
  // with Ceres' default relative tolerances (1e-6) a round would stop before moving the
  // vehicles, and the spreads would be updated from stale values.
  so.function_tolerance = 1e-10;
  // No projected line search at the bounds: it cost two thirds of the time (a
  // gradient evaluation of the whole fleet per trial step), for no better result.
  so.max_num_line_search_step_size_iterations = 0;
  so.parameter_tolerance = 1e-8;
  so.num_threads =
      options.num_threads > 0
          ? options.num_threads
          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  so.logging_type = ceres::SILENT;
  return so;
}

// The modal data are weighted by 1 / the separate fit's covariance scale, as in its
// sigmas; a spectral calibration's sigmas hold it already.
double DataScale(const JointVehicle& v) { return v.spectral ? 1.0 : v.covariance_scale; }

// The covariance of one vehicle's theta given the fleet (eq. 8.10): the inverse of its
// Gauss-Newton information, data (weighted by 1 / covariance scale) plus prior.
Eigen::MatrixXd Posterior(const JointVehicle& v, const std::vector<double>& tau) {
  const int n = static_cast<int>(v.theta.size());
  const int m = v.residual->num_residuals();
  std::vector<double> r(m);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jacobian(m, n);
  Eigen::MatrixXd information = Eigen::MatrixXd::Zero(n, n);
  if (EvaluateData(*v.residual, v.theta.data(), r.data(), jacobian.data())) {
    information = jacobian.transpose() * jacobian / DataScale(v);
  }
  for (int j = 0; j < n; ++j) {
    if (v.tied[j]) information(j, j) += 1 / (tau[j] * tau[j]);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(information);
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(n, n);
  const double tolerance = 1e-10 * eig.eigenvalues().cwiseAbs().maxCoeff();
  for (int k = 0; k < n; ++k) {
    const double lambda = eig.eigenvalues()(k);
    const Eigen::VectorXd u = eig.eigenvectors().col(k);
    if (lambda > tolerance) {
      covariance += u * u.transpose() / lambda;
    } else {
      // A direction neither the data nor the fleet determine: infinite variance there.
      for (int j = 0; j < n; ++j) {
        if (std::abs(u(j)) > 0.1) covariance(j, j) = kInf;
      }
    }
  }
  return covariance;
}

// The update of the spreads towards the maximum of the marginal likelihood (eq. 8.9):
// tau² = sum d² / gamma with d = theta - mu over the tied vehicles and gamma = sum
// (1 - P_jj / tau²) the number of them the data determine beyond the prior (MacKay
// 1992). Its fixed point is the EM one, tau² = mean(d² + P_jj), which it reaches in far
// fewer rounds when the data determine the parts poorly; with gamma below one vehicle
// it falls back to the EM step. Where the update overshoots (it reverses the previous
// round's direction, as it does for the well-determined parts), half the step is taken,
// which damps the alternation. Returns the largest change of a spread.
double UpdateSpreads(const std::vector<JointVehicle>& vehicles,
                     const std::vector<double>& mu, double min_spread,
                     std::vector<double>* tau, std::vector<double>* last_step) {
  double change = 0;
  for (size_t j = 0; j < tau->size(); ++j) {
    const double prior = (*tau)[j] * (*tau)[j];
    double squares = 0, posterior = 0;
    int count = 0;
    for (const JointVehicle& v : vehicles) {
      if (!v.tied[j]) continue;
      const double d = v.theta[j] - mu[j];
      squares += d * d;
      posterior += v.posterior(j, j);
      ++count;
    }
    if (count == 0) continue;
    const double gamma = count - posterior / prior;
    const double variance = gamma >= 1 ? squares / gamma : (squares + posterior) / count;
    double updated = std::max(min_spread, std::sqrt(variance));
    if ((updated - (*tau)[j]) * (*last_step)[j] < 0)
      updated = 0.5 * (updated + (*tau)[j]);
    (*last_step)[j] = updated - (*tau)[j];
    change = std::max(change, std::abs((*last_step)[j]));
    (*tau)[j] = updated;
  }
  return change;
}

CalibrationSummary VehicleSummary(const Vehicle& nominal, const CalibrationRecord& record,
                                  const JointVehicle& v,
                                  const std::vector<FreeParameter>& free,
                                  const CalibrationOptions& calibration) {
  const int n = static_cast<int>(free.size());
  CalibrationSummary s;
  s.fitted = ApplyParameters(nominal, free, v.theta.data());
  s.layout = record.layout;
  internal::EstimateRules rules;
  rules.log_bounds = [&calibration](const FreeParameter&) {
    return std::pair{std::log(calibration.lower_factor),
                     std::log(calibration.upper_factor)};
  };
  rules.max_determined_log_std = calibration.max_determined_log_std;
  internal::FillEstimates(nominal, free, v.theta.data(), v.posterior.topLeftCorner(n, n),
                          rules, &s);
  std::vector<double> r(v.residual->num_residuals());
  if (EvaluateData(*v.residual, v.theta.data(), r.data(), nullptr)) {
    for (double x : r) s.cost += 0.5 * x * x;
  }
  s.residuals = v.residual->num_residuals();
  s.covariance_scale = v.covariance_scale;
  s.method = v.spectral ? "joint spectral" : "joint modal";
  if (!v.spectral) {
    s.modes = internal::ModeFits(s.fitted, record.layout, v.modes, v.labels, v.targets);
  }
  return s;
}

}  // namespace

bool JointCalibrationOptions::IsValid(std::string* error) const {
  if (max_rounds >= 1 && spread_tolerance > 0 && min_spread > 0 && outlier_z > 0 &&
      max_iterations >= 1 && num_threads >= 0)
    return true;
  if (error != nullptr) {
    *error = fmt::format(
        "max_rounds and max_iterations must be >= 1, spread_tolerance, min_spread and "
        "outlier_z > 0, num_threads >= 0; got {}, {}, {:g}, {:g}, {:g}, {}",
        max_rounds, max_iterations, spread_tolerance, min_spread, outlier_z, num_threads);
  }
  return false;
}

JointCalibrationSummary CalibrateJointly(const Vehicle& nominal,
                                         const std::vector<CalibrationRecord>& separate,
                                         const CalibrationOptions& calibration,
                                         const JointCalibrationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CheckInputs(nominal, separate, calibration, options);
  const std::vector<FreeParameter> free = internal::FreeParametersOf(calibration);
  const int n = static_cast<int>(free.size());
  JointCalibrationSummary summary;
  summary.vehicle = nominal.name;

  ceres::Problem problem;  // owns the residuals and losses
  std::vector<JointVehicle> vehicles;
  for (const CalibrationRecord& r : separate) {
    vehicles.push_back(MakeVehicle(nominal, r, free, calibration));
    summary.sources.push_back(r.source);
    summary.recordings.push_back(r.recording);
  }
  std::vector<double> mu, tau;
  InitialFleet(summary.sources, free, options, &vehicles, &mu, &tau, &summary.untied);

  const double lower = std::log(calibration.lower_factor);
  const double upper = std::log(calibration.upper_factor);
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (JointVehicle& v : vehicles) {
    // Modal data with the separate fit's loss, weighted by 1 / its covariance scale.
    ceres::LossFunction* loss =
        v.spectral ? nullptr
                   : new ceres::ScaledLoss(internal::MakeLoss(calibration).release(),
                                           1 / DataScale(v), ceres::TAKE_OWNERSHIP);
    problem.AddResidualBlock(v.owned.release(), loss, v.theta.data());
    problem.AddResidualBlock(new internal::RandomEffectResidual(&tau, v.tied), nullptr,
                             v.theta.data(), mu.data());
    for (int j = 0; j < n; ++j) {
      problem.SetParameterLowerBound(v.theta.data(), j, lower);
      problem.SetParameterUpperBound(v.theta.data(), j, upper);
    }
    ordering->AddElementToGroup(v.theta.data(), 0);
  }
  ordering->AddElementToGroup(mu.data(), 1);
  summary.parameters = problem.NumParameters();
  summary.residuals = problem.NumResiduals();

  ceres::Solver::Options so = SolverOptions(options);
  if (options.linear_solver == JointLinearSolver::kSparseSchur)
    so.linear_solver_ordering = ordering;
  summary.linear_solver = ceres::LinearSolverTypeToString(so.linear_solver_type);
  std::vector<int> tied(n, 0);
  for (const JointVehicle& v : vehicles)
    for (int j = 0; j < n; ++j) tied[j] += v.tied[j];
  for (int j = 0; j < n; ++j) {
    // With every vehicle untied (impossible by the median rule, but cheap to guard) the
    // mean has no residual: hold it.
    if (tied[j] == 0) problem.SetParameterBlockConstant(mu.data());
  }

  std::vector<double> last_step(n, 0.0);
  for (int round = 0; round < options.max_rounds; ++round) {
    ceres::Solver::Summary solve;
    ceres::Solve(so, &problem, &solve);
    if (!solve.IsSolutionUsable()) {
      ThrowComputation("the joint fit failed: " + solve.message);
    }
    summary.iterations += static_cast<int>(solve.iterations.size()) - 1;
    summary.rounds = round + 1;
    internal::ParallelFor(static_cast<int>(vehicles.size()), [&](int k) {
      vehicles[k].posterior = Posterior(vehicles[k], tau);
    });
    if (UpdateSpreads(vehicles, mu, options.min_spread, &tau, &last_step) <
        options.spread_tolerance) {
      summary.converged = true;
      break;
    }
  }

  for (int j = 0; j < n; ++j) {
    FleetPartEstimate part;
    part.name = free[j].Name();
    part.nominal = free[j].Get(nominal);
    part.mean = part.nominal * std::exp(mu[j]);
    part.spread = tau[j];
    part.tied = tied[j];
    summary.fleet.push_back(part);
  }
  for (size_t k = 0; k < vehicles.size(); ++k) {
    summary.vehicles.push_back(
        VehicleSummary(nominal, separate[k], vehicles[k], free, calibration));
    CalibrationSummary& vehicle = summary.vehicles.back();
    vehicle.iterations = summary.iterations;
    vehicle.termination = "joint fleet fit";
    // The joint fit's own test: its spreads settled (docs/verdict.md §1).
    vehicle.adequacy.converged = summary.converged;
    if (!summary.converged) {
      vehicle.adequacy.findings.push_back(
          {"not_converged", fmt::format("the joint fit's spreads did not settle in {} rounds",
                                        summary.rounds)});
    }
  }
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

std::string JointCalibrationSummary::Report() const {
  std::string out = fmt::format(
      "Joint fit of {} vehicles of {}: {} unknowns, {} residuals, {} rounds{}, {} "
      "Levenberg-Marquardt iterations ({}), {:.1f} s\n",
      vehicles.size(), vehicle, parameters, residuals, rounds,
      converged ? "" : " (spreads not settled)", iterations, linear_solver, seconds);
  out += fmt::format("  {:<22} {:>12} {:>12} {:>9} {:>6}\n", "part", "nominal",
                     "fleet mean", "spread %", "tied");
  for (const FleetPartEstimate& p : fleet) {
    out += fmt::format("  {:<22} {:>12.6g} {:>12.6g} {:>9.2f} {:>6}\n", p.name, p.nominal,
                       p.mean, 100 * p.spread, p.tied);
  }
  constexpr size_t kListed = 10;  // joint.json lists them all
  for (size_t k = 0; k < untied.size() && k < kListed; ++k) {
    out += fmt::format("  untied (an outlier of the fleet, z = {:+.1f}): {} of {}\n",
                       untied[k].z, untied[k].part, untied[k].source);
  }
  if (untied.size() > kListed) {
    out += fmt::format("  and {} more untied parts (listed in joint.json)\n",
                       untied.size() - kListed);
  }
  return out;
}

}  // namespace suspcal
