#include "suspcal/vehicle/model.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>
#include <unsupported/Eigen/Polynomials>

#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/mode_pairing.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

constexpr double kTwoPi = 6.283185307179586;

// A car whose body, seen from each corner, is a quarter of its mass: l1 = l2 = l,
// wf = wr = w, Iy = ms l², Ix = ms (w/2)², four identical corners. Bounce, pitch and roll
// are then three copies of one quarter car, and the warp mode moves the wheels alone
// (docs/model.md §4).
Vehicle QuarterCarEquivalent(double damper, double tyre_damping) {
  Vehicle v;
  v.name = "quarter-car equivalent";
  v.sprung_mass = 1200;
  v.cg_to_front_axle = v.cg_to_rear_axle = 1.3;
  v.front_track = v.rear_track = 1.5;
  v.pitch_inertia = v.sprung_mass * 1.3 * 1.3;
  v.roll_inertia = v.sprung_mass * 0.75 * 0.75;
  for (auto& c : v.corners) c = {40, 20000, damper, 180000, tyre_damping};
  return v;
}

TEST(FullCarModel, MatricesAreSymmetricAndStiffnessPositiveDefinite) {
  const FullCarMatrices m = AssembleMatrices(ReadVehicle("reference"));
  EXPECT_TRUE(m.stiffness.isApprox(m.stiffness.transpose()));
  EXPECT_TRUE(m.damping.isApprox(m.damping.transpose()));
  EXPECT_EQ(m.stiffness.llt().info(), Eigen::Success);
  EXPECT_DOUBLE_EQ(m.mass(kPitchDof, kPitchDof), 2460);
  // Bounce stiffness: the four springs in parallel.
  EXPECT_DOUBLE_EQ(m.stiffness(kBounceDof, kBounceDof), 2 * 19960 + 2 * 17500);
  // Pitch stiffness: sum k_i x_i² (eq. 2.3).
  EXPECT_NEAR(m.stiffness(kPitchDof, kPitchDof),
              2 * 19960 * 1.011 * 1.011 + 2 * 17500 * 1.803 * 1.803, 1e-6);
}

TEST(FullCarModel, QuarterCarReductionMatchesUndampedTwoDofFrequencies) {
  const Vehicle v = QuarterCarEquivalent(1e-6, 1e-6);
  const double ms = v.sprung_mass / 4, mu = 40, k = 20000, kt = 180000;
  // ms mu w^4 - (ms (k + kt) + mu k) w² + k kt = 0.
  const double b = ms * (k + kt) + mu * k;
  const double disc = std::sqrt(b * b - 4 * ms * mu * k * kt);
  const double body = std::sqrt((b - disc) / (2 * ms * mu)) / kTwoPi;
  const double wheel = std::sqrt((b + disc) / (2 * ms * mu)) / kTwoPi;
  const double warp = std::sqrt((k + kt) / mu) / kTwoPi;
  std::vector<double> expected = {body, body, body, wheel, wheel, wheel, warp};
  std::sort(expected.begin(), expected.end());
  std::vector<double> actual;
  for (const Mode& m : ComputeModes(v, CornerLayout(v))) actual.push_back(m.frequency_hz);
  std::sort(actual.begin(), actual.end());
  for (int i = 0; i < kNumModes; ++i)
    EXPECT_NEAR(actual[i], expected[i], 1e-7 * expected[i]);
}

TEST(FullCarModel, QuarterCarReductionMatchesDampedCharacteristicPolynomial) {
  const double c = 1500, ct = 100;
  const Vehicle v = QuarterCarEquivalent(c, ct);
  const double ms = v.sprung_mass / 4, mu = 40, k = 20000, kt = 180000;
  // det(lambda² M + lambda C + K) of the damped quarter car, lowest power first.
  Eigen::Matrix<double, 5, 1> poly;
  poly << k * kt, c * kt + k * ct, ms * (k + kt) + mu * k + c * ct,
      ms * (c + ct) + mu * c, ms * mu;
  Eigen::PolynomialSolver<double, 4> solver(poly);
  std::vector<std::pair<double, double>> expected;  // (f, zeta) of the Im > 0 roots
  for (int i = 0; i < 4; ++i) {
    const std::complex<double> r = solver.roots()(i);
    if (r.imag() > 0) expected.push_back({std::abs(r) / kTwoPi, -r.real() / std::abs(r)});
  }
  ASSERT_EQ(expected.size(), 2u);
  std::sort(expected.begin(), expected.end());
  std::vector<Mode> modes = ComputeModes(v, CornerLayout(v));
  std::sort(modes.begin(), modes.end(),
            [](const Mode& a, const Mode& b) { return a.frequency_hz < b.frequency_hz; });
  for (int i = 0; i < 3; ++i) {  // bounce, pitch and roll copies
    EXPECT_NEAR(modes[i].frequency_hz, expected[0].first, 1e-7);
    EXPECT_NEAR(modes[i].damping_ratio, expected[0].second, 1e-7);
  }
  int wheel_copies = 0;  // the three with-body wheel modes (warp differs)
  for (int i = 3; i < kNumModes; ++i) {
    if (std::abs(modes[i].frequency_hz - expected[1].first) < 1e-6) {
      EXPECT_NEAR(modes[i].damping_ratio, expected[1].second, 1e-7);
      ++wheel_copies;
    }
  }
  EXPECT_EQ(wheel_copies, 3);
}

TEST(FullCarModel, StaticDeflectionCarriesTheAxleLoads) {
  const Vehicle v = ReadVehicle("reference");
  const StaticDeflection s = ComputeStaticDeflection(v);
  const double l1 = v.cg_to_front_axle, l2 = v.cg_to_rear_axle, L = v.wheelbase();
  const double front_load = v.sprung_mass * kGravity * l2 / L / 2;  // N per front spring
  const double rear_load = v.sprung_mass * kGravity * l1 / L / 2;
  for (Corner c : kAllCorners) {
    SCOPED_TRACE(CornerName(c));
    const int i = Index(c);
    const double load = IsFront(c) ? front_load : rear_load;
    const CornerParameters& p = v.corner(c);
    EXPECT_NEAR(s.spring_force[i], load, 1e-6 * load);
    EXPECT_NEAR(s.spring_compression[i], load / p.spring_stiffness, 1e-9);
    EXPECT_NEAR(s.tyre_compression[i],
                (load + p.unsprung_mass * kGravity) / p.tyre_stiffness, 1e-9);
  }
  EXPECT_NEAR(s.q(kRollDof), 0.0, 1e-12);  // left/right symmetric car: no static roll
}

// x' = A x + B u integrated by classical RK4 with `steps` sub-steps, u constant.
Eigen::VectorXd Rk4(const StateSpaceModel& m, Eigen::VectorXd x, const Eigen::VectorXd& u,
                    double h, int steps) {
  const double dt = h / steps;
  auto f = [&](const Eigen::VectorXd& s) -> Eigen::VectorXd { return m.a * s + m.b * u; };
  for (int i = 0; i < steps; ++i) {
    const Eigen::VectorXd k1 = f(x), k2 = f(x + 0.5 * dt * k1), k3 = f(x + 0.5 * dt * k2),
                          k4 = f(x + dt * k3);
    x += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return x;
}

TEST(FullCarModel, ZeroOrderHoldDiscretisationMatchesFineIntegration) {
  const Vehicle v = ReadVehicle("reference");
  const StateSpaceModel model = BuildStateSpace(v, CornerLayout(v), 0.3);
  const double h = 0.01;
  const DiscreteModel d = Discretize(model, h);
  std::mt19937_64 random(7);
  std::normal_distribution<double> normal;
  Eigen::VectorXd x_exact = Eigen::VectorXd::Zero(StateSpaceModel::kNumStates);
  Eigen::VectorXd x_fine = x_exact;
  double max_error = 0, max_output = 0;
  for (int k = 0; k < 300; ++k) {
    Eigen::VectorXd u(kNumCorners);
    for (int i = 0; i < kNumCorners; ++i) u(i) = 0.05 * normal(random);
    x_exact = d.ad * x_exact + d.bd * u;
    x_fine = Rk4(model, x_fine, u, h, 200);
    max_error =
        std::max(max_error, (d.c * x_exact - model.c * x_fine).cwiseAbs().maxCoeff());
    max_output = std::max(max_output, (model.c * x_fine).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(max_output, 0.1);
  EXPECT_LT(max_error, 1e-8 * max_output);
}


// One body IMU off the centre of gravity: its vertical accelerometer and its two gyros.
SensorLayout ImuLayout() {
  SensorLayout layout;
  layout.sensors = {Sensor("az", BodyPoint{0.6, -0.3}), Sensor("pitch", SensorKind::kPitchRate),
                    Sensor("roll", SensorKind::kRollRate)};
  return layout;
}

TEST(SensorKinds, RatesReadTheBodysAngularVelocities) {
  const Vehicle v = ReadVehicle("reference");
  const StateSpaceModel m = BuildStateSpace(v, ImuLayout());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(StateSpaceModel::kNumStates);
  x(kNumDofs + kPitchDof) = 0.02;  // theta' (rad/s)
  x(kNumDofs + kRollDof) = -0.03;  // phi'
  EXPECT_DOUBLE_EQ((m.c.row(1) * x)(0), 0.02);
  EXPECT_DOUBLE_EQ((m.c.row(2) * x)(0), -0.03);
  // A rate's row has no displacement and no road part.
  EXPECT_TRUE(m.c.row(1).head(kNumDofs).isZero());
  EXPECT_TRUE(m.c.row(1).tail(kNumCorners).isZero());
}

// The modes' readings (ComputeModes) are the state space's output of each eigenvector,
// up to one factor per mode: the two code paths agree on what a gyro and a wheel's
// accelerometer see.
TEST(SensorKinds, ModeShapesAreTheStateSpacesReadingsOfTheEigenvectors) {
  const Vehicle v = ReadVehicle("reference");
  for (const SensorLayout& layout : {ImuLayout(), CornerAndWheelLayout(v)}) {
    const StateSpaceModel m = BuildStateSpace(v, layout);
    const Eigen::ComplexEigenSolver<Eigen::MatrixXd> eigen(m.a);
    for (const Mode& mode : ComputeModes(v, layout)) {
      Eigen::Index k = 0;
      (eigen.eigenvalues().array() - mode.eigenvalue).abs().minCoeff(&k);
      const Eigen::VectorXcd readings =
          m.c.cast<std::complex<double>>() * eigen.eigenvectors().col(k);
      EXPECT_NEAR(Mac(readings, mode.shape), 1.0, 1e-9) << ModeLabelName(mode.label);
    }
  }
}

// A wheel's accelerometer reads its wheel's acceleration, with the tyre's damping
// passing ct / mu of the road's velocity straight on; the body's sensors have none.
TEST(SensorKinds, AWheelsAccelerometerHasTheTyresFeedThrough) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerAndWheelLayout(v);
  const StateSpaceModel m = BuildStateSpace(v, layout);
  EXPECT_TRUE(m.d.topRows(kNumCorners).isZero());
  for (Corner c : kAllCorners) {
    const int s = kNumCorners + Index(c);
    const CornerParameters& p = v.corner(c);
    for (Corner road : kAllCorners) {
      EXPECT_DOUBLE_EQ(m.d(s, Index(road)),
                       road == c ? p.tyre_damping / p.unsprung_mass : 0.0);
    }
    // A wheel displaced alone is pulled back by its spring and tyre.
    Eigen::VectorXd x = Eigen::VectorXd::Zero(StateSpaceModel::kNumStates);
    x(WheelDof(c)) = 0.01;
    EXPECT_NEAR((m.c.row(s) * x)(0),
                -0.01 * (p.spring_stiffness + p.tyre_stiffness) / p.unsprung_mass, 1e-9);
  }
}

// With the wheels' own accelerometers, a worn damper's hop is labelled by the wheel
// that moves most in it.
TEST(SensorKinds, HopsArePairedByTheirWheelsAccelerometers) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerAndWheelLayout(v);
  for (const char* fault : {"FL:damper:0.5", "FR:damper:0.5", "RL:damper:0.5",
                            "RR:damper:0.5"}) {
    SCOPED_TRACE(fault);
    const std::vector<Mode> modes = ComputeModes(ApplyFaults(v, {ParseFault(fault)}), layout);
    std::vector<ObservedMode> observed;
    for (const Mode& mode : modes) observed.push_back({mode.frequency_hz, mode.shape});
    const std::vector<std::string> labels = PairModes(v, layout, observed);
    ASSERT_EQ(labels.size(), modes.size());
    for (size_t k = 0; k < modes.size(); ++k)
      EXPECT_EQ(labels[k], ModeLabelName(modes[k].label));
  }
}

}  // namespace
}  // namespace suspcal
