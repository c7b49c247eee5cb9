#include "calibration/internal/modal_residual.h"

#include <gtest/gtest.h>

#include <cmath>

#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal::internal {
namespace {

std::vector<FreeParameter> AllParameters() {
  std::vector<FreeParameter> p;
  for (Corner c : kAllCorners) p.push_back({ParameterKind::kSpringStiffness, c});
  for (Corner c : kAllCorners) p.push_back({ParameterKind::kDamperCoefficient, c});
  p.push_back({ParameterKind::kTyreStiffness, Corner::kFL});
  p.push_back({ParameterKind::kTyreStiffness, Corner::kRL});
  p.push_back({ParameterKind::kPitchInertia, Corner::kFL});
  p.push_back({ParameterKind::kRollInertia, Corner::kFL});
  return p;
}

// The seven modes of `truth` as targets.
std::vector<ModeTarget> TargetsOf(const Vehicle& truth) {
  std::vector<ModeTarget> targets;
  for (const Mode& m : ComputeModes(truth, CornerLayout(truth))) {
    targets.push_back({m.label, m.frequency_hz, 0.01, m.damping_ratio, 0.01,
                       m.shape * std::complex<double>(0.3, -2.0), 0.02});
  }
  return targets;
}

// Max over entries of |analytic - central difference with step h|, relative to the
// largest entry of the Jacobian's column.
double WorstColumnError(const ModalResidual& residual, const std::vector<double>& theta,
                        double h) {
  const int nr = residual.num_residuals();
  const int np = residual.num_parameters();
  std::vector<double> r(nr), jacobian(nr * np), plus(nr), minus(nr);
  EXPECT_TRUE(residual.Compute(theta.data(), r.data(), jacobian.data()));
  double worst = 0;
  for (int j = 0; j < np; ++j) {
    std::vector<double> t = theta;
    t[j] += h;
    EXPECT_TRUE(residual.Compute(t.data(), plus.data(), nullptr));
    t[j] -= 2 * h;
    EXPECT_TRUE(residual.Compute(t.data(), minus.data(), nullptr));
    double scale = 1e-12, error = 0;
    for (int i = 0; i < nr; ++i) {
      const double numeric = (plus[i] - minus[i]) / (2 * h);
      scale = std::max(scale, std::abs(numeric));
      error = std::max(error, std::abs(numeric - jacobian[i * np + j]));
    }
    worst = std::max(worst, error / scale);
  }
  return worst;
}

TEST(ModalResidual, VanishesAtTheTruth) {
  const Vehicle nominal = ReadVehicle("reference");
  const Vehicle truth =
      ApplyFaults(nominal, {ParseFault("FL:damper:0.5"), ParseFault("RR:spring:0.2")});
  const std::vector<FreeParameter> free = AllParameters();
  std::vector<double> theta(free.size(), 0.0);
  for (size_t k = 0; k < free.size(); ++k) {
    theta[k] = std::log(free[k].Get(truth) / free[k].Get(nominal));
  }
  const ModalResidual residual(nominal, CornerLayout(nominal), free, TargetsOf(truth));
  std::vector<double> r(residual.num_residuals());
  ASSERT_TRUE(residual.Compute(theta.data(), r.data(), nullptr));
  for (double v : r) EXPECT_NEAR(v, 0.0, 1e-8);
}

TEST(ModalResidual, JacobianMatchesCentralDifferencesOnAnAsymmetricVehicle) {
  const Vehicle nominal = ReadVehicle("reference");
  const Vehicle truth = ApplyFaults(nominal, {ParseFault("FR:damper:0.3")});
  const ModalResidual residual(nominal, CornerLayout(nominal), AllParameters(),
                               TargetsOf(truth));
  // A point away from both, left/right asymmetric, hops well separated.
  const std::vector<double> theta = {0.1, -0.2, 0.05, 0.15,  -0.5, 0.3,
                                     0.2, -0.1, 0.1,  -0.05, 0.1,  -0.1};
  EXPECT_LT(WorstColumnError(residual, theta, 1e-6), 2e-5);
}

TEST(ModalResidual, JacobianMatchesCentralDifferencesOnNearlyRepeatedHops) {
  // At the symmetric nominal vehicle the two hops of each axle are 0.5 % apart; their
  // span (not each eigenvector) must have a smooth, exact derivative. The computed
  // eigenvectors of the pair carry rounding amplified by 1 / gap (about 1e-9 in the
  // residuals), so the difference step is larger than above.
  const Vehicle nominal = ReadVehicle("reference");
  const Vehicle truth = ApplyFaults(nominal, {ParseFault("RL:spring:0.1")});
  const ModalResidual residual(nominal, CornerLayout(nominal), AllParameters(),
                               TargetsOf(truth));
  const std::vector<double> theta(12, 0.0);
  EXPECT_LT(WorstColumnError(residual, theta, 1e-4), 2e-5);
}

TEST(ModalResidual, RefusesAnInvalidPoint) {
  const Vehicle nominal = ReadVehicle("reference");
  const ModalResidual residual(nominal, CornerLayout(nominal), AllParameters(),
                               TargetsOf(nominal));
  std::vector<double> theta(12, 0.0), r(residual.num_residuals());
  theta[3] = std::nan("");
  EXPECT_FALSE(residual.Compute(theta.data(), r.data(), nullptr));
  theta[3] = 800;  // exp(800) overflows: an infinite spring
  EXPECT_FALSE(residual.Compute(theta.data(), r.data(), nullptr));
}

}  // namespace
}  // namespace suspcal::internal
