#include "suspcal/vehicle/mode_pairing.h"

#include <Eigen/QR>
#include <cmath>
#include <utility>

#include "suspcal/vehicle/modal.h"
#include "vehicle/internal/assignment.h"

namespace suspcal {
namespace {

// Ratio of the mode's amplitude at the left wheel of an axle to that at the right: of
// the wheels' own accelerometers when both have one, else of the body's accelerometers
// nearest them (1 without accelerometers).
double LeftRightRatio(const Vehicle& vehicle, const SensorLayout& layout,
                      const Eigen::VectorXcd& shape, Corner left, Corner right) {
  auto on_wheel = [&](Corner c) {
    for (int s = 0; s < layout.size(); ++s) {
      const Sensor& sensor = layout.sensors[s];
      if (sensor.kind == SensorKind::kWheelAcceleration && sensor.corner == c) return s;
    }
    return -1;
  };
  if (on_wheel(left) >= 0 && on_wheel(right) >= 0)
    return std::abs(shape(on_wheel(left))) / std::abs(shape(on_wheel(right)));
  auto nearest = [&](Corner c) {
    const BodyPoint w = vehicle.CornerPosition(c);
    int best = -1;
    double best_d = INFINITY;
    for (int s = 0; s < layout.size(); ++s) {
      if (layout.sensors[s].kind != SensorKind::kBodyAcceleration) continue;
      const double d = std::hypot(layout.sensors[s].position.x - w.x,
                                  layout.sensors[s].position.y - w.y);
      if (d < best_d) {
        best_d = d;
        best = s;
      }
    }
    return best;
  };
  const int l = nearest(left), r = nearest(right);
  if (l < 0 || r < 0) return 1.0;
  return std::abs(shape(l)) / std::abs(shape(r));
}

// An orthonormal basis of the shapes of the axle's two hops, the one of `left` and its
// right-hand twin (`left` + 1 in ModeLabel).
Eigen::MatrixXcd AxleHopSubspace(const std::vector<Mode>& model, ModeLabel left) {
  Eigen::MatrixXcd pair = Eigen::MatrixXcd::Zero(model.front().shape.size(), 2);
  for (const Mode& m : model) {
    if (m.label == left) pair.col(0) = m.shape;
    if (static_cast<int>(m.label) == static_cast<int>(left) + 1) pair.col(1) = m.shape;
  }
  const Eigen::HouseholderQR<Eigen::MatrixXcd> qr(pair);
  return qr.householderQ() * Eigen::MatrixXcd::Identity(pair.rows(), 2);
}

// The share of |v|² inside the span of the orthonormal `basis` (1 inside, 0 orthogonal).
double SubspaceMac(const Eigen::VectorXcd& v, const Eigen::MatrixXcd& basis) {
  const double norm = v.squaredNorm();
  return norm > 0 ? (basis.adjoint() * v).squaredNorm() / norm : 0;
}

// Which wheel of an axle a hop mode belongs to (eq. 7.2). The model's hop pair of a
// left/right symmetric axle is an in-phase and an anti-phase mode, labelled by
// frequency; a worn part localises one hop on its wheel, which then moves the body most
// above that wheel. A hop mode whose body amplitude above one wheel exceeds that above
// the other by more than 20 % takes that wheel's label (the pair's other mode the other).
void AssignHopSides(const Vehicle& vehicle, const SensorLayout& layout,
                    const std::vector<ObservedMode>& modes,
                    std::vector<std::string>* labels) {
  constexpr double kDecisive = 1.2;
  std::vector<std::string>& names = *labels;
  for (const auto& [left, right] :
       {std::pair{Corner::kFL, Corner::kFR}, std::pair{Corner::kRL, Corner::kRR}}) {
    const std::string left_label = ModeLabelName(HopLabel(left));
    const std::string right_label = ModeLabelName(HopLabel(right));
    std::vector<size_t> members;
    for (size_t k = 0; k < names.size(); ++k) {
      if (names[k] == left_label || names[k] == right_label) {
        members.push_back(k);
      }
    }
    if (members.empty() || members.size() > 2) continue;
    std::vector<double> ratio;
    for (size_t k : members) {
      ratio.push_back(LeftRightRatio(vehicle, layout, modes[k].shape, left, right));
    }
    if (members.size() == 1) {
      if (ratio[0] > kDecisive) names[members[0]] = left_label;
      if (ratio[0] < 1 / kDecisive) names[members[0]] = right_label;
    } else if (std::max(ratio[0], ratio[1]) / std::min(ratio[0], ratio[1]) > kDecisive) {
      const bool first_left = ratio[0] > ratio[1];
      names[members[0]] = first_left ? left_label : right_label;
      names[members[1]] = first_left ? right_label : left_label;
    }
  }
}

}  // namespace

std::vector<std::string> PairModes(const Vehicle& vehicle, const SensorLayout& layout,
                                   const std::vector<ObservedMode>& modes,
                                   double max_cost, double max_frequency_offset) {
  const std::vector<Mode> model = ComputeModes(vehicle, layout);
  const int n = static_cast<int>(modes.size());
  const Eigen::MatrixXcd front = AxleHopSubspace(model, ModeLabel::kHopFL),
                         rear = AxleHopSubspace(model, ModeLabel::kHopRL);
  Eigen::MatrixXd cost(n, kNumModes);
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < kNumModes; ++b) {
      const ObservedMode& id = modes[a];
      const double offset =
          std::abs(id.frequency_hz - model[b].frequency_hz) / model[b].frequency_hz;
      // The hops are paired with their axle's pair (eq. 7.1b), the body modes by MAC.
      const ModeLabel label = model[b].label;
      const double mac =
          IsBodyMode(label)
              ? Mac(id.shape, model[b].shape)
              : SubspaceMac(id.shape, label <= ModeLabel::kHopFR ? front : rear);
      // A pair too far apart in frequency gets a cost no threshold accepts.
      cost(a, b) = offset > max_frequency_offset ? 10.0 : offset + 1.0 - mac;
    }
  }
  const std::vector<int> pairs = internal::MinimumCostAssignment(cost);
  std::vector<std::string> labels(n);
  for (int a = 0; a < n; ++a) {
    const int b = pairs[a];
    labels[a] = (b >= 0 && cost(a, b) <= max_cost) ? ModeLabelName(model[b].label) : "";
  }
  AssignHopSides(vehicle, layout, modes, &labels);
  return labels;
}

}  // namespace suspcal
