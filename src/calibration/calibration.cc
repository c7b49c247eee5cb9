#include "suspcal/calibration/calibration.h"

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <nlopt.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "calibration/internal/adequacy_tests.h"
#include "calibration/internal/calibration_setup.h"
#include "calibration/internal/estimates.h"
#include "calibration/internal/modal_residual.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/mode_pairing.h"

namespace suspcal {
namespace {

using internal::FreeParametersOf;
using internal::MakeLoss;
using internal::ModeFits;
using internal::TargetsOf;

using internal::ModalResidual;
using internal::ModeTarget;

// Labels of `modes` by one-to-one pairing with `vehicle`'s modes (eq. 7.1 of
// docs/identification.md), "" for a mode left unpaired.
std::vector<std::string> LabelsOf(const Vehicle& vehicle, const SensorLayout& layout,
                                  const std::vector<IdentifiedMode>& modes) {
  std::vector<ObservedMode> observed;
  for (const IdentifiedMode& m : modes) observed.push_back({m.frequency_hz, m.shape});
  return PairModes(vehicle, layout, observed);
}

bool HasBodyMode(const std::vector<ModeTarget>& targets) {
  return std::any_of(targets.begin(), targets.end(),
                     [](const ModeTarget& t) { return IsBodyMode(t.label); });
}

// 1/2 sum rho(r²) with Ceres' Huber rho (eq. 3.1), the objective of both stages.
double RobustCost(const std::vector<double>& r, double scale) {
  double cost = 0;
  for (double v : r) {
    const double s = v * v;
    cost +=
        (scale <= 0 || s <= scale * scale) ? s : 2 * scale * std::sqrt(s) - scale * scale;
  }
  return 0.5 * cost;
}

struct GlobalObjective {
  const ModalResidual* residual;
  double robust_scale;
  std::vector<double> scratch;
};

double EvaluateGlobalObjective(unsigned, const double* x, double*, void* data) {
  auto* objective = static_cast<GlobalObjective*>(data);
  // A point where the model cannot be evaluated is merely a bad one for the search.
  constexpr double kUnusable = 1e20;
  if (!objective->residual->Compute(x, objective->scratch.data(), nullptr))
    return kUnusable;
  return RobustCost(objective->scratch, objective->robust_scale);
}

struct Candidate {
  std::vector<double> theta;
  double cost = 0;
  int iterations = 0;
  std::string termination;
};

double LogDistance(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (size_t k = 0; k < a.size(); ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

// Keeps the lowest-cost candidate of every group closer than `distance`.
std::vector<Candidate> Distinct(std::vector<Candidate> candidates, double distance) {
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.cost < b.cost; });
  std::vector<Candidate> out;
  for (Candidate& c : candidates) {
    const bool seen = std::any_of(out.begin(), out.end(), [&](const Candidate& o) {
      return LogDistance(o.theta, c.theta) < distance;
    });
    if (!seen) out.push_back(std::move(c));
  }
  return out;
}

// Global stage (eq. 3.2): CRS2-LM runs over the log box; their best points and the
// nominal point are the starts of the local stage.
std::vector<Candidate> GlobalStarts(const ModalResidual& residual,
                                    const CalibrationOptions& options) {
  const unsigned n = static_cast<unsigned>(residual.num_parameters());
  GlobalObjective objective{&residual, options.robust_scale,
                            std::vector<double>(residual.num_residuals())};
  std::vector<Candidate> starts;
  Candidate nominal;
  nominal.theta.assign(n, std::log(options.start_factor));
  nominal.cost = EvaluateGlobalObjective(n, nominal.theta.data(), nullptr, &objective);
  starts.push_back(nominal);
  const std::vector<double> lower(n, std::log(options.lower_factor));
  const std::vector<double> upper(n, std::log(options.upper_factor));
  for (int run = 0; run < options.global_runs; ++run) {
    // NLopt's random numbers are per thread; seeding makes the run reproducible.
    nlopt_srand(static_cast<unsigned long>(options.seed + run));
    nlopt_opt opt = nlopt_create(NLOPT_GN_CRS2_LM, n);
    if (opt == nullptr) ThrowComputation("could not create the global optimiser");
    nlopt_set_lower_bounds(opt, lower.data());
    nlopt_set_upper_bounds(opt, upper.data());
    nlopt_set_min_objective(opt, EvaluateGlobalObjective, &objective);
    nlopt_set_maxeval(opt, options.global_evaluations);
    std::vector<double> x = starts.front().theta;
    double cost = 0;
    const nlopt_result status = nlopt_optimize(opt, x.data(), &cost);
    nlopt_destroy(opt);
    if (status > 0 || status == NLOPT_ROUNDOFF_LIMITED) {
      Candidate found;
      found.theta = x;
      found.cost = cost;
      starts.push_back(found);
    }
  }
  return Distinct(std::move(starts), options.distinct_log_distance);
}

// The problem of one refinement; the residual and loss stay owned by the caller.
std::unique_ptr<ceres::Problem> MakeProblem(ModalResidual* residual,
                                            ceres::LossFunction* loss,
                                            const CalibrationOptions& options,
                                            double* theta) {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  auto problem = std::make_unique<ceres::Problem>(po);
  problem->AddResidualBlock(residual, loss, theta);
  for (int k = 0; k < residual->num_parameters(); ++k) {
    problem->SetParameterLowerBound(theta, k, std::log(options.lower_factor));
    problem->SetParameterUpperBound(theta, k, std::log(options.upper_factor));
  }
  return problem;
}

// Local stage: Levenberg-Marquardt from `start` (Ceres).
Candidate Refine(ModalResidual* residual, ceres::LossFunction* loss,
                 const CalibrationOptions& options, const Candidate& start) {
  Candidate out = start;
  auto problem = MakeProblem(residual, loss, options, out.theta.data());
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, problem.get(), &summary);
  out.cost = summary.IsSolutionUsable() ? summary.final_cost
                                        : std::numeric_limits<double>::infinity();
  out.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.termination = ceres::TerminationTypeToString(summary.termination_type) +
                    std::string(": ") + summary.message;
  return out;
}

// Covariance of theta at the solution (eq. 4.1): ceres::Covariance with sparse QR
// (SuiteSparse) when the Jacobian has full rank; otherwise its pseudo-inverse by SVD,
// and the parameters with weight in the null space are reported as not determined.
struct ThetaCovariance {
  Eigen::MatrixXd covariance;
  std::vector<bool> in_null_space;
};

ThetaCovariance CovarianceAt(ModalResidual* residual, ceres::LossFunction* loss,
                             const CalibrationOptions& options,
                             std::vector<double> theta) {
  const int n = residual->num_parameters();
  auto problem = MakeProblem(residual, loss, options, theta.data());
  ThetaCovariance out{Eigen::MatrixXd::Zero(n, n), std::vector<bool>(n, false)};
  // The rank decides the method; checking it here also keeps Ceres from logging its own
  // rank-deficiency warning.
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(internal::DenseJacobian(problem.get()),
                                              Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();
  constexpr double kRankTolerance = 1e-8;
  if (s(n - 1) > kRankTolerance * s(0)) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
    ceres::Covariance covariance(co);
    const std::vector<std::pair<const double*, const double*>> blocks = {
        {theta.data(), theta.data()}};
    if (covariance.Compute(blocks, problem.get()) &&
        covariance.GetCovarianceBlock(theta.data(), theta.data(),
                                      out.covariance.data())) {
      return out;
    }
  }
  Eigen::VectorXd null_weight = Eigen::VectorXd::Zero(n);
  out.covariance.setZero();
  for (int k = 0; k < n; ++k) {
    if (s(k) > kRankTolerance * s(0)) {
      out.covariance +=
          svd.matrixV().col(k) * svd.matrixV().col(k).transpose() / (s(k) * s(k));
    } else {
      null_weight += svd.matrixV().col(k).cwiseAbs2();
    }
  }
  for (int k = 0; k < n; ++k) out.in_null_space[k] = null_weight(k) > 0.01;
  return out;
}

void CheckInputs(const Vehicle& nominal, const SensorLayout& layout,
                 const std::vector<IdentifiedMode>& modes,
                 const CalibrationOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("invalid calibration options: " + error);
  if (!nominal.IsValid(&error)) ThrowBadInput("invalid vehicle: " + error);
  if (!layout.IsValid(&error)) ThrowBadInput("invalid sensor layout: " + error);
  for (const IdentifiedMode& m : modes) {
    if (m.shape.size() != layout.size()) {
      ThrowBadInput(
          fmt::format("an identified mode has {} shape entries, the layout {} sensors",
                      m.shape.size(), layout.size()));
    }
  }
}

}  // namespace

namespace internal {

Eigen::MatrixXd DenseJacobian(ceres::Problem* problem) {
  ceres::CRSMatrix crs;
  double cost = 0;
  problem->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, &crs);
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) {
      jacobian(row, crs.cols[k]) = crs.values[k];
    }
  }
  return jacobian;
}

std::vector<FreeParameter> FreeParametersOf(const CalibrationOptions& options) {
  std::vector<FreeParameter> free;
  for (Corner c : kAllCorners) free.push_back({ParameterKind::kSpringStiffness, c});
  for (Corner c : kAllCorners) free.push_back({ParameterKind::kDamperCoefficient, c});
  if (options.free_tyre_stiffness) {
    free.push_back({ParameterKind::kTyreStiffness, Corner::kFL});
    free.push_back({ParameterKind::kTyreStiffness, Corner::kRL});
  }
  if (options.free_inertias) {
    free.push_back({ParameterKind::kPitchInertia, Corner::kFL});
    free.push_back({ParameterKind::kRollInertia, Corner::kFL});
  }
  return free;
}

std::vector<ModeTarget> TargetsOf(const std::vector<IdentifiedMode>& modes,
                                  const std::vector<std::string>& labels,
                                  const CalibrationOptions& options) {
  std::vector<ModeTarget> targets;
  for (size_t k = 0; k < modes.size(); ++k) {
    ModeLabel label;
    if (!ParseModeLabel(labels[k], &label)) continue;
    if (!options.use_hop_modes && !IsBodyMode(label)) continue;
    const IdentifiedMode& m = modes[k];
    const double f_floor = options.min_relative_frequency_std * m.frequency_hz;
    // NaN (no uncertainty computed) fails the comparison and takes the floor.
    const double f_std = m.frequency_std > f_floor ? m.frequency_std : f_floor;
    const double z_std = m.damping_ratio_std > options.min_damping_std
                             ? m.damping_ratio_std
                             : options.min_damping_std;
    const double shape_std = options.identified_shape_std && m.shape_std > 0
                                 ? options.shape_std_scale * m.shape_std
                                 : options.shape_std;
    targets.push_back(
        {label, m.frequency_hz, f_std, m.damping_ratio, z_std, m.shape, shape_std});
  }
  return targets;
}

std::unique_ptr<ceres::LossFunction> MakeLoss(const CalibrationOptions& options) {
  if (options.robust_scale <= 0) return nullptr;
  return std::make_unique<ceres::HuberLoss>(options.robust_scale);
}

std::vector<ModeFit> ModeFits(const Vehicle& fitted, const SensorLayout& layout,
                              const std::vector<IdentifiedMode>& modes,
                              const std::vector<std::string>& labels,
                              const std::vector<ModeTarget>& targets) {
  const std::vector<Mode> model = ComputeModes(fitted, layout);
  std::vector<ModeFit> fits;
  for (size_t k = 0; k < modes.size(); ++k) {
    ModeFit fit;
    fit.label = labels[k];
    fit.identified = modes[k];
    ModeLabel label;
    if (ParseModeLabel(labels[k], &label)) {
      const Mode& m = model[static_cast<int>(label)];
      fit.model_frequency_hz = m.frequency_hz;
      fit.model_damping_ratio = m.damping_ratio;
      fit.mac = Mac(m.shape, modes[k].shape);
      fit.used = std::any_of(targets.begin(), targets.end(),
                             [&](const ModeTarget& t) { return t.label == label; });
    }
    fits.push_back(fit);
  }
  return fits;
}

}  // namespace internal

bool CalibrationOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (!(lower_factor > 0 && lower_factor < 1 && upper_factor > 1 &&
        std::isfinite(upper_factor))) {
    return fail(fmt::format("bounds must be 0 < lower < 1 < upper, got {:g} and {:g}",
                            lower_factor, upper_factor));
  }
  if (!(start_factor >= lower_factor && start_factor <= upper_factor)) {
    return fail(
        fmt::format("start_factor must lie within the bounds [{:g}, {:g}], got {:g}",
                    lower_factor, upper_factor, start_factor));
  }
  if (!(shape_std > 0 && shape_std_scale > 0 && min_relative_frequency_std > 0 &&
        min_damping_std > 0)) {
    return fail(
        "shape_std, shape_std_scale, min_relative_frequency_std and min_damping_std "
        "must be > 0");
  }
  if (!(robust_scale >= 0)) return fail("robust_scale must be >= 0");
  if (global_runs < 0 || global_evaluations < 10) {
    return fail(
        fmt::format("global_runs must be >= 0 and global_evaluations >= 10, got {} "
                    "and {}",
                    global_runs, global_evaluations));
  }
  if (max_iterations < 1 || max_pairing_rounds < 1) {
    return fail("max_iterations and max_pairing_rounds must be >= 1");
  }
  if (!(ambiguity_chi2 >= 0 && distinct_log_distance > 0 && max_determined_log_std > 0)) {
    return fail(
        "ambiguity_chi2 must be >= 0, distinct_log_distance and "
        "max_determined_log_std > 0");
  }
  return adequacy.IsValid(error);
}

const ParameterEstimate* CalibrationSummary::Find(const std::string& name) const {
  for (const ParameterEstimate& p : parameters) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

CalibrationSummary Calibrate(const Vehicle& nominal, const SensorLayout& layout,
                             const std::vector<IdentifiedMode>& modes,
                             const CalibrationOptions& options) {
  CheckInputs(nominal, layout, modes, options);
  const std::vector<FreeParameter> free = FreeParametersOf(options);
  const int n = static_cast<int>(free.size());
  const std::unique_ptr<ceres::LossFunction> loss = MakeLoss(options);

  std::vector<std::string> labels = LabelsOf(nominal, layout, modes);
  std::vector<ModeTarget> targets;
  std::unique_ptr<ModalResidual> residual;
  Candidate best;
  std::vector<Candidate> minima;
  CalibrationSummary summary;
  for (int round = 0; round < options.max_pairing_rounds; ++round) {
    targets = TargetsOf(modes, labels, options);
    if (!HasBodyMode(targets)) {
      ThrowComputation(
          "no identified mode pairs with a body mode (bounce, pitch or roll) "
          "of the vehicle model: the fit cannot be made");
    }
    const int rows = static_cast<int>(targets.size()) *
                     ModalResidual::ResidualsPerTarget(layout.size());
    if (rows < n) {
      ThrowComputation(
          fmt::format("{} paired modes give {} residuals for {} unknowns: the "
                      "fit cannot be made",
                      targets.size(), rows, n));
    }
    residual = std::make_unique<ModalResidual>(nominal, layout, free, targets);
    std::vector<Candidate> starts;
    if (round == 0) {
      starts = GlobalStarts(*residual, options);
      summary.global_starts = static_cast<int>(starts.size());
    } else {
      starts = minima;  // every minimum of the previous round, so none is lost
    }
    minima.clear();
    for (const Candidate& start : starts) {
      minima.push_back(Refine(residual.get(), loss.get(), options, start));
    }
    minima = Distinct(std::move(minima), options.distinct_log_distance);
    best = minima.front();
    if (!std::isfinite(best.cost)) {
      ThrowComputation("the fit did not converge from any start: " + best.termination);
    }
    summary.pairing_rounds = round + 1;
    const std::vector<std::string> repaired =
        LabelsOf(ApplyParameters(nominal, free, best.theta.data()), layout, modes);
    if (repaired == labels) break;
    labels = repaired;
  }

  const ThetaCovariance cov =
      CovarianceAt(residual.get(), loss.get(), options, best.theta);
  summary.fitted = ApplyParameters(nominal, free, best.theta.data());
  summary.layout = layout;
  summary.cost = best.cost;
  summary.residuals = residual->num_residuals();
  summary.iterations = best.iterations;
  summary.termination = best.termination;
  const int dof = summary.residuals - n;
  summary.adequacy = internal::ModalAdequacy(2 * best.cost, dof, options.adequacy);
  summary.adequacy.converged = best.termination.rfind("CONVERGENCE", 0) == 0;
  summary.covariance_scale = dof > 0 ? std::max(1.0, 2 * best.cost / dof) : 1.0;
  internal::EstimateRules rules;
  rules.log_bounds = [&options](const FreeParameter&) {
    return std::pair{std::log(options.lower_factor), std::log(options.upper_factor)};
  };
  rules.max_determined_log_std = options.max_determined_log_std;
  rules.in_null_space = cov.in_null_space;
  internal::FillEstimates(nominal, free, best.theta.data(),
                          summary.covariance_scale * cov.covariance, rules, &summary);
  for (size_t k = 1; k < minima.size(); ++k) {
    if (2 * (minima[k].cost - best.cost) < options.ambiguity_chi2) {
      Ambiguity a;
      a.cost = minima[k].cost;
      const Vehicle v = ApplyParameters(nominal, free, minima[k].theta.data());
      for (const FreeParameter& p : free) a.values.push_back(p.Get(v));
      summary.ambiguities.push_back(a);
    }
  }
  summary.modes = ModeFits(summary.fitted, layout, modes, labels, targets);
  internal::AddValueFindings(&summary);
  return summary;
}

std::string CalibrationSummary::Report() const {
  std::string out =
      method == "spectral"
          ? fmt::format(
                "Fit (spectral{}): cost {:.4g} from {} residuals, {} iterations in {} "
                "reweightings, from the modal fit of {} global starts, sigmas scaled by "
                "{:.2f} ({})\n",
                suspension_forces ? ", with suspension forces" : "", cost, residuals,
                iterations, reweightings, global_starts, std::sqrt(covariance_scale),
                termination)
          : fmt::format(
                "Fit: cost {:.4g} from {} residuals, {} iterations, {} starts, {} "
                "pairing "
                "rounds, sigmas scaled by {:.2f} ({})\n",
                cost, residuals, iterations, global_starts, pairing_rounds,
                std::sqrt(covariance_scale), termination);
  // Values beyond the corners' springs and dampers (tyres, inertias, the body's mass).
  for (const ParameterEstimate& p : parameters) {
    if (IsCornerPartName(p.name)) continue;
    // A value at a bound or not determined is marked so, with no sigma.
    const std::string sigma = p.at_bound      ? std::string("(at its bound)")
                              : !p.determined ? std::string("(not determined)")
                                              : fmt::format("± {:.3g}", p.std_dev);
    out += fmt::format("  {:<22} {:>12.5g} {:<18} {:+.1f} % against nominal\n", p.name,
                       p.value, sigma, 100 * (p.value / p.nominal - 1));
  }
  if (road_delay) {
    const ParameterEstimate& d = *road_delay;
    out += fmt::format("  {:<22} {:>12.5g} {:<18} s, {:.4g} m/s (from {:.5g} s)\n",
                       "road_delay", d.value,
                       d.at_bound ? std::string("(at its bound)")
                       : !d.determined ? std::string("(not determined)")
                                       : fmt::format("± {:.2g}", d.std_dev),
                       fitted.wheelbase() / d.value, d.nominal);
  }
  for (const SpeedFit& f : speeds) {
    out += fmt::format("  at {:<5.3g} m/s: {} stretches, {:.0f} s, misfit {:.2f}{}", f.speed_m_s,
                       f.stretches, f.duration_s, f.mismatch,
                       f.adequate ? "" : " (the model misses it)");
    if (f.road_delay) {
      out += fmt::format(", road_delay {:.5g} {}", f.road_delay->value,
                         f.road_delay->determined
                             ? fmt::format("± {:.2g} s", f.road_delay->std_dev)
                             : std::string("s (not determined)"));
    }
    out += "\n";
  }
  if (road_delay_spread) {
    const ParameterEstimate& d = *road_delay_spread;
    out += fmt::format("  {:<22} {:>12.5g} {:<18} s, the delay's spread over the record\n",
                       "road_delay_spread", d.value,
                       d.at_bound ? std::string("(none)")
                       : !d.determined ? std::string("(not determined)")
                                       : fmt::format("± {:.2g}", d.std_dev));
  }
  if (modes.empty()) return out;
  out += fmt::format("  {:<8} {:>8} {:>8} {:>7} {:>7} {:>6} {}\n", "mode", "f [Hz]",
                     "f model", "zeta", "model", "MAC", "used");
  for (const ModeFit& m : modes) {
    out +=
        fmt::format("  {:<8} {:>8.3f} {:>8} {:>7.3f} {:>7} {:>6} {}\n",
                    m.label.empty() ? "-" : m.label, m.identified.frequency_hz,
                    m.label.empty() ? "" : fmt::format("{:.3f}", m.model_frequency_hz),
                    m.identified.damping_ratio,
                    m.label.empty() ? "" : fmt::format("{:.3f}", m.model_damping_ratio),
                    m.label.empty() ? "" : fmt::format("{:.3f}", m.mac),
                    m.used            ? "yes"
                    : m.label.empty() ? "no (no model mode pairs with it)"
                                      : "no (hop modes not fitted)");
  }
  for (const ParameterEstimate& p : parameters) {
    if (!p.determined) {
      out += fmt::format("  {} is not determined by the data (sigma of ln = {:.3g})\n",
                         p.name, p.log_std);
    }
    if (p.at_bound) out += fmt::format("  {} is at its bound\n", p.name);
  }
  for (const Ambiguity& a : ambiguities) {
    out += fmt::format(
        "  ambiguity: a second minimum with cost {:.4g} (chi² {:.3g} above):", a.cost,
        2 * (a.cost - cost));
    for (size_t k = 0; k < a.values.size(); ++k) {
      out += fmt::format(" {}={:.4g}", parameters[k].name, a.values[k]);
    }
    out += "\n";
  }
  return out;
}

}  // namespace suspcal
