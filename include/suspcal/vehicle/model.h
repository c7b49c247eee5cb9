// The 7-DOF full-vehicle model: matrices, continuous state space with road inputs, and
// its exact discretisation. Equations and sign conventions: docs/model.md §2-§4.
#ifndef SUSPCAL_VEHICLE_MODEL_H_
#define SUSPCAL_VEHICLE_MODEL_H_

#include <Eigen/Core>
#include <array>

#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// Number of degrees of freedom: q = [zs, theta, phi, zu_FL, zu_FR, zu_RL, zu_RR].
inline constexpr int kNumDofs = 7;
// Index of each coordinate in q.
inline constexpr int kBounceDof = 0;  // zs, m, body vertical displacement at the CG (up)
inline constexpr int kPitchDof = 1;  // theta, rad, positive nose down (docs/model.md §2)
inline constexpr int kRollDof = 2;   // phi, rad, positive left side up
inline int WheelDof(Corner c) { return 3 + Index(c); }  // zu_i, m (up)

// Row vector r such that the body's vertical displacement at `point` is r * q
// (eq. 2.1): [1, -x, y, 0, 0, 0, 0].
Eigen::Matrix<double, 1, kNumDofs> BodyPointRow(const BodyPoint& point);

// A sensor's reading as r q^(d): the row r over the coordinates and the order d of the
// time derivative (2 for an accelerometer, 1 for a rate gyro).
struct SensorOutput {
  Eigen::Matrix<double, 1, kNumDofs> row;
  int derivative = 2;
};
SensorOutput OutputOf(const Sensor& sensor);

// The sensors' readings in a mode, up to one factor common to all: r q for a rate and
// lambda r q for an accelerometer, as the rows (sensors x 14) over the first-order
// state [q; q'] of eq. 5.1, since q' = lambda q in the mode. An identified shape (the
// readings' own, lambda^d r q) is the same up to lambda.
Eigen::MatrixXd ModalOutputRows(const SensorLayout& layout);

// g_i with g_i' q = zs_i - zu_i, the suspension extension at a corner (eq. 2.2): the
// corner's spring adds k_i g_i g_i' to K and its damper c_i g_i g_i' to C.
Eigen::Matrix<double, kNumDofs, 1> SuspensionDeflectionVector(const Vehicle& vehicle,
                                                              Corner corner);

// M q'' + C q' + K q = Kt zr + Ct zr' (eq. 2.4), zr = road height under each wheel, m.
struct FullCarMatrices {
  Eigen::Matrix<double, kNumDofs, kNumDofs> mass;       // M: kg, kg m²
  Eigen::Matrix<double, kNumDofs, kNumDofs> damping;    // C: N s/m, N s m/rad, ...
  Eigen::Matrix<double, kNumDofs, kNumDofs> stiffness;  // K: N/m, N m/rad, ...
  Eigen::Matrix<double, kNumDofs, kNumCorners> road_stiffness;  // Kt: N/m
  Eigen::Matrix<double, kNumDofs, kNumCorners> road_damping;    // Ct: N s/m
};

// Assembles the matrices of eqs. 2.2-2.4. `vehicle` must be valid.
FullCarMatrices AssembleMatrices(const Vehicle& vehicle);

// Continuous state space (eq. 3.1) driven by the road under each wheel:
//   x' = A x + B u,  y = C x + D u,
//   x = [q (7); q' (7); zr (4)] (18), zr' = -wc zr + u, u in m/s,
//   y = each sensor's reading (OutputOf): accelerations (m/s²), rates (rad/s).
// wc (`road_cutoff`, rad/s, >= 0) is the road's low-frequency cut-off (eq. 6.5): with
// wc = 0, u is the road velocity itself. The body rows of Ct are zero, so the body's
// readings have no direct feed-through; a wheel's acceleration has ct / mu of its
// road velocity (D).
struct StateSpaceModel {
  static constexpr int kNumStates = 2 * kNumDofs + kNumCorners;
  Eigen::MatrixXd a;  // 18 x 18, 1/s and 1/s²
  Eigen::MatrixXd b;  // 18 x 4
  Eigen::MatrixXd c;  // sensors x 18
  Eigen::MatrixXd d;  // sensors x 4: zero but for wheel accelerometers
};

StateSpaceModel BuildStateSpace(const Vehicle& vehicle, const SensorLayout& layout,
                                double road_cutoff = 0.0);

// Zero-order-hold discretisation (eq. 3.2): the road velocity is constant over each
// sample; x[k+1] = Ad x[k] + Bd u[k] is then exact. Ad = exp(A h) and Bd from the
// exponential of the augmented matrix [[A, B], [0, 0]] h (Van Loan 1978).
struct DiscreteModel {
  Eigen::MatrixXd ad;      // 18 x 18
  Eigen::MatrixXd bd;      // 18 x 4
  Eigen::MatrixXd c;       // sensors x 18
  Eigen::MatrixXd d;       // sensors x 4
  double sample_time = 0;  // h, s
};

// `sample_time` must be > 0.
DiscreteModel Discretize(const StateSpaceModel& model, double sample_time);

// Static equilibrium under gravity (eq. 2.5): K q = -g [ms, 0, 0, mu_1..mu_4].
struct StaticDeflection {
  Eigen::Matrix<double, kNumDofs, 1> q;                // displacements, m and rad
  std::array<double, kNumCorners> spring_compression;  // m, > 0 when compressed
  std::array<double, kNumCorners> tyre_compression;    // m
  std::array<double, kNumCorners> spring_force;        // N, body weight on each spring
};

inline constexpr double kGravity = 9.80665;  // m/s²

StaticDeflection ComputeStaticDeflection(const Vehicle& vehicle);

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_MODEL_H_
