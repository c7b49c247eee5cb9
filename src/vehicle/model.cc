#include "suspcal/vehicle/model.h"

#include <unsupported/Eigen/MatrixFunctions>

#include "suspcal/error.h"

namespace suspcal {
namespace {

using Vector7 = Eigen::Matrix<double, kNumDofs, 1>;

}  // namespace

Vector7 SuspensionDeflectionVector(const Vehicle& vehicle, Corner corner) {
  Vector7 g = BodyPointRow(vehicle.CornerPosition(corner)).transpose();
  g(WheelDof(corner)) = -1.0;
  return g;
}

Eigen::Matrix<double, 1, kNumDofs> BodyPointRow(const BodyPoint& point) {
  Eigen::Matrix<double, 1, kNumDofs> row = Eigen::Matrix<double, 1, kNumDofs>::Zero();
  row(kBounceDof) = 1.0;
  row(kPitchDof) = -point.x;
  row(kRollDof) = point.y;
  return row;
}

SensorOutput OutputOf(const Sensor& sensor) {
  SensorOutput out;
  switch (sensor.kind) {
    case SensorKind::kPitchRate:
      out.row.setZero();
      out.row(kPitchDof) = 1.0;
      out.derivative = 1;
      break;
    case SensorKind::kRollRate:
      out.row.setZero();
      out.row(kRollDof) = 1.0;
      out.derivative = 1;
      break;
    case SensorKind::kWheelAcceleration:
      out.row.setZero();
      out.row(WheelDof(sensor.corner)) = 1.0;
      out.derivative = 2;
      break;
    default:
      out.row = BodyPointRow(sensor.position);
      out.derivative = 2;
  }
  return out;
}

Eigen::MatrixXd ModalOutputRows(const SensorLayout& layout) {
  Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(layout.size(), 2 * kNumDofs);
  for (int s = 0; s < layout.size(); ++s) {
    const SensorOutput out = OutputOf(layout.sensors[s]);
    rows.block(s, out.derivative == 2 ? kNumDofs : 0, 1, kNumDofs) = out.row;
  }
  return rows;
}

FullCarMatrices AssembleMatrices(const Vehicle& vehicle) {
  FullCarMatrices m;
  m.mass.setZero();
  m.mass(kBounceDof, kBounceDof) = vehicle.sprung_mass;
  m.mass(kPitchDof, kPitchDof) = vehicle.pitch_inertia;
  m.mass(kRollDof, kRollDof) = vehicle.roll_inertia;
  m.damping.setZero();
  m.stiffness.setZero();
  m.road_stiffness.setZero();
  m.road_damping.setZero();
  for (Corner c : kAllCorners) {
    const CornerParameters& p = vehicle.corner(c);
    const int w = WheelDof(c);
    const Vector7 g = SuspensionDeflectionVector(vehicle, c);
    m.mass(w, w) = p.unsprung_mass;
    m.stiffness += p.spring_stiffness * g * g.transpose();
    m.damping += p.damper_coefficient * g * g.transpose();
    m.stiffness(w, w) += p.tyre_stiffness;
    m.damping(w, w) += p.tyre_damping;
    m.road_stiffness(w, Index(c)) = p.tyre_stiffness;
    m.road_damping(w, Index(c)) = p.tyre_damping;
  }
  return m;
}

StateSpaceModel BuildStateSpace(const Vehicle& vehicle, const SensorLayout& layout,
                                double road_cutoff) {
  constexpr int n = kNumDofs;
  const FullCarMatrices m = AssembleMatrices(vehicle);
  // M is diagonal and positive for a valid vehicle.
  const Eigen::Matrix<double, n, 1> inverse_mass = m.mass.diagonal().cwiseInverse();
  StateSpaceModel model;
  model.a.setZero(StateSpaceModel::kNumStates, StateSpaceModel::kNumStates);
  model.a.block(0, n, n, n).setIdentity();
  model.a.block(n, 0, n, n) = -(inverse_mass.asDiagonal() * m.stiffness);
  model.a.block(n, n, n, n) = -(inverse_mass.asDiagonal() * m.damping);
  // Tyre force Kt zr + Ct zr' with zr' = -wc zr + u.
  model.a.block(n, 2 * n, n, kNumCorners) =
      inverse_mass.asDiagonal() * (m.road_stiffness - road_cutoff * m.road_damping);
  model.a.block(2 * n, 2 * n, kNumCorners, kNumCorners) =
      -road_cutoff * Eigen::MatrixXd::Identity(kNumCorners, kNumCorners);
  model.b.setZero(StateSpaceModel::kNumStates, kNumCorners);
  model.b.block(n, 0, n, kNumCorners) = inverse_mass.asDiagonal() * m.road_damping;
  model.b.block(2 * n, 0, kNumCorners, kNumCorners).setIdentity();
  // Accelerations: rows of q'' = rows n..2n-1 of A x + B u; rates: of q'.
  model.c.setZero(layout.size(), StateSpaceModel::kNumStates);
  model.d.setZero(layout.size(), kNumCorners);
  for (int s = 0; s < layout.size(); ++s) {
    const SensorOutput out = OutputOf(layout.sensors[s]);
    if (out.derivative == 1) {
      model.c.block(s, n, 1, n) = out.row;
    } else {
      model.c.row(s) = out.row * model.a.block(n, 0, n, StateSpaceModel::kNumStates);
      model.d.row(s) = out.row * model.b.block(n, 0, n, kNumCorners);
    }
  }
  return model;
}

DiscreteModel Discretize(const StateSpaceModel& model, double sample_time) {
  if (!(sample_time > 0)) ThrowBadInput("sample time must be > 0");
  const int ns = static_cast<int>(model.a.rows());
  const int ni = static_cast<int>(model.b.cols());
  Eigen::MatrixXd augmented = Eigen::MatrixXd::Zero(ns + ni, ns + ni);
  augmented.topLeftCorner(ns, ns) = model.a * sample_time;
  augmented.topRightCorner(ns, ni) = model.b * sample_time;
  const Eigen::MatrixXd exponential = augmented.exp();
  DiscreteModel discrete;
  discrete.ad = exponential.topLeftCorner(ns, ns);
  discrete.bd = exponential.topRightCorner(ns, ni);
  discrete.c = model.c;
  discrete.d = model.d;
  discrete.sample_time = sample_time;
  return discrete;
}

StaticDeflection ComputeStaticDeflection(const Vehicle& vehicle) {
  const FullCarMatrices m = AssembleMatrices(vehicle);
  Vector7 gravity_force = -kGravity * m.mass.diagonal();
  gravity_force(kPitchDof) = 0;  // gravity acts at the CG: no moment
  gravity_force(kRollDof) = 0;
  StaticDeflection result;
  result.q = m.stiffness.ldlt().solve(gravity_force);
  for (Corner c : kAllCorners) {
    const int i = Index(c);
    const double extension = SuspensionDeflectionVector(vehicle, c).dot(result.q);
    result.spring_compression[i] = -extension;
    result.spring_force[i] = -vehicle.corner(c).spring_stiffness * extension;
    result.tyre_compression[i] = -result.q(WheelDof(c));
  }
  return result;
}

}  // namespace suspcal
