#include "suspcal/calibration/speed_stretches.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "internal/statistics.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/parameters.h"

namespace suspcal {
namespace {

// The vehicle value of `name` ("FL.spring_stiffness", "front.tyre_stiffness", ...).
FreeParameter ParameterNamed(const std::string& name) {
  std::vector<FreeParameter> all;
  for (ParameterKind kind : {ParameterKind::kSpringStiffness, ParameterKind::kDamperCoefficient,
                             ParameterKind::kUnsprungMass}) {
    for (Corner c : kAllCorners) all.push_back({kind, c});
  }
  all.push_back({ParameterKind::kTyreStiffness, Corner::kFL});
  all.push_back({ParameterKind::kTyreStiffness, Corner::kRL});
  for (ParameterKind kind : {ParameterKind::kSprungMass, ParameterKind::kPitchInertia,
                             ParameterKind::kRollInertia}) {
    all.push_back({kind, Corner::kFL});
  }
  for (const FreeParameter& p : all) {
    if (p.Name() == name) return p;
  }
  ThrowBadInput(fmt::format("no vehicle value is called {}", name));
}

// The covariance of ln(value) of a fit's parameters.
Eigen::MatrixXd LogCovariance(const CalibrationSummary& fit) {
  const int n = static_cast<int>(fit.parameters.size());
  Eigen::VectorXd std(n);
  for (int k = 0; k < n; ++k) std(k) = fit.parameters[k].log_std;
  return std.asDiagonal() * fit.correlation * std.asDiagonal();
}

// The pseudo-inverse of a symmetric positive semi-definite matrix, and its rank: a
// direction a fit leaves undetermined carries no information.
Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& a, int* rank) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(a);
  const Eigen::VectorXd& values = eigen.eigenvalues();
  constexpr double kRankTolerance = 1e-12;
  Eigen::MatrixXd inverse = Eigen::MatrixXd::Zero(a.rows(), a.cols());
  *rank = 0;
  for (Eigen::Index k = 0; k < values.size(); ++k) {
    if (!(values(k) > kRankTolerance * values.maxCoeff())) continue;
    inverse += eigen.eigenvectors().col(k) * eigen.eigenvectors().col(k).transpose() /
               values(k);
    ++*rank;
  }
  return inverse;
}

}  // namespace

std::vector<SampleRange> SpeedGroup::Outside(
    std::int64_t record_samples, const std::vector<SampleRange>& excluded) const {
  std::vector<SampleRange> out = excluded;
  std::int64_t at = 0;
  for (const SampleRange& r : samples) {
    if (r.first > at) out.push_back({at, r.first});
    at = std::max(at, r.end);
  }
  if (at < record_samples) out.push_back({at, record_samples});
  std::sort(out.begin(), out.end(),
            [](const SampleRange& a, const SampleRange& b) { return a.first < b.first; });
  return MergeRanges(out);
}

std::vector<SpeedGroup> GroupBySpeed(const SpeedColumn& speed, double tolerance,
                                     double sample_rate_hz) {
  std::vector<SpeedStretch> sorted = speed.stretches;
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) {
    return a.speed_m_s < b.speed_m_s;
  });
  std::vector<SpeedGroup> groups;
  double slowest = -1, weighted = 0;
  for (const SpeedStretch& s : sorted) {
    const bool standing = s.speed_m_s == 0;
    const bool joins = !groups.empty() && (standing ? slowest == 0
                                                    : slowest > 0 &&
                                                          s.speed_m_s <=
                                                              (1 + tolerance) * slowest);
    if (!joins) {
      groups.emplace_back();
      slowest = s.speed_m_s;
      weighted = 0;
    }
    SpeedGroup& g = groups.back();
    const double length = (s.samples.end - s.samples.first) / sample_rate_hz;
    g.samples.push_back(s.samples);
    g.duration_s += length;
    ++g.stretches;
    weighted += length * s.speed_m_s;
    g.speed_m_s = weighted / g.duration_s;
  }
  for (SpeedGroup& g : groups) {
    std::sort(g.samples.begin(), g.samples.end(),
              [](const SampleRange& a, const SampleRange& b) { return a.first < b.first; });
  }
  return groups;
}

CalibrationSummary CombineSpeedFits(const Vehicle& nominal,
                                    const std::vector<SpeedGroup>& groups,
                                    const std::vector<CalibrationSummary>& fits,
                                    const SpectralCalibrationOptions& options) {
  if (fits.empty() || fits.size() != groups.size()) {
    ThrowBadInput("combining the fits at each speed needs one fit per group of stretches");
  }
  const int n = static_cast<int>(fits[0].parameters.size());
  for (const CalibrationSummary& fit : fits) {
    bool same = static_cast<int>(fit.parameters.size()) == n;
    for (int k = 0; same && k < n; ++k)
      same = fit.parameters[k].name == fits[0].parameters[k].name;
    if (!same) ThrowBadInput("the fits at each speed free different vehicle values");
  }
  // Eq. 11.17: x = (Σ I_g)⁺ Σ I_g x_g in ln(value / nominal), I_g = C_g⁺.
  Eigen::MatrixXd information = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd weighted = Eigen::VectorXd::Zero(n);
  std::vector<Eigen::VectorXd> x(fits.size(), Eigen::VectorXd(n));
  std::vector<Eigen::MatrixXd> info(fits.size());
  int ranks = 0;
  for (size_t g = 0; g < fits.size(); ++g) {
    for (int k = 0; k < n; ++k) {
      const ParameterEstimate& p = fits[g].parameters[k];
      x[g](k) = std::log(p.value / p.nominal);
    }
    int rank = 0;
    info[g] = PseudoInverse(LogCovariance(fits[g]), &rank);
    ranks += rank;
    information += info[g];
    weighted += info[g] * x[g];
  }
  int rank = 0;
  const Eigen::MatrixXd covariance = PseudoInverse(information, &rank);
  const Eigen::VectorXd combined = covariance * weighted;
  // Eq. 11.18: Σ_g (x_g - x)ᵀ I_g (x_g - x), χ² with Σ rank I_g - rank Σ I_g degrees of
  // freedom for one car seen at every speed.
  double disagreement = 0;
  for (size_t g = 0; g < fits.size(); ++g)
    disagreement += (x[g] - combined).dot(info[g] * (x[g] - combined));
  const int dof = ranks - rank;

  const auto longest = std::max_element(groups.begin(), groups.end(),
                                        [](const SpeedGroup& a, const SpeedGroup& b) {
                                          return a.duration_s < b.duration_s;
                                        }) -
                       groups.begin();
  CalibrationSummary out = fits[longest];
  out.ambiguities.clear();
  out.road_delay.reset();
  out.road_delay_spread.reset();
  out.fitted = nominal;
  out.cost = out.record_duration_s = 0;
  out.residuals = out.iterations = out.reweightings = out.spectrum_segments = 0;
  out.covariance_scale = 1;
  out.adequacy.findings.clear();
  out.adequacy.converged = true;
  out.adequacy.mismatch = 0;
  for (int k = 0; k < n; ++k) {
    ParameterEstimate& p = out.parameters[k];
    p.value = p.nominal * std::exp(combined(k));
    p.log_std = std::sqrt(std::max(0.0, covariance(k, k)));
    p.std_dev = p.value * p.log_std;
    p.at_bound = p.at_lower_bound = false;
    for (const CalibrationSummary& fit : fits) {
      p.at_bound = p.at_bound || fit.parameters[k].at_bound;
      p.at_lower_bound = p.at_lower_bound || fit.parameters[k].at_lower_bound;
    }
    p.determined = !p.at_bound && p.log_std > 0 && p.log_std <= options.max_determined_log_std;
    ParameterNamed(p.name).Set(p.value, &out.fitted);
  }
  const Eigen::VectorXd std = covariance.diagonal().cwiseMax(0).cwiseSqrt();
  out.correlation = covariance.cwiseQuotient(std * std.transpose());
  for (int k = 0; k < n; ++k) {
    if (!(std(k) > 0)) out.correlation.row(k).setZero(), out.correlation.col(k).setZero();
    out.correlation(k, k) = 1;
  }
  for (size_t g = 0; g < fits.size(); ++g) {
    const CalibrationSummary& fit = fits[g];
    out.cost += fit.cost;
    out.residuals += fit.residuals;
    out.iterations += fit.iterations;
    out.reweightings += fit.reweightings;
    out.record_duration_s += fit.record_duration_s;
    out.spectrum_segments += fit.spectrum_segments;
    out.covariance_scale = std::max(out.covariance_scale, fit.covariance_scale);
    out.adequacy.converged = out.adequacy.converged && fit.adequacy.converged;
    if (fit.adequacy.mismatch > out.adequacy.mismatch) {
      out.adequacy.mismatch = fit.adequacy.mismatch;
      out.adequacy.mismatch_limit = fit.adequacy.mismatch_limit;
    }
    for (const AdequacyFinding& f : fit.adequacy.findings) {
      out.adequacy.findings.push_back(
          {f.reason, fmt::format("at {:.3g} m/s: {}", groups[g].speed_m_s, f.message)});
    }
    SpeedFit speed;
    speed.speed_m_s = groups[g].speed_m_s;
    speed.duration_s = groups[g].duration_s;
    speed.stretches = groups[g].stretches;
    speed.road_delay = fit.road_delay;
    speed.mismatch = fit.adequacy.mismatch;
    speed.adequate = fit.adequacy.adequate();
    out.speeds.push_back(speed);
  }
  if (dof > 0 && internal::ChiSquareUpperTail(disagreement, dof) <
                     options.adequacy.false_rejection) {
    out.adequacy.findings.push_back(
        {"speed_disagreement",
         fmt::format("the fits at {} speeds disagree beyond their sigmas (chi² {:.1f} for {} "
                     "degrees of freedom): the car changed over the record, or the model "
                     "misses it at some speed",
                     fits.size(), disagreement, dof)});
  }
  return out;
}

}  // namespace suspcal
