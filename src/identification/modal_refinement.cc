// Maximum-likelihood refinement of the SSI modes (docs/identification.md §6b).
#include "suspcal/identification/modal_refinement.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iterator>

#include "identification/internal/modal_spectrum_residual.h"
#include "identification/internal/projected_modal_spectrum_residual.h"
#include "internal/statistics.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/modal.h"

namespace suspcal {
namespace {

constexpr double kTwoPi = 6.283185307179586;
// Damping range of a refined pole, and the closest two poles may come (relative
// eigenvalue distance) before the fit counts as having merged them.
constexpr double kMinDamping = 1e-3, kMaxDamping = 0.99;
constexpr double kMergedPoles = 1e-3;
// An added mode must leave every two poles at least this far apart (relative eigenvalue
// distance): closer, a heavily damped pair (bandwidth 2 zeta f, 40-90 % of f for body
// modes) fits one peak twice.
constexpr double kDistinctPoles = 0.02;
// With ModalRefinementOptions::repeated_poles, two modes whose shapes' MAC is below this
// may come arbitrarily close: the hop pair of a symmetric axle.
constexpr double kRepeatedPairMac = 0.8;
// A mode whose removal the likelihood ratio test does not reject at this level is
// spurious (eq. 6.16).
constexpr double kSpuriousLevel = 1e-3;
// Iterations of the removal test's refits (one round each).
constexpr int kTestIterations = 20;
// Modes the refinement may add where the fit falls short (eq. 6.17), and the bins each
// side over which it smooths the misfit to find where.
constexpr int kMaxAddedModes = 2;
constexpr int kCandidateBins = 3;
// Welch segments below which the likelihood is not used: on records of 2 minutes
// (10 segments of 20.48 s) the refinement was less accurate than SSI, from 5 minutes on
// about as accurate or better (docs/results/identification.md §7).
constexpr int kMinSegments = 25;
// Iterations of the first stage with two tracks' participations, a nonlinear fit.
constexpr int kTwoTrackStartIterations = 50;

// Whether the delay terms are those of two tracks (eq. 6.21): standing there are none.
bool TwoTracks(const ModalRefinementOptions& options) {
  return options.two_track_inputs && options.input_delay_s > 0;
}

// Unknowns of one mode of l channels (eq. 6.12, and 6.19 or 6.21 with the delay).
int UnknownsPerMode(const ModalRefinementOptions& options, int l) {
  return internal::ModalSpectrumModel::ParametersPerMode(l, options.input_delay_s,
                                                         TwoTracks(options));
}

std::vector<int> References(const std::vector<IdentifiedMode>& modes) {
  std::vector<int> references;
  for (const IdentifiedMode& m : modes) {
    Eigen::Index largest = 0;
    m.shape.cwiseAbs().maxCoeff(&largest);
    references.push_back(static_cast<int>(largest));
  }
  return references;
}

// θ of the SSI modes: their f, zeta and shapes (scaled to 1 at the reference); zero
// participation and constant term, which the first, linear stage fits.
std::vector<double> Start(const internal::ModalSpectrumModel& model,
                          const std::vector<IdentifiedMode>& modes,
                          const std::vector<int>& references) {
  std::vector<double> theta(model.num_parameters(), 0.0);
  for (int r = 0; r < model.modes(); ++r) {
    double* p = theta.data() + model.ModeOffset(r);
    p[0] = modes[r].frequency_hz;
    p[1] = std::clamp(modes[r].damping_ratio, 2 * kMinDamping, 0.5 * (1 + kMaxDamping));
    const Eigen::VectorXcd phi = modes[r].shape / modes[r].shape(references[r]);
    for (int c = 0, j = 0; c < model.channels(); ++c) {
      if (c == references[r]) continue;
      p[2 + 2 * j] = phi(c).real();
      p[3 + 2 * j] = phi(c).imag();
      ++j;
    }
  }
  return theta;
}

ceres::Solver::Options SolverOptions(int max_iterations) {
  ceres::Solver::Options so;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = max_iterations;
  so.logging_type = ceres::SILENT;
  return so;
}

// Starts the two tracks' participations of each mode of θ (eq. 6.21) where the model's
// peak at the mode's reference channel is about half the measured one: u = s (1, 1/2)
// for the front wheels and v = s (-1/2, 1) for the rear ones. H Hᴴ is quadratic in
// them, so zero would be a stationary point; two orthogonal directions let H have
// rank 2 from the start.
void StartTrackInputs(const internal::ModalSpectrumModel& model,
                      const CrossSpectrum& measured, std::vector<double>* theta) {
  const int l = model.channels();
  for (int r = 0; r < model.modes(); ++r) {
    double* p = theta->data() + model.ModeOffset(r);
    const auto nearest =
        std::lower_bound(measured.frequencies.begin(), measured.frequencies.end(), p[0]);
    const size_t k = std::min<size_t>(nearest - measured.frequencies.begin(),
                                      measured.frequencies.size() - 1);
    Eigen::Index reference = 0;
    model.Shape(theta->data(), r).cwiseAbs().maxCoeff(&reference);
    const double peak = measured.matrices[k](reference, reference).real();
    const std::complex<double> mu =
        std::exp(std::polar(kTwoPi * p[0], std::acos(-p[1])) / measured.sample_rate_hz);
    const double gain =
        1 / std::abs(std::polar(1.0, kTwoPi * p[0] / measured.sample_rate_hz) - mu);
    // |β|² ≈ |u|² + |v|² = 2.5 s²; the model's peak |β|² gain² is half the measured.
    const double scale = std::sqrt(0.5 * std::max(peak, 0.0) / 2.5) / gain;
    const double start[8] = {scale, 0, 0.5 * scale, 0, -0.5 * scale, 0, scale, 0};
    std::copy(start, start + 8, p + 2 * l);
  }
}

// The unknowns held to fix the model's gauge: with two tracks, (H Q)(H Q)ᴴ = H Hᴴ for
// any rotation Q of the tracks (eq. 6.21), which holding Re u of mode 0's second track at
// its start fixes. Left free, that exact null direction tripled the fit's iterations on
// ModalRefinement.TiesTheDelayTermsToTwoTracks's record (the limits raised to 1000).
// Its Jacobian column is left out of the information.
std::vector<int> GaugeHeld(const internal::ModalSpectrumModel& model) {
  if (!model.two_tracks() || model.modes() == 0) return {};
  return {model.ModeOffset(0) + 2 * model.channels() + 2};
}

// The first stage: with the poles and shapes held, the model is linear in the
// participation vectors and the constant term, whitened by the measured spectrum (with
// two tracks, quadratic in the participations: from StartTrackInputs).
bool FitLinearPart(internal::ModalSpectrumResidual* residual, std::vector<double>* theta,
                   int* iterations) {
  const internal::ModalSpectrumModel& model = residual->model();
  if (model.two_tracks()) StartTrackInputs(model, residual->measured(), theta);
  std::vector<int> held = GaugeHeld(model);
  for (int r = 0; r < model.modes(); ++r) {
    for (int a = 0; a < 2 * model.channels(); ++a)
      held.push_back(model.ModeOffset(r) + a);
  }
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  problem.AddResidualBlock(residual, nullptr, theta->data());
  problem.SetManifold(theta->data(),
                      new ceres::SubsetManifold(model.num_parameters(), held));
  ceres::Solver::Summary solved;
  ceres::Solve(SolverOptions(model.two_tracks() ? kTwoTrackStartIterations : 10),
               &problem, &solved);
  *iterations += static_cast<int>(solved.iterations.size());
  return solved.IsSolutionUsable();
}

// The second stage: every unknown, reweighted (eq. 6.14); with
// `project_linear_unknowns`, the solver moves the poles and shapes alone and the linear
// unknowns are solved for at each step (eq. 6.20). False when a model spectrum stops
// being positive definite; `converged` false when a round stopped at its iteration
// limit.
bool FitAll(internal::ModalSpectrumResidual* residual, double low, double high,
            const ModalRefinementOptions& options, std::vector<double>* theta,
            bool* converged, ModalRefinementSummary* summary) {
  const internal::ModalSpectrumModel& model = residual->model();
  internal::ProjectedModalSpectrumResidual projected(residual);
  const bool project = options.project_linear_unknowns;
  std::vector<double> nonlinear = projected.Nonlinear(*theta);
  double* x = project ? nonlinear.data() : theta->data();
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  problem.AddResidualBlock(
      project ? static_cast<ceres::CostFunction*>(&projected) : residual, nullptr, x);
  if (const std::vector<int> gauge = GaugeHeld(model); !gauge.empty())
    problem.SetManifold(x, new ceres::SubsetManifold(model.num_parameters(), gauge));
  for (int r = 0; r < model.modes(); ++r) {
    const int o = project ? projected.ModeOffset(r) : model.ModeOffset(r);
    problem.SetParameterLowerBound(x, o, 0.5 * low);
    problem.SetParameterUpperBound(x, o, 1.5 * high);
    problem.SetParameterLowerBound(x, o + 1, kMinDamping);
    problem.SetParameterUpperBound(x, o + 1, kMaxDamping);
  }
  *converged = true;
  for (int round = 0; round < options.reweightings; ++round) {
    if (project) *theta = projected.Full(x);
    // The linear start may leave the model indefinite at a bin; the measured spectrum's
    // whitening then stays for the first round.
    if (!residual->Reweight(theta->data()) && round > 0) {
      summary->message = "a model spectrum is not positive definite";
      return false;
    }
    ceres::Solver::Summary solved;
    ceres::Solve(SolverOptions(options.max_iterations), &problem, &solved);
    summary->iterations += static_cast<int>(solved.iterations.size());
    *converged = *converged && solved.termination_type == ceres::CONVERGENCE;
    if (!solved.IsSolutionUsable()) {
      summary->message = "the fit did not converge: " + solved.message;
      return false;
    }
    summary->chi2_per_residual = 2 * solved.final_cost / residual->num_residuals();
  }
  if (project) *theta = projected.Full(x);
  return true;
}

// The continuous poles of θ, 1/s.
std::vector<std::complex<double>> Poles(const internal::ModalSpectrumModel& model,
                                        const std::vector<double>& theta) {
  std::vector<std::complex<double>> poles;
  for (int r = 0; r < model.modes(); ++r) {
    const double f = theta[model.ModeOffset(r)], zeta = theta[model.ModeOffset(r) + 1];
    poles.push_back(std::polar(kTwoPi * f, std::acos(-zeta)));
  }
  return poles;
}

// The least relative distance |λa - λb| / max(|λa|, |λb|) of two poles of θ, and their
// frequency (Hz) in `where`; infinite with one mode. With `repeated_poles`, pairs whose
// shapes differ (MAC < kRepeatedPairMac) are not counted: they may share a pole.
double ClosestPoles(const internal::ModalSpectrumModel& model,
                    const std::vector<double>& theta, bool repeated_poles,
                    double* where = nullptr) {
  const std::vector<std::complex<double>> poles = Poles(model, theta);
  double closest = INFINITY;
  for (size_t a = 0; a < poles.size(); ++a) {
    for (size_t b = 0; b < a; ++b) {
      const int ra = static_cast<int>(a), rb = static_cast<int>(b);
      if (repeated_poles && Mac(model.Shape(theta.data(), ra),
                                model.Shape(theta.data(), rb)) < kRepeatedPairMac) {
        continue;
      }
      const double d = std::abs(poles[a] - poles[b]) /
                       std::max(std::abs(poles[a]), std::abs(poles[b]));
      if (d < closest) {
        closest = d;
        if (where != nullptr) *where = std::abs(poles[a]) / kTwoPi;
      }
    }
  }
  return closest;
}

// Why the refined poles cannot be reported, or "" when they can; `culprit` is the mode
// to blame when one is (it left the band or reached a damping limit), else -1.
std::string Implausible(const internal::ModalSpectrumModel& model,
                        const std::vector<double>& theta, double low, double high,
                        bool repeated_poles, int* culprit) {
  *culprit = -1;
  for (int r = 0; r < model.modes(); ++r) {
    const double f = theta[model.ModeOffset(r)], zeta = theta[model.ModeOffset(r) + 1];
    *culprit = r;
    if (f < low || f > high) {
      return fmt::format("a mode moved to {:.3f} Hz, outside the band", f);
    }
    if (zeta <= 1.01 * kMinDamping || zeta >= 0.99 * kMaxDamping) {
      return fmt::format("the mode at {:.3f} Hz reached the damping limit", f);
    }
  }
  *culprit = -1;
  double where = 0;
  if (ClosestPoles(model, theta, repeated_poles, &where) < kMergedPoles)
    return fmt::format("two modes merged at {:.3f} Hz", where);
  return "";
}

// Whittle's information JᵀJ at θ (whitened there) and its pseudo-inverse, taken with
// Jacobi scaling: the unknowns' scales differ by up to 10¹⁷ in their information
// (participations against frequencies), and an eigenvalue floor relative to the largest
// would otherwise drop the frequencies' own directions. With `project`, of the poles and
// shapes alone, the linear unknowns profiled out (eq. 6.20); otherwise of every unknown.
Eigen::MatrixXd Covariance(internal::ModalSpectrumResidual* residual,
                           const std::vector<double>& theta, bool project) {
  residual->Reweight(theta.data());  // kept as it was when not positive definite
  const internal::ProjectedModalSpectrumResidual projected(residual);
  const std::vector<double> x = project ? projected.Nonlinear(theta) : theta;
  const ceres::CostFunction& cost =
      project ? static_cast<const ceres::CostFunction&>(projected) : *residual;
  const int p = static_cast<int>(x.size()), n = residual->num_residuals();
  Eigen::VectorXd r(n);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> j(n, p);
  const double* parameters[] = {x.data()};
  double* jacobians[] = {j.data()};
  cost.Evaluate(parameters, r.data(), jacobians);
  if (!project) {
    for (int held : GaugeHeld(residual->model())) j.col(held).setZero();
  }
  const Eigen::MatrixXd information = j.transpose() * j;
  const Eigen::VectorXd scale = information.diagonal().unaryExpr(
      [](double d) { return d > 0 ? 1 / std::sqrt(d) : 0.0; });
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(
      scale.asDiagonal() * information * scale.asDiagonal());
  const Eigen::VectorXd values = eig.eigenvalues();
  const double floor = 1e-12 * values.cwiseAbs().maxCoeff();
  const Eigen::VectorXd inverse =
      values.unaryExpr([floor](double v) { return v > floor ? 1 / v : 0.0; });
  return scale.asDiagonal() *
         (eig.eigenvectors() * inverse.asDiagonal() * eig.eigenvectors().transpose()) *
         scale.asDiagonal();
}

// The standard deviation of one real component of the unit-norm shape outside itself
// (the definition of IdentifiedMode::shape_std), from the covariance of the free shape
// entries (the reference entry is exact).
double ShapeStd(const Eigen::VectorXcd& phi, int reference,
                const Eigen::MatrixXd& covariance) {
  const int l = static_cast<int>(phi.size());
  const Eigen::VectorXcd q = phi / phi.norm();
  const Eigen::MatrixXcd outside =
      Eigen::MatrixXcd::Identity(l, l) - q * q.adjoint();  // projector
  // d(unit shape outside q) = outside dφ / |φ|, dφ from the 2(l - 1) reals.
  Eigen::MatrixXcd map(l, 2 * (l - 1));
  map.setZero();
  for (int c = 0, j = 0; c < l; ++c) {
    if (c == reference) continue;
    map(c, 2 * j) = 1;
    map(c, 2 * j + 1) = std::complex<double>(0, 1);
    ++j;
  }
  const Eigen::MatrixXcd d = outside * map / phi.norm();
  const double total = (d * covariance * d.adjoint()).trace().real();
  return std::sqrt(std::max(0.0, total) / (2 * (l - 1)));
}

// `covariance`: Covariance's, mode r's f at row `stride` r.
void Report(const internal::ModalSpectrumModel& model, const std::vector<double>& theta,
            const Eigen::MatrixXd& covariance, int stride,
            const std::vector<int>& references, std::vector<IdentifiedMode>* modes) {
  for (int r = 0; r < model.modes(); ++r) {
    IdentifiedMode& m = (*modes)[r];
    const int o = stride * r;
    m.frequency_hz = theta[model.ModeOffset(r)];
    m.damping_ratio = theta[model.ModeOffset(r) + 1];
    m.frequency_std = std::sqrt(std::max(0.0, covariance(o, o)));
    m.damping_ratio_std = std::sqrt(std::max(0.0, covariance(o + 1, o + 1)));
    const double omega = kTwoPi * m.frequency_hz;
    m.eigenvalue = {-m.damping_ratio * omega,
                    omega * std::sqrt(1 - m.damping_ratio * m.damping_ratio)};
    const Eigen::VectorXcd phi = model.Shape(theta.data(), r);
    const int l = model.channels();
    m.shape_std = ShapeStd(phi, references[r],
                           covariance.block(o + 2, o + 2, 2 * l - 2, 2 * l - 2));
    Eigen::Index largest = 0;
    phi.cwiseAbs().maxCoeff(&largest);
    m.shape = phi / phi(largest);
    m.mpc = ModalPhaseCollinearity(m.shape);
    m.mpd = MeanPhaseDeviation(m.shape);
  }
}

// One fit of `modes` (their SSI values the start).
struct Fit {
  std::vector<int> references;
  std::vector<double> theta;
  bool converged = false;     // every round met Ceres' tolerances within its iterations
  double deviance = 0;        // -2 ln L (eq. 6.15)
  double closest_poles = 0;   // ClosestPoles
  int implausible_mode = -1;  // the mode that made the fit implausible (Implausible)
};

// The residual of `spectrum` under the model of modes scaled at `references`.
internal::ModalSpectrumResidual ResidualFor(const CrossSpectrum& spectrum,
                                            const ModalRefinementOptions& options,
                                            const std::vector<int>& references) {
  const int l = static_cast<int>(spectrum.matrices[0].rows());
  return internal::ModalSpectrumResidual(
      internal::ModalSpectrumModel(l, spectrum.sample_rate_hz, references,
                                   options.background_terms, spectrum.frequencies.back(),
                                   options.input_delay_s, TwoTracks(options)),
      spectrum);
}

// A mode to add where the whitened misfit of `residual` at θ, smoothed over a few
// bins, is largest (eq. 6.17): there, with the misfit's principal direction as its
// shape and the median damping of `modes`.
IdentifiedMode Candidate(const internal::ModalSpectrumResidual& residual,
                         const std::vector<double>& theta,
                         const std::vector<IdentifiedMode>& modes) {
  const std::vector<Eigen::MatrixXcd> misfit = residual.Misfit(theta.data());
  const CrossSpectrum& measured = residual.measured();
  const int bins = static_cast<int>(misfit.size());
  std::vector<double> energy(bins);
  for (int k = 0; k < bins; ++k) {
    // ||Ŝ⁻½ (Ŝ - S̄) Ŝ⁻½||²: the measured spectrum's whitening, defined at every bin.
    const Eigen::LLT<Eigen::MatrixXcd> factor(measured.matrices[k]);
    const Eigen::MatrixXcd w = factor.matrixL().solve(
        Eigen::MatrixXcd::Identity(misfit[k].rows(), misfit[k].cols()));
    energy[k] = (w * misfit[k] * w.adjoint()).squaredNorm();
  }
  int peak = 0;
  double best = -1;
  for (int k = 0; k < bins; ++k) {
    double sum = 0;
    for (int j = std::max(0, k - kCandidateBins);
         j <= std::min(bins - 1, k + kCandidateBins); ++j) {
      sum += energy[j];
    }
    if (sum > best) {
      best = sum;
      peak = k;
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXcd> eig(misfit[peak]);
  Eigen::Index principal = 0;
  eig.eigenvalues().cwiseAbs().maxCoeff(&principal);
  std::vector<double> damping;
  for (const IdentifiedMode& m : modes) damping.push_back(m.damping_ratio);
  std::nth_element(damping.begin(), damping.begin() + damping.size() / 2, damping.end());
  IdentifiedMode candidate;
  candidate.frequency_hz = measured.frequencies[peak];
  candidate.damping_ratio = damping[damping.size() / 2];
  Eigen::Index largest = 0;
  const Eigen::VectorXcd shape = eig.eigenvectors().col(principal);
  shape.cwiseAbs().maxCoeff(&largest);
  candidate.shape = shape / shape(largest);
  return candidate;
}

// Fits `modes` to `spectrum`; false (and the reason in summary->message) when the fit
// fails or gives implausible poles.
bool FitModes(const CrossSpectrum& spectrum, const ModalRefinementOptions& options,
              const std::vector<IdentifiedMode>& modes, Fit* fit,
              ModalRefinementSummary* summary) {
  const double low = spectrum.frequencies.front(), high = spectrum.frequencies.back();
  fit->implausible_mode = -1;
  fit->references = References(modes);
  internal::ModalSpectrumResidual residual =
      ResidualFor(spectrum, options, fit->references);
  const internal::ModalSpectrumModel& model = residual.model();
  fit->theta = Start(model, modes, fit->references);
  summary->bins = residual.bins();
  summary->parameters = model.num_parameters();
  if (!options.project_linear_unknowns &&
      !FitLinearPart(&residual, &fit->theta, &summary->iterations)) {
    summary->message = "the linear start did not converge";
    return false;
  }
  if (!FitAll(&residual, low, high, options, &fit->theta, &fit->converged, summary))
    return false;
  summary->message = Implausible(model, fit->theta, low, high, options.repeated_poles,
                                 &fit->implausible_mode);
  if (!summary->message.empty()) return false;
  fit->deviance = residual.Deviance(fit->theta.data());
  fit->closest_poles = ClosestPoles(model, fit->theta, options.repeated_poles);
  return std::isfinite(fit->deviance);
}

// The mode of `modes` whose removal the likelihood ratio test (eq. 6.16) finds least
// significant, with its refit, or -1 when every mode is significant at kSpuriousLevel.
int LeastSignificantMode(const CrossSpectrum& spectrum,
                         const ModalRefinementOptions& options,
                         const std::vector<IdentifiedMode>& modes, const Fit& full,
                         Fit* without, ModalRefinementSummary* summary) {
  const int dof = UnknownsPerMode(options, static_cast<int>(modes[0].shape.size()));
  int least = -1;
  double largest_p = kSpuriousLevel;
  for (size_t r = 0; r < modes.size() && modes.size() > 1; ++r) {
    std::vector<IdentifiedMode> others = modes;
    others.erase(others.begin() + r);
    // Only the deviance is wanted: one shorter round is enough for the test.
    ModalRefinementOptions quick = options;
    quick.reweightings = 1;
    quick.max_iterations = std::min(options.max_iterations, kTestIterations);
    ModalRefinementSummary trial_summary;
    Fit trial;
    if (!FitModes(spectrum, quick, others, &trial, &trial_summary)) continue;
    summary->iterations += trial_summary.iterations;
    const double p =
        internal::ChiSquareUpperTail(std::max(0.0, trial.deviance - full.deviance), dof);
    if (p > largest_p) {
      largest_p = p;
      least = static_cast<int>(r);
      *without = std::move(trial);
    }
  }
  return least;
}

// Removes the modes of `modes` the likelihood ratio test finds spurious (eq. 6.16),
// and refits the rest; false when that refit fails.
bool RemoveSpuriousModes(const CrossSpectrum& spectrum,
                         const ModalRefinementOptions& options,
                         std::vector<IdentifiedMode>* modes, Fit* fit,
                         ModalRefinementSummary* summary) {
  for (;;) {
    Fit without;
    const int spurious =
        LeastSignificantMode(spectrum, options, *modes, *fit, &without, summary);
    if (spurious < 0) break;
    modes->erase(modes->begin() + spurious);
    *fit = std::move(without);
    ++summary->dropped;
  }
  // The tests' refits were reweighted once; the final one fully.
  return summary->dropped == 0 || FitModes(spectrum, options, *modes, fit, summary);
}

// Adds `more` to `modes` when the likelihood ratio test finds it significant (eq. 6.17):
// true when it did, with `fit` the new one.
bool AddIfSignificant(const CrossSpectrum& spectrum,
                      const ModalRefinementOptions& options, const IdentifiedMode& more,
                      bool distinct, std::vector<IdentifiedMode>* modes, Fit* fit,
                      ModalRefinementSummary* summary) {
  const int dof = UnknownsPerMode(options, static_cast<int>(more.shape.size()));
  std::vector<IdentifiedMode> with_more = *modes;
  with_more.push_back(more);
  std::sort(with_more.begin(), with_more.end(),
            [](const auto& a, const auto& b) { return a.frequency_hz < b.frequency_hz; });
  ModalRefinementSummary trial_summary;
  Fit with;
  if (!FitModes(spectrum, options, with_more, &with, &trial_summary)) return false;
  summary->iterations += trial_summary.iterations;
  // Two poles this close are one peak fitted twice (a rank-2 residue), not a new mode.
  if (distinct && with.closest_poles < kDistinctPoles) return false;
  if (internal::ChiSquareUpperTail(std::max(0.0, fit->deviance - with.deviance), dof) >
      kSpuriousLevel) {
    return false;
  }
  *modes = std::move(with_more);
  *fit = std::move(with);
  summary->chi2_per_residual = trial_summary.chi2_per_residual;
  return true;
}

// Adds modes SSI's selection missed while the likelihood ratio test finds them
// significant (eq. 6.17): first the relaxed selection's `candidates`, each tried once,
// then modes started where the fit falls short.
void AddMissedModes(const CrossSpectrum& spectrum, const ModalRefinementOptions& options,
                    const std::vector<IdentifiedMode>& candidates,
                    std::vector<IdentifiedMode>* modes, Fit* fit,
                    ModalRefinementSummary* summary) {
  for (const IdentifiedMode& candidate : candidates) {
    if (AddIfSignificant(spectrum, options, candidate, true, modes, fit, summary))
      ++summary->candidates;
  }
  while (summary->added < kMaxAddedModes &&
         AddIfSignificant(spectrum, options,
                          Candidate(ResidualFor(spectrum, options, fit->references),
                                    fit->theta, *modes),
                          false, modes, fit, summary)) {
    ++summary->added;
  }
}

// One refinement from `start` (SSI's modes in the band, or a model's): fit, removal of
// spurious modes, addition of `candidates` and of missed modes; false (the reason in
// summary->message) when it fails. With `start` empty it starts from the candidates.
bool RefineFrom(const CrossSpectrum& spectrum, const ModalRefinementOptions& options,
                std::vector<IdentifiedMode> start, std::vector<IdentifiedMode> candidates,
                std::vector<IdentifiedMode>* refined, Fit* fit,
                ModalRefinementSummary* summary) {
  const bool from_candidates = start.empty();
  if (from_candidates) start.swap(candidates);
  if (start.empty()) {
    summary->message = "no modes in the refined band";
    return false;
  }
  std::sort(start.begin(), start.end(),
            [](const auto& a, const auto& b) { return a.frequency_hz < b.frequency_hz; });
  // A start mode the fit moves out of the band or to a damping limit is not there: it
  // is dropped and the rest refitted.
  while (!FitModes(spectrum, options, start, fit, summary)) {
    if (fit->implausible_mode < 0 || start.size() < 2) return false;
    start.erase(start.begin() + fit->implausible_mode);
    ++summary->dropped;
  }
  if (!RemoveSpuriousModes(spectrum, options, &start, fit, summary)) return false;
  if (from_candidates) summary->candidates = static_cast<int>(start.size());
  AddMissedModes(spectrum, options, candidates, &start, fit, summary);
  *refined = std::move(start);
  return true;
}

// Whether fit `b` of `modes_b` modes is preferred to fit `a` of `modes_a` (eq. 6.18): of
// equal size the one of lower deviance; else the larger when the likelihood ratio test
// finds its extra modes significant, the smaller otherwise.
bool Preferred(const Fit& b, size_t modes_b, const Fit& a, size_t modes_a,
               int unknowns_per_mode) {
  if (modes_b == modes_a) return b.deviance < a.deviance;
  const bool b_larger = modes_b > modes_a;
  const int dof = unknowns_per_mode *
                  static_cast<int>(b_larger ? modes_b - modes_a : modes_a - modes_b);
  const double rise = b_larger ? a.deviance - b.deviance : b.deviance - a.deviance;
  const bool larger_significant =
      internal::ChiSquareUpperTail(std::max(0.0, rise), dof) <= kSpuriousLevel;
  return b_larger == larger_significant;
}

// The channels the likelihood fits, ascending: ModalRefinementOptions::channels, or all
// `l` when none are given.
std::vector<int> FittedChannels(const ModalRefinementOptions& options, int l) {
  std::vector<int> channels = options.channels;
  if (channels.empty()) {
    for (int c = 0; c < l; ++c) channels.push_back(c);
  }
  std::sort(channels.begin(), channels.end());
  return channels;
}

CrossSpectrum Restricted(const CrossSpectrum& spectrum,
                         const std::vector<int>& channels) {
  CrossSpectrum out = spectrum;
  for (Eigen::MatrixXcd& s : out.matrices) s = s(channels, channels).eval();
  return out;
}

std::vector<IdentifiedMode> Restricted(std::vector<IdentifiedMode> modes,
                                       const std::vector<int>& channels) {
  for (IdentifiedMode& m : modes) m.shape = m.shape(channels).eval();
  return modes;
}

// Index of the pair i < j (strictly, or i <= j with `diagonal`) among the entries above
// the diagonal of an l x l matrix, row by row.
int PackedIndex(int i, int j, int l, bool diagonal) {
  if (i > j) std::swap(i, j);
  const int n = diagonal ? l : l - 1;
  return i * n - i * (i - 1) / 2 + (j - i) - (diagonal ? 0 : 1);
}

// θ of the model of all l channels (eq. 6.12, with eq. 6.19's delay terms when `sub` has
// them) holding θ of the model `sub` on `channels`: the other channels' unknowns zero.
std::vector<double> Embedded(const internal::ModalSpectrumModel& sub,
                             const std::vector<double>& theta,
                             const std::vector<int>& sub_references,
                             const std::vector<int>& channels,
                             const internal::ModalSpectrumModel& full,
                             int background_terms) {
  const int ls = sub.channels(), l = full.channels();
  std::vector<double> out(full.num_parameters(), 0.0);
  for (int r = 0; r < sub.modes(); ++r) {
    const double* p = theta.data() + sub.ModeOffset(r);
    double* q = out.data() + full.ModeOffset(r);
    q[0] = p[0];
    q[1] = p[1];
    const Eigen::VectorXcd phi = sub.Shape(theta.data(), r);
    const int full_reference = channels[sub_references[r]];
    for (int i = 0; i < ls; ++i) {
      const int c = channels[i];
      if (c != full_reference) {
        const int j = c - (c > full_reference ? 1 : 0);
        q[2 + 2 * j] = phi(i).real();
        q[3 + 2 * j] = phi(i).imag();
      }
      // γ, and with the delay c and d (eq. 6.19), per channel.
      for (int block = 2; block < sub.parameters_per_mode() / ls; block += 2) {
        q[block * l + 2 * c] = p[block * ls + 2 * i];
        q[block * l + 2 * c + 1] = p[block * ls + 2 * i + 1];
      }
    }
  }
  const bool delayed = full.DelayedBackgroundOffset() < full.num_parameters();
  for (int m = 0; m < background_terms && delayed; ++m) {
    for (int a = 0; a < ls; ++a) {
      for (int b = 0; b < ls; ++b) {
        out[full.DelayedBackgroundOffset() + m * l * l + channels[a] * l + channels[b]] =
            theta[sub.DelayedBackgroundOffset() + m * ls * ls + a * ls + b];
      }
    }
  }
  for (int a = 0; a < ls; ++a) {
    for (int b = a; b < ls; ++b) {
      for (int m = 0; m < background_terms; ++m) {
        out[full.BackgroundOffset() + m * l * (l + 1) / 2 +
            PackedIndex(channels[a], channels[b], l, true)] =
            theta[sub.BackgroundOffset() + m * ls * (ls + 1) / 2 +
                  PackedIndex(a, b, ls, true)];
      }
    }
  }
  return out;
}

// The unknowns of the model of all l channels that channel `o` (not fitted) owns in its
// cross-spectra with the fitted `channels`: each mode's shape entry and participation
// at o (and its delay terms' entries, eq. 6.19), mode by mode first, then the
// backgrounds' entries (o, s) (and the delayed ones' (o, s) and (s, o)).
std::vector<int> UnknownsOf(int o, const internal::ModalSpectrumModel& full,
                            const std::vector<int>& channels,
                            const std::vector<int>& references, int background_terms) {
  const int l = full.channels();
  std::vector<int> unknowns;
  for (int r = 0; r < full.modes(); ++r) {
    const int j = o - (o > references[r] ? 1 : 0);
    unknowns.push_back(full.ModeOffset(r) + 2 + 2 * j);
    unknowns.push_back(full.ModeOffset(r) + 3 + 2 * j);
    for (int block = 2; block < full.parameters_per_mode() / l; block += 2) {
      unknowns.push_back(full.ModeOffset(r) + block * l + 2 * o);
      unknowns.push_back(full.ModeOffset(r) + block * l + 2 * o + 1);
    }
  }
  const bool delayed = full.DelayedBackgroundOffset() < full.num_parameters();
  for (int s : channels) {
    for (int m = 0; m < background_terms; ++m) {
      unknowns.push_back(full.BackgroundOffset() + m * l * (l + 1) / 2 +
                         PackedIndex(o, s, l, true));
      if (!delayed) continue;
      unknowns.push_back(full.DelayedBackgroundOffset() + m * l * l + o * l + s);
      unknowns.push_back(full.DelayedBackgroundOffset() + m * l * l + s * l + o);
    }
  }
  return unknowns;
}

// Index of channel c among a shape's free entries (all but the reference's).
int FreeIndex(int c, int reference) { return c - (c > reference ? 1 : 0); }

// q_m(f_k) = Σ_j κ_j (f_kj / f_high)^(2m + 1) over bin k's kernel points: the odd
// background terms of eq. 6.22.
std::vector<std::vector<double>> OddPowers(const CrossSpectrum& spectrum, int terms) {
  const int bins = static_cast<int>(spectrum.frequencies.size());
  const int half_width = static_cast<int>(spectrum.kernel.size()) / 2;
  std::vector<std::vector<double>> powers(bins, std::vector<double>(terms));
  for (int k = 0; k < bins; ++k) {
    for (size_t i = 0; i < spectrum.kernel.size(); ++i) {
      const double x = (spectrum.frequencies[k] +
                        (static_cast<int>(i) - half_width) * 0.5 * spectrum.bin_width()) /
                       spectrum.frequencies.back();
      for (int m = 0; m < terms; ++m)
        powers[k][m] += spectrum.kernel[i] * std::pow(x, 2 * m + 1);
    }
  }
  return powers;
}

// The shapes of modes fitted on some channels at every channel of the spectrum
// (eq. 6.22): the poles, the fitted channels' shapes and participations held, S_os is
// linear in another channel o's unknowns, solved by least squares on the cross-spectra
// Ŝ_os, each entry weighted by 1 / sqrt(Ŝ_oo Ŝ_ss), their covariance the residuals'
// variance times (JᵀJ)⁻¹. Each shape's σ then counts both parts (their correlation left
// out).
class ShapeExtension {
 public:
  // `fit` of the model `sub` on `channels`.
  ShapeExtension(const CrossSpectrum& spectrum, const std::vector<int>& channels,
                 const ModalRefinementOptions& options,
                 const internal::ModalSpectrumModel& sub, const Fit& fit)
      : spectrum_(spectrum),
        channels_(channels),
        sub_(sub),
        fit_(fit),
        terms_(options.background_terms),
        references_(FullReferences(fit, channels)),
        residual_(internal::ModalSpectrumModel(
                      static_cast<int>(spectrum.matrices[0].rows()),
                      spectrum.sample_rate_hz, references_, terms_,
                      spectrum.frequencies.back(), options.input_delay_s, false),
                  spectrum),
        theta_(Embedded(sub, fit.theta, fit.references, channels, residual_.model(),
                        terms_)),
        expected_(residual_.bins()),
        derivatives_(residual_.bins()),
        odd_powers_(OddPowers(spectrum, terms_)) {
    for (int k = 0; k < residual_.bins(); ++k)
      residual_.Expected(theta_.data(), k, &expected_[k], &derivatives_[k]);
  }

  // Sets each of `modes`' shape at every channel and its σ, given the fit's covariance
  // from Covariance (mode r's f at row `stride` r).
  void Apply(const Eigen::MatrixXd& covariance, int stride,
             std::vector<IdentifiedMode>* modes) {
    shape_covariance_ = FittedShapeCovariance(covariance, stride);
    for (int o = 0; o < l(); ++o) {
      if (!std::binary_search(channels_.begin(), channels_.end(), o)) ExtendChannel(o);
    }
    for (int r = 0; r < sub_.modes(); ++r) {
      IdentifiedMode& m = (*modes)[r];
      const Eigen::VectorXcd phi = full().Shape(theta_.data(), r);
      m.shape_std = ShapeStd(phi, references_[r], shape_covariance_[r]);
      Eigen::Index largest = 0;
      phi.cwiseAbs().maxCoeff(&largest);
      m.shape = phi / phi(largest);
      m.mpc = ModalPhaseCollinearity(m.shape);
      m.mpd = MeanPhaseDeviation(m.shape);
    }
  }

 private:
  static std::vector<int> FullReferences(const Fit& fit,
                                         const std::vector<int>& channels) {
    std::vector<int> references;
    for (int r : fit.references) references.push_back(channels[r]);
    return references;
  }

  int l() const { return full().channels(); }
  const internal::ModalSpectrumModel& full() const { return residual_.model(); }

  // The covariance of each mode's 2(l - 1) free shape entries by the full model's
  // index, the fitted channels' blocks filled from the fit's.
  std::vector<Eigen::MatrixXd> FittedShapeCovariance(const Eigen::MatrixXd& covariance,
                                                     int stride) const {
    std::vector<Eigen::MatrixXd> out(sub_.modes(),
                                     Eigen::MatrixXd::Zero(2 * l() - 2, 2 * l() - 2));
    const int ls = sub_.channels();
    for (int r = 0; r < sub_.modes(); ++r) {
      const int own = fit_.references[r];
      for (int a = 0; a < ls; ++a) {
        for (int b = 0; b < ls; ++b) {
          if (a == own || b == own) continue;
          const int fa = FreeIndex(channels_[a], references_[r]);
          const int fb = FreeIndex(channels_[b], references_[r]);
          out[r].block<2, 2>(2 * fa, 2 * fb) =
              covariance.block<2, 2>(stride * r + 2 + 2 * FreeIndex(a, own),
                                     stride * r + 2 + 2 * FreeIndex(b, own));
        }
      }
    }
    return out;
  }

  // Channel o's unknowns (the model's own, and odd terms i q_m(f) c_(o,s,m): the
  // quadrature part of the tails between channels of different kinds, which Λ_m cannot
  // hold) from its cross-spectra with the fitted channels, into θ and the covariance.
  void ExtendChannel(int o) {
    const std::vector<int> unknowns =
        UnknownsOf(o, full(), channels_, references_, terms_);
    const int ls = static_cast<int>(channels_.size()), bins = residual_.bins();
    const int p = static_cast<int>(unknowns.size()), n = 2 * ls * bins;
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(n, p + ls * terms_);
    Eigen::VectorXd y(n);
    for (int k = 0, row = 0; k < bins; ++k) {
      const Eigen::MatrixXcd& measured = spectrum_.matrices[k];
      for (int si = 0; si < ls; ++si, row += 2) {
        const int s = channels_[si];
        const double weight =
            1 /
            std::sqrt(std::max(measured(o, o).real() * measured(s, s).real(), 1e-300));
        const std::complex<double> misfit =
            weight * (measured(o, s) - expected_[k](o, s));
        y(row) = misfit.real();
        y(row + 1) = misfit.imag();
        for (int a = 0; a < p; ++a) {
          const std::complex<double> d =
              weight * derivatives_[k](o, unknowns[a] * l() + s);
          j(row, a) = d.real();
          j(row + 1, a) = d.imag();
        }
        for (int m = 0; m < terms_; ++m)
          j(row + 1, p + si * terms_ + m) = weight * odd_powers_[k][m];
      }
    }
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> solver(j);
    const Eigen::VectorXd x = solver.solve(y);
    for (int a = 0; a < p; ++a) theta_[unknowns[a]] += x(a);
    const double variance = (y - j * x).squaredNorm() / std::max(1, n - p);
    const Eigen::MatrixXd inverse =
        solver.pseudoInverse() * solver.pseudoInverse().transpose() * variance;
    const int per_mode = full().parameters_per_mode() / l();  // 4, or 8 with the delay
    for (size_t r = 0; r < shape_covariance_.size(); ++r) {
      const int f = FreeIndex(o, references_[r]);
      shape_covariance_[r].block<2, 2>(2 * f, 2 * f) =
          inverse.block<2, 2>(per_mode * r, per_mode * r);
    }
  }

  const CrossSpectrum& spectrum_;
  const std::vector<int>& channels_;
  const internal::ModalSpectrumModel& sub_;  // the fitted channels' model
  const Fit& fit_;
  const int terms_;
  const std::vector<int> references_;  // of each mode, among all channels
  const internal::ModalSpectrumResidual residual_;
  std::vector<double> theta_;  // of the full model
  std::vector<Eigen::MatrixXcd> expected_, derivatives_;
  const std::vector<std::vector<double>> odd_powers_;
  std::vector<Eigen::MatrixXd> shape_covariance_;
};

}  // namespace

bool ModalRefinementOptions::IsValid(std::string* error) const {
  if (two_track_inputs && project_linear_unknowns) {
    if (error != nullptr) {
      *error =
          "the two tracks' inputs (eq. 6.21) are not linear unknowns: not with variable "
          "projection";
    }
    return false;
  }
  std::vector<int> sorted = channels;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end() ||
      (!sorted.empty() && sorted.front() < 0) || (!sorted.empty() && two_track_inputs)) {
    if (error != nullptr) {
      *error =
          "the fitted channels must be distinct indices, and not with the two tracks' "
          "inputs (eq. 6.21)";
    }
    return false;
  }
  if (segment_s > 0 && band_low_hz >= 0 && band_high_hz > band_low_hz &&
      background_terms >= 1 && reweightings >= 1 && max_iterations >= 1 &&
      input_delay_s >= 0 && input_delay_s < 10) {
    return true;
  }
  if (error != nullptr) {
    *error = fmt::format(
        "refinement segment ({:g} s) must be > 0, band {:g}-{:g} Hz a band (low >= 0), "
        "background terms ({}), reweightings ({}) and iterations ({}) >= 1, input delay "
        "({:g} s) in [0, 10)",
        segment_s, band_low_hz, band_high_hz, background_terms, reweightings,
        max_iterations, input_delay_s);
  }
  return false;
}

CrossSpectrumEstimator RefinementSpectrumEstimator(
    int channels, double sample_rate_hz, double low,
    const ModalRefinementOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("modal refinement options: " + error);
  if (!(options.band_high_hz > low && options.band_high_hz < 0.5 * sample_rate_hz)) {
    ThrowBadInput(fmt::format(
        "the refined band {:g}-{:g} Hz must be a band below the Nyquist frequency "
        "{:g} Hz",
        low, options.band_high_hz, 0.5 * sample_rate_hz));
  }
  const int segment = FastSegment(options.segment_s, sample_rate_hz);
  return CrossSpectrumEstimator(channels, sample_rate_hz, segment, low,
                                options.band_high_hz);
}

ModalRefinementSummary RefineModes(const CrossSpectrum& spectrum,
                                   const ModalRefinementOptions& options,
                                   std::vector<IdentifiedMode>* modes,
                                   const RefinementStarts& starts) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("modal refinement options: " + error);
  ModalRefinementSummary summary;
  summary.band_low_hz = options.band_low_hz > 0 || spectrum.frequencies.empty()
                            ? options.band_low_hz
                            : spectrum.frequencies.front();
  summary.band_high_hz = options.band_high_hz;
  if (modes->empty() && starts.candidates.empty() && starts.predicted.empty()) {
    summary.message = "no modes to refine";
    return summary;
  }
  const int l =
      spectrum.matrices.empty() ? 0 : static_cast<int>(spectrum.matrices[0].rows());
  const std::vector<IdentifiedMode>* lists[] = {modes, &starts.candidates,
                                                &starts.predicted};
  for (const auto* list : lists) {
    for (const IdentifiedMode& m : *list) {
      if (m.shape.size() != l) {
        ThrowBadInput(fmt::format(
            "the spectrum for the refinement has {} channels, a mode's shape {}", l,
            m.shape.size()));
      }
    }
  }
  const std::vector<int> fitted_channels = FittedChannels(options, l);
  if (!fitted_channels.empty() && fitted_channels.back() >= l) {
    ThrowBadInput(fmt::format("the refinement's fitted channel {} is not one of the {}",
                              fitted_channels.back(), l));
  }
  const int ls = static_cast<int>(fitted_channels.size());
  const bool subset = ls < l;
  const CrossSpectrum restricted =
      subset ? Restricted(spectrum, fitted_channels) : CrossSpectrum{};
  const CrossSpectrum& fitted_spectrum = subset ? restricted : spectrum;
  auto on_fitted = [&](const std::vector<IdentifiedMode>& list) {
    return subset ? Restricted(list, fitted_channels) : list;
  };
  if (spectrum.segments < kMinSegments) {
    summary.message = fmt::format(
        "the record holds {} Welch segments, fewer than the {} the refinement needs",
        spectrum.segments, kMinSegments);
    return summary;
  }
  const double low = spectrum.frequencies.front(), high = spectrum.frequencies.back();
  auto in_band = [&](const IdentifiedMode& m) {
    return m.frequency_hz >= low && m.frequency_hz <= high;
  };
  std::vector<IdentifiedMode> inside, outside, proposed, predicted;
  for (const IdentifiedMode& m : *modes) (in_band(m) ? inside : outside).push_back(m);
  std::copy_if(starts.candidates.begin(), starts.candidates.end(),
               std::back_inserter(proposed), in_band);
  std::copy_if(starts.predicted.begin(), starts.predicted.end(),
               std::back_inserter(predicted), in_band);
  inside = on_fitted(inside);
  proposed = on_fitted(proposed);
  predicted = on_fitted(predicted);
  Fit fit;
  bool fitted =
      RefineFrom(fitted_spectrum, options, inside, proposed, &inside, &fit, &summary);
  // A second start from the model's modes (eq. 6.18): Whittle's deviance has local
  // minima, and the likelihood chooses between the two fits.
  if (!predicted.empty()) {
    ModalRefinementSummary second;
    second.band_low_hz = summary.band_low_hz;
    second.band_high_hz = summary.band_high_hz;
    std::vector<IdentifiedMode> refined;
    Fit other;
    if (RefineFrom(fitted_spectrum, options, predicted, {}, &refined, &other, &second) &&
        (!fitted || Preferred(other, refined.size(), fit, inside.size(),
                              UnknownsPerMode(options, ls)))) {
      second.iterations += summary.iterations;
      second.model_start = true;
      summary = std::move(second);
      inside = std::move(refined);
      fit = std::move(other);
      fitted = true;
    } else {
      summary.iterations += second.iterations;
      if (!fitted) {
        summary.message += (summary.message.empty() ? "" : "; ") +
                           std::string("from the model's modes: ") + second.message;
      }
    }
  }
  if (!fitted) return summary;
  // The covariance of the kept fit only; the tests' refits need their deviance alone.
  internal::ModalSpectrumResidual residual =
      ResidualFor(fitted_spectrum, options, fit.references);
  const bool project = options.project_linear_unknowns;
  const Eigen::MatrixXd covariance = Covariance(&residual, fit.theta, project);
  const int stride = project ? 2 * ls : residual.model().parameters_per_mode();
  Report(residual.model(), fit.theta, covariance, stride, fit.references, &inside);
  if (subset) {
    ShapeExtension(spectrum, fitted_channels, options, residual.model(), fit)
        .Apply(covariance, stride, &inside);
  }
  summary.modes = static_cast<int>(inside.size());
  summary.channels = ls;
  summary.converged = fit.converged;
  summary.deviance = fit.deviance;
  *modes = std::move(outside);
  modes->insert(modes->end(), inside.begin(), inside.end());
  std::sort(modes->begin(), modes->end(),
            [](const IdentifiedMode& a, const IdentifiedMode& b) {
              return a.frequency_hz < b.frequency_hz;
            });
  summary.projected = options.project_linear_unknowns;
  summary.two_tracks = TwoTracks(options);
  summary.refined = true;
  return summary;
}

}  // namespace suspcal
