#include "suspcal/monitor/change_location.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <utility>

#include "internal/parallel.h"
#include "monitor/internal/location_statistics.h"
#include "monitor/internal/model_hankel.h"
#include "suspcal/error.h"
#include "suspcal/monitor/distributions.h"
#include "suspcal/vehicle/parameters.h"

namespace suspcal {
namespace {

using internal::CheckModelInputs;
using internal::RoadAt;

// The changes ln(1 + change) of one part on which ChangeModel holds the model's
// subspace: -2.3 (-90 %) to 0.4 (+49 %) in steps of 0.1 (eq. 9.8).
std::vector<double> LogChangeGrid() {
  std::vector<double> grid;
  for (int k = -23; k <= 4; ++k) grid.push_back(0.1 * k);
  return grid;
}

bool SameGeometry(const MonitorReference& reference, const ChangeModel& model) {
  return reference.block_rows == model.block_rows &&
         reference.first_lag == model.first_lag &&
         reference.sample_rate_hz == model.sample_rate_hz &&
         reference.recording_rate_hz == model.recording_rate_hz &&
         reference.band_low_hz == model.band_low_hz &&
         reference.band_high_hz == model.band_high_hz &&
         static_cast<int>(reference.channels.size()) == model.channels &&
         reference.subspace.cols() == model.order;
}

// The model's residual d_j(δ_k) = vec(S' (P(δ_k) - P(0)) U1) of eq. 9.7 for `part` at
// the grid's node k, S'U1-sized.
Eigen::VectorXd CurvePoint(const MonitorReference& reference, const ChangeModel& model,
                           int part, int node) {
  const Eigen::MatrixXd dz = reference.null_space.transpose() *
                             (model.projectors[part][node] - model.nominal) *
                             reference.subspace;
  return Eigen::Map<const Eigen::VectorXd>(dz.data(), dz.size());
}

// The location tests' problem in whitened coordinates (Σ = L L'): z = L^-1 zeta and
// each part's curve L^-1 d_j(δ_k) of eq. 9.7, one S'U1-sized column per grid node.
struct WhitenedLocation {
  Eigen::VectorXd z;
  std::vector<Eigen::MatrixXd> curves;
  int zero = 0;  // the grid's node of no change
};

WhitenedLocation Whiten(const MonitorReference& reference, const MonitorResult& result,
                        const ChangeModel& model) {
  const Eigen::LLT<Eigen::MatrixXd> llt(result.covariance);
  if (llt.info() != Eigen::Success) {
    ThrowComputation(fmt::format(
        "the test's covariance against the reference {} is not positive definite: no "
        "location test",
        reference.source));
  }
  const std::vector<double>& grid = model.log_changes;
  WhitenedLocation w;
  w.zero = static_cast<int>(std::find(grid.begin(), grid.end(), 0.0) - grid.begin());
  if (w.zero == 0 || w.zero + 1 >= static_cast<int>(grid.size())) {
    ThrowBadInput("the change model's grid has no node on each side of no change");
  }
  w.z = llt.matrixL().solve(result.residual);
  const int nodes = static_cast<int>(grid.size());
  for (size_t j = 0; j < model.parts.size(); ++j) {
    Eigen::MatrixXd d(w.z.size(), nodes);
    for (int k = 0; k < nodes; ++k) d.col(k) = CurvePoint(reference, model, j, k);
    w.curves.push_back(llt.matrixL().solve(d));
  }
  return w;
}

// The point of the piecewise-linear curve c (columns at the grid's nodes) nearest to
// r; writes its δ.
Eigen::VectorXd NearestOnCurve(const Eigen::VectorXd& r, const Eigen::MatrixXd& c,
                               const std::vector<double>& grid, double* delta) {
  double best = std::numeric_limits<double>::infinity();
  Eigen::VectorXd point;
  for (Eigen::Index k = 0; k + 1 < c.cols(); ++k) {
    const Eigen::VectorXd step = c.col(k + 1) - c.col(k), from = r - c.col(k);
    const double length = step.squaredNorm();
    const double t = length > 0 ? std::clamp(step.dot(from) / length, 0.0, 1.0) : 0.0;
    const double q = (from - t * step).squaredNorm();
    if (q < best) {
      best = q;
      point = c.col(k) + t * step;
      *delta = grid[k] + t * (grid[k + 1] - grid[k]);
    }
  }
  return point;
}

// Coordinate descent on |z - Σ_j c_j(δ_j)|² over the parts marked free, from the
// changes and curve points given (the others stay), until a sweep lowers it by less
// than 1e-12 of it or after kMaxSweeps; returns the minimum.
constexpr int kMaxSweeps = 500;
double FitAlongCurves(const Eigen::VectorXd& z, const std::vector<Eigen::MatrixXd>& c,
                      const std::vector<double>& grid, const std::vector<bool>& free,
                      std::vector<double>* delta, std::vector<Eigen::VectorXd>* points) {
  Eigen::VectorXd left = z;
  for (const Eigen::VectorXd& p : *points) left -= p;
  double previous = left.squaredNorm();
  for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
    for (size_t j = 0; j < c.size(); ++j) {
      if (!free[j]) continue;
      left += (*points)[j];
      (*points)[j] = NearestOnCurve(left, c[j], grid, &(*delta)[j]);
      left -= (*points)[j];
    }
    const double now = left.squaredNorm();
    if (previous - now <= 1e-12 * (1 + now)) return now;
    previous = now;
  }
  return previous;
}

// eq. 9.8 for every part: |z|² less what is left of it at the part's best point on its
// curve.
std::vector<PartSensitivity> SensitivityTests(const WhitenedLocation& w,
                                              const ChangeModel& model) {
  std::vector<PartSensitivity> parts;
  for (size_t j = 0; j < w.curves.size(); ++j) {
    double log_change = 0;
    const Eigen::VectorXd point =
        NearestOnCurve(w.z, w.curves[j], model.log_changes, &log_change);
    PartSensitivity part;
    part.part = model.parts[j];
    part.chi2 = std::max(0.0, w.z.squaredNorm() - (w.z - point).squaredNorm());
    part.change = std::expm1(log_change);
    parts.push_back(part);
  }
  return parts;
}

// Below this share of its information that the others cannot mimic (eq. 9.10b), a part
// is taken as inseparable from them: its statistic would be rounding.
constexpr double kMinSeparability = 1e-6;

// Each part's separability F*_jj / F_jj (eq. 9.10b) from the whitened sensitivities
// a_j = L^-1 d_j'(0), central differences over the grid's nodes next to 0 (δ = ±0.1):
// |a*_j|² / |a_j|², a*_j = a_j - A_-j A_-j^+ a_j the part of a_j that the other
// columns cannot reproduce.
std::vector<double> Separabilities(const std::vector<Eigen::MatrixXd>& c,
                                   const std::vector<double>& grid, int zero) {
  const Eigen::Index n = static_cast<Eigen::Index>(c.size());
  Eigen::MatrixXd a(c[0].rows(), n);
  for (Eigen::Index j = 0; j < n; ++j) {
    a.col(j) =
        (c[j].col(zero + 1) - c[j].col(zero - 1)) / (grid[zero + 1] - grid[zero - 1]);
  }
  std::vector<double> separability;
  for (Eigen::Index j = 0; j < n; ++j) {
    Eigen::MatrixXd others(a.rows(), n - 1);
    others << a.leftCols(j), a.rightCols(n - 1 - j);
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(others);
    const double own = (a.col(j) - others * cod.solve(a.col(j))).squaredNorm();
    const double whole = a.col(j).squaredNorm();
    separability.push_back(whole > 0 ? std::min(1.0, own / whole) : 0.0);
  }
  return separability;
}

// eq. 9.10 for every part: what the other parts' changes along their curves leave of
// |z|², less what they and part j's leave, the second fit started from the first.
std::vector<PartSensitivity> MinMaxTests(const WhitenedLocation& w,
                                         const ChangeModel& model) {
  const std::vector<Eigen::MatrixXd>& c = w.curves;
  const std::vector<double>& grid = model.log_changes;
  const std::vector<double> separability = Separabilities(c, grid, w.zero);
  std::vector<PartSensitivity> parts;
  for (size_t j = 0; j < c.size(); ++j) {
    PartSensitivity part;
    part.part = model.parts[j];
    part.separability = separability[j];
    if (part.separability > kMinSeparability) {
      // From no change, where every curve is at zero.
      std::vector<double> delta(c.size(), 0.0);
      std::vector<Eigen::VectorXd> points(c.size(), Eigen::VectorXd::Zero(w.z.size()));
      std::vector<bool> free(c.size(), true);
      free[j] = false;
      const double without = FitAlongCurves(w.z, c, grid, free, &delta, &points);
      free[j] = true;
      const double with = FitAlongCurves(w.z, c, grid, free, &delta, &points);
      part.chi2 = std::max(0.0, without - with);
      part.change = std::expm1(delta[j]);
    }
    parts.push_back(part);
  }
  return parts;
}

void CheckResultOf(const MonitorReference& reference, const MonitorResult& result) {
  const Eigen::Index p = reference.null_space.cols() * reference.subspace.cols();
  if (result.residual.size() != p || result.covariance.rows() != p ||
      result.covariance.cols() != p) {
    ThrowBadInput(
        fmt::format("the test result has {} residuals, the reference {} gives "
                    "{}: it is not a result of this reference",
                    result.residual.size(), reference.source, p));
  }
}

}  // namespace

ChangeModel MakeChangeModel(const MonitorReference& reference, const Vehicle& nominal,
                            const SensorLayout& layout, double speed) {
  CheckModelInputs(reference, nominal, layout);
  const RoadOptions road = RoadAt(speed);
  ChangeModel model;
  model.speed_m_s = speed;
  model.sample_rate_hz = reference.sample_rate_hz;
  model.recording_rate_hz = reference.recording_rate_hz;
  model.band_low_hz = reference.band_low_hz;
  model.band_high_hz = reference.band_high_hz;
  model.block_rows = reference.block_rows;
  model.first_lag = reference.first_lag;
  model.channels = layout.size();
  model.order = static_cast<int>(reference.subspace.cols());
  model.nominal = internal::ModelProjector(nominal, layout, road, reference, model.order);
  model.log_changes = LogChangeGrid();
  const int nodes = static_cast<int>(model.log_changes.size());
  std::vector<FreeParameter> parts;
  for (bool damper : {false, true}) {
    for (Corner c : kAllCorners) {
      parts.push_back(
          {damper ? ParameterKind::kDamperCoefficient : ParameterKind::kSpringStiffness,
           c});
      model.parts.push_back(parts.back().Name());
    }
  }
  model.projectors.assign(parts.size(), std::vector<Eigen::MatrixXd>(nodes));
  internal::ParallelFor(static_cast<int>(parts.size()) * nodes, [&](int task) {
    const FreeParameter& part = parts[task / nodes];
    const double delta = model.log_changes[task % nodes];
    Vehicle v = nominal;
    part.Set(part.Get(nominal) * std::exp(delta), &v);
    model.projectors[task / nodes][task % nodes] =
        delta == 0 ? model.nominal
                   : internal::ModelProjector(v, layout, road, reference, model.order);
  });
  return model;
}

ChangeLocation LocateChange(const MonitorReference& reference,
                            const MonitorResult& result, const ChangeModel& model,
                            LocationTest test, AlarmSide side) {
  ChangeLocation location;
  location.test = test;
  location.side = side;
  location.parts = internal::LocationStatistics(reference, result, model, test);
  // The min-max test fits the other parts' directions too (eq. 9.14).
  const int parts = static_cast<int>(location.parts.size());
  const int free_directions =
      test == LocationTest::kMinMax ? std::min(parts - 1, result.dof - 1) : 0;
  for (PartSensitivity& part : location.parts) {
    part.p_value =
        LocationPValue(part.chi2, result.dof, result.covariance_dof, free_directions);
  }
  location.threshold =
      DirectionalThreshold(result.dof, result.covariance_dof, result.false_alarm, parts,
                           side, free_directions);
  // The parts come by decreasing chi2: the first of the side's is its largest.
  const auto first = std::find_if(location.parts.begin(), location.parts.end(),
                                  [side](const PartSensitivity& p) {
                                    return side == AlarmSide::kEither || p.change < 0;
                                  });
  location.alarm = first != location.parts.end() && first->chi2 > location.threshold;
  if (location.alarm) {
    location.points_to = first->part;
  } else if (result.alarm) {
    location.points_to = location.parts.front().part;
  }
  return location;
}

ChangeLocation LocateChange(const MonitorReference& reference,
                            const MonitorResult& result, const Vehicle& nominal,
                            const SensorLayout& layout, double speed, LocationTest test,
                            AlarmSide side) {
  CheckResultOf(reference, result);
  return LocateChange(reference, result,
                      MakeChangeModel(reference, nominal, layout, speed), test, side);
}

const char* AlarmSideName(AlarmSide side) {
  return side == AlarmSide::kLoss ? "loss" : "either";
}

bool ParseAlarmSide(const std::string& name, AlarmSide* side) {
  for (AlarmSide s : {AlarmSide::kLoss, AlarmSide::kEither}) {
    if (name == AlarmSideName(s)) {
      *side = s;
      return true;
    }
  }
  return false;
}

namespace internal {

std::vector<PartSensitivity> LocationStatistics(const MonitorReference& reference,
                                                const MonitorResult& result,
                                                const ChangeModel& model,
                                                LocationTest test) {
  if (!SameGeometry(reference, model)) {
    ThrowBadInput(fmt::format(
        "the change model was made for another band or Hankel geometry than the "
        "reference {}",
        reference.source));
  }
  CheckResultOf(reference, result);
  const WhitenedLocation w = Whiten(reference, result, model);
  std::vector<PartSensitivity> parts =
      test == LocationTest::kMinMax ? MinMaxTests(w, model) : SensitivityTests(w, model);
  std::sort(
      parts.begin(), parts.end(),
      [](const PartSensitivity& a, const PartSensitivity& b) { return a.chi2 > b.chi2; });
  return parts;
}

}  // namespace internal
}  // namespace suspcal
