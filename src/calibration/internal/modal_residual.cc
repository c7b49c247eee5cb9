#include "calibration/internal/modal_residual.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <complex>

#include "suspcal/error.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/model.h"
#include "vehicle/internal/modal_decomposition.h"

namespace suspcal::internal {
namespace {

using Complex = std::complex<double>;
using internal::ComplexStateMatrix;
using internal::kNumStates;

constexpr double kTwoPi = 6.283185307179586;

bool IsHop(ModeLabel label) { return !IsBodyMode(label); }
// 0 for the front axle's hop modes, 1 for the rear's.
int AxleOf(ModeLabel label) { return (static_cast<int>(label) - 3) / 2; }
// The mode indices (label order) of an axle's two hop modes.
std::array<int, 2> AxleModes(int axle) { return {3 + 2 * axle, 4 + 2 * axle}; }

// Frequency and damping ratio of a mode from its two poles (eq. 2.2):
// omega² = la lb and 2 zeta omega = -(la + lb), for a conjugate pair as for the two
// real poles of an overdamped mode.
struct ModeFeatures {
  double frequency_hz = 0;
  double damping_ratio = 0;
};

ModeFeatures Features(Complex la, Complex lb) {
  const double omega = std::sqrt((la * lb).real());
  return {omega / kTwoPi, -(la + lb).real() / (2 * omega)};
}

// Their first-order changes for pole changes dla, dlb (eq. 2.3).
ModeFeatures FeatureChange(Complex la, Complex lb, Complex dla, Complex dlb) {
  const ModeFeatures x = Features(la, lb);
  const double omega = kTwoPi * x.frequency_hz;
  const double domega = (dla * lb + la * dlb).real() / (2 * omega);
  return {domega / kTwoPi,
          (-(dla + dlb).real() - 2 * x.damping_ratio * domega) / (2 * omega)};
}

// The continuous-time pole of an identified mode, Im >= 0.
Complex TargetPole(const ModeTarget& t) {
  const double omega = kTwoPi * t.frequency_hz;
  const double zeta = std::min(t.damping_ratio, 1.0);
  return omega * Complex(-zeta, std::sqrt(1 - zeta * zeta));
}

// For every target, the model mode (label order) whose f and zeta it is compared with:
// its own for a body mode; for hops, the axle's two modes assigned to the axle's
// targets by least summed pole distance (eq. 2.6).
std::vector<int> MatchModes(const std::vector<ModeTarget>& targets,
                            const internal::ModalDecomposition& d) {
  std::vector<int> member(targets.size());
  auto distance = [&](size_t t, int mode) {
    return std::abs(d.eigenvalues(d.poles[mode][0]) - TargetPole(targets[t]));
  };
  for (int axle = 0; axle < 2; ++axle) {
    const std::array<int, 2> modes = AxleModes(axle);
    std::vector<size_t> on_axle;
    for (size_t t = 0; t < targets.size(); ++t) {
      if (IsHop(targets[t].label) && AxleOf(targets[t].label) == axle)
        on_axle.push_back(t);
    }
    if (on_axle.size() == 2) {
      const bool straight =
          distance(on_axle[0], modes[0]) + distance(on_axle[1], modes[1]) <=
          distance(on_axle[0], modes[1]) + distance(on_axle[1], modes[0]);
      member[on_axle[0]] = straight ? modes[0] : modes[1];
      member[on_axle[1]] = straight ? modes[1] : modes[0];
    } else {
      for (size_t t : on_axle) {
        member[t] = distance(t, modes[0]) <= distance(t, modes[1]) ? modes[0] : modes[1];
      }
    }
  }
  for (size_t t = 0; t < targets.size(); ++t) {
    if (!IsHop(targets[t].label)) member[t] = static_cast<int>(targets[t].label);
  }
  return member;
}

// X^-1 dA X for each parameter (eq. 2.4): dA/dtheta has the rows
// [-M^-1 (dK - dM M^-1 K), -M^-1 (dC - dM M^-1 C)] below a zero block, where dK, dC, dM
// are exact: the matrices are affine in each value, so doubling it and subtracting
// gives value x d/dvalue = d/dtheta.
std::vector<ComplexStateMatrix> ModalDerivatives(const Vehicle& vehicle,
                                                 const std::vector<FreeParameter>& free,
                                                 const FullCarMatrices& m,
                                                 const ComplexStateMatrix& x,
                                                 const ComplexStateMatrix& x_inverse) {
  constexpr int n = kNumDofs;
  const Eigen::Matrix<double, n, 1> inverse_mass = m.mass.diagonal().cwiseInverse();
  std::vector<ComplexStateMatrix> out;
  for (const FreeParameter& p : free) {
    Vehicle doubled = vehicle;
    p.Set(2 * p.Get(vehicle), &doubled);
    const FullCarMatrices m2 = AssembleMatrices(doubled);
    const Eigen::Matrix<double, n, n> dm = m2.mass - m.mass;
    Eigen::Matrix<double, n, 2 * n> rows;
    rows.leftCols(n) =
        -(inverse_mass.asDiagonal() *
          (m2.stiffness - m.stiffness - dm * inverse_mass.asDiagonal() * m.stiffness));
    rows.rightCols(n) =
        -(inverse_mass.asDiagonal() *
          (m2.damping - m.damping - dm * inverse_mass.asDiagonal() * m.damping));
    out.push_back(x_inverse.rightCols(n) * (rows.cast<Complex>() * x));
  }
  return out;
}

}  // namespace

ModalResidual::ModalResidual(const Vehicle& nominal, const SensorLayout& layout,
                             std::vector<FreeParameter> parameters,
                             std::vector<ModeTarget> targets)
    : nominal_(nominal),
      sensor_rows_(ModalOutputRows(layout)),
      parameters_(std::move(parameters)),
      targets_(std::move(targets)) {
  set_num_residuals(static_cast<int>(targets_.size()) *
                    ResidualsPerTarget(layout.size()));
  mutable_parameter_block_sizes()->push_back(num_parameters());
}

bool ModalResidual::Evaluate(double const* const* parameters, double* residuals,
                             double** jacobians) const {
  return Compute(parameters[0], residuals, jacobians != nullptr ? jacobians[0] : nullptr);
}

bool ModalResidual::Compute(const double* theta, double* residuals,
                            double* jacobian) const {
  for (int k = 0; k < num_parameters(); ++k) {
    if (!std::isfinite(theta[k])) return false;
  }
  const Vehicle vehicle = ApplyParameters(nominal_, parameters_, theta);
  if (!vehicle.IsValid(nullptr)) return false;
  const FullCarMatrices m = AssembleMatrices(vehicle);
  internal::ModalDecomposition d;
  try {
    d = internal::DecomposeModes(m);
  } catch (const Error&) {
    return false;
  }
  const auto& lambda = d.eigenvalues;
  const ComplexStateMatrix& x = d.eigenvectors;
  // Every eigenvector's readings at the sensors (sensors x 14), up to a factor per
  // eigenvector, which the spans do not see.
  const Eigen::MatrixXcd phi_all = sensor_rows_.cast<Complex>() * x;
  std::vector<ComplexStateMatrix> g;
  if (jacobian != nullptr) {
    const Eigen::PartialPivLU<ComplexStateMatrix> lu(x);
    const ComplexStateMatrix x_inverse = lu.inverse();
    if (!x_inverse.allFinite()) return false;
    g = ModalDerivatives(vehicle, parameters_, m, x, x_inverse);
  }
  const std::vector<int> member = MatchModes(targets_, d);
  const int ns = static_cast<int>(sensor_rows_.rows());
  const int per = ResidualsPerTarget(ns);
  const int np = num_parameters();
  for (size_t t = 0; t < targets_.size(); ++t) {
    const ModeTarget& target = targets_[t];
    double* r_out = residuals + t * per;
    const int a = d.poles[member[t]][0];
    const int b = d.poles[member[t]][1];
    const ModeFeatures model = Features(lambda(a), lambda(b));
    r_out[0] = (model.frequency_hz - target.frequency_hz) / target.frequency_std;
    r_out[1] = (model.damping_ratio - target.damping_ratio) / target.damping_ratio_std;

    // The model span (eq. 2.5): the mode's shape pole, or the axle's two.
    std::vector<int> span_poles;
    if (IsHop(target.label)) {
      for (int mode : AxleModes(AxleOf(target.label)))
        span_poles.push_back(d.poles[mode][0]);
    } else {
      span_poles.push_back(a);
    }
    const int gdim = static_cast<int>(span_poles.size());
    Eigen::MatrixXcd phi(ns, gdim);
    for (int c = 0; c < gdim; ++c) phi.col(c) = phi_all.col(span_poles[c]);
    const Eigen::MatrixXcd gram = phi.adjoint() * phi;
    const Eigen::LLT<Eigen::MatrixXcd> llt(gram);
    if (llt.info() != Eigen::Success) return false;
    const Eigen::VectorXcd q = target.shape.normalized();
    const Eigen::VectorXcd coef = llt.solve(phi.adjoint() * q);
    const Eigen::VectorXcd r = q - phi * coef;
    for (int s = 0; s < ns; ++s) {
      r_out[2 + s] = r(s).real() / target.shape_std;
      r_out[2 + ns + s] = r(s).imag() / target.shape_std;
    }
    if (jacobian == nullptr) continue;

    // (Phi^+)^H = Phi (Phi^H Phi)^-1.
    const Eigen::MatrixXcd pinv_h = llt.solve(phi.adjoint()).adjoint();
    for (int j = 0; j < np; ++j) {
      const ComplexStateMatrix& gj = g[j];
      const ModeFeatures dx = FeatureChange(lambda(a), lambda(b), gj(a, a), gj(b, b));
      double* row = jacobian + t * per * np + j;
      row[0] = dx.frequency_hz / target.frequency_std;
      row[np] = dx.damping_ratio / target.damping_ratio_std;
      // Shape change of each span column (eq. 2.8): only components along eigenvectors
      // outside the span move the span, so no 1 / (lambda_i - lambda_k) of the pair
      // itself appears.
      Eigen::MatrixXcd dphi = Eigen::MatrixXcd::Zero(ns, gdim);
      for (int c = 0; c < gdim; ++c) {
        const int p = span_poles[c];
        for (int k = 0; k < kNumStates; ++k) {
          if (std::find(span_poles.begin(), span_poles.end(), k) != span_poles.end())
            continue;
          dphi.col(c) += phi_all.col(k) * (gj(k, p) / (lambda(p) - lambda(k)));
        }
      }
      // dr = -(I - P) dPhi coef - (Phi^+)^H dPhi^H r (eq. 2.9).
      const Eigen::VectorXcd y = dphi * coef;
      const Eigen::VectorXcd dr =
          -(y - phi * llt.solve(phi.adjoint() * y)) - pinv_h * (dphi.adjoint() * r);
      for (int s = 0; s < ns; ++s) {
        row[(2 + s) * np] = dr(s).real() / target.shape_std;
        row[(2 + ns + s) * np] = dr(s).imag() / target.shape_std;
      }
    }
  }
  return true;
}

}  // namespace suspcal::internal
