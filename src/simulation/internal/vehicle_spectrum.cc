#include "simulation/internal/vehicle_spectrum.h"

#include <Eigen/LU>
#include <array>
#include <cassert>
#include <cmath>
#include <complex>

#include "suspcal/vehicle/model.h"

namespace suspcal::internal {
namespace {

using Complex = std::complex<double>;
using Matrix7c = Eigen::Matrix<Complex, kNumDofs, kNumDofs>;
constexpr double kPi = 3.14159265358979323846;
constexpr int kCornerParameters = 2 * kNumCorners;
// Points of the midpoint rule for the signal variance over 0 .. Nyquist.
constexpr int kVariancePoints = 20000;

// What the spectrum needs of the vehicle, assembled once.
struct FrequencyModel {
  FullCarMatrices matrices;
  Eigen::Matrix<double, kNumDofs, kNumCorners>
      deflection;             // g_i by column (docs/model.md eq. 2.2)
  Eigen::MatrixXd body_rows;  // P: sensors x 7, each sensor's OutputOf row
  std::vector<bool> rates;     // per sensor: a rate (d = 1), else an acceleration
  std::array<double, kNumCorners> spring{}, damper{};  // k_i, N/m; c_i, N s/m
  std::array<double, kNumCorners> tyre{};              // kt_i, N/m
  double cutoff = 0;                                   // wc, rad/s
  double delay = 0;                                    // s, 0 standing
  int inputs = 0;           // the road's
  bool suspension_forces = false;
  bool free_delay = false;  // dH / d ln delay wanted with the derivatives
  bool spread_model = false;  // the delay's spread (eq. 11.15)
  double spread = 0;          // its variance, s²
};

// The rear wheels' coherence with the front tracks at f under the delay's spread.
double Coherence(const FrequencyModel& m, double f) {
  const double w = 2 * kPi * f;
  return std::exp(-w * w * m.spread / 2);
}

FrequencyModel MakeFrequencyModel(const Vehicle& vehicle, const SensorLayout& layout,
                                  const RoadOptions& road, const InputModel& inputs) {
  FrequencyModel m;
  m.matrices = AssembleMatrices(vehicle);
  for (Corner c : kAllCorners) {
    m.deflection.col(Index(c)) = SuspensionDeflectionVector(vehicle, c);
    m.spring[Index(c)] = vehicle.corner(c).spring_stiffness;
    m.damper[Index(c)] = vehicle.corner(c).damper_coefficient;
    m.tyre[Index(c)] = vehicle.corner(c).tyre_stiffness;
  }
  m.body_rows.resize(layout.size(), kNumDofs);
  m.rates.resize(layout.size());
  for (int s = 0; s < layout.size(); ++s) {
    const SensorOutput out = OutputOf(layout.sensors[s]);
    m.body_rows.row(s) = out.row;
    m.rates[s] = out.derivative == 1;
  }
  m.cutoff = RoadCutoff(road);
  m.delay = InputDelay(road, vehicle.wheelbase());
  InputModel road_only = inputs;
  road_only.suspension_forces = false;
  m.inputs = RoadInputs(road, road_only);
  m.suspension_forces = inputs.suspension_forces;
  m.free_delay = HasDelayParameter(road, inputs);
  m.spread_model = HasSpreadParameter(road, inputs);
  return m;
}

// E(f)'s change with a parameter of the tracks' lag at the rear wheels: `factor`
// there, zero elsewhere.
Eigen::Matrix<Complex, kNumCorners, Eigen::Dynamic> LagDerivative(int inputs,
                                                                  Complex factor) {
  Eigen::Matrix<Complex, kNumCorners, Eigen::Dynamic> e =
      Eigen::Matrix<Complex, kNumCorners, Eigen::Dynamic>::Zero(kNumCorners, inputs);
  e(Index(Corner::kRL), 0) = factor;
  e(Index(Corner::kRR), 1) = factor;
  return e;
}

// E(f), wheels x inputs: the road's inputs under each wheel (eq. 10.2), the rear
// wheels' lag scaled by their coherence with the front tracks.
Eigen::Matrix<Complex, kNumCorners, Eigen::Dynamic> InputToWheel(int inputs, double delay,
                                                                 double f,
                                                                 double coherence = 1) {
  Eigen::Matrix<Complex, kNumCorners, Eigen::Dynamic> e =
      Eigen::Matrix<Complex, kNumCorners, Eigen::Dynamic>::Zero(kNumCorners, inputs);
  if (delay == 0) return e.setIdentity();
  const Complex lag = coherence * std::polar(1.0, -2 * kPi * f * delay);
  e(Index(Corner::kFL), 0) = 1.0;
  e(Index(Corner::kFR), 1) = 1.0;
  e(Index(Corner::kRL), 0) = lag;
  e(Index(Corner::kRR), 1) = lag;
  if (inputs == kNumCorners) {  // the rear wheels' own inputs
    e(Index(Corner::kRL), 2) = 1.0;
    e(Index(Corner::kRR), 3) = 1.0;
  }
  return e;
}

// At one frequency: H (sensors x inputs) and, for the derivatives (eq. 10.3),
// a = P Z⁻¹ G (sensors x corners) and b = Gᵀ Z⁻¹ F (corners x inputs), so that
// dH / d ln k_i = w² k_i a_i b_i and dH / d ln c_i = w² (i w c_i) a_i b_i; for each
// DOF j, a_mass = P Z⁻¹ e_j and b_mass = e_jᵀ Z⁻¹ F, with
// dH / d ln M_jj = w² (-w² M_jj) a_mass_j b_mass_j; for each wheel i, a_tyre = P Z⁻¹
// e_wi and b_tyre = e_iᵀ E / (i w + wc) - e_wiᵀ Z⁻¹ F (the tyre's force per unit road,
// less the wheel's), with dH / d ln kt_i = -w² kt_i a_tyre_i b_tyre_i.
struct Response {
  Eigen::MatrixXcd h, a, b, a_mass, b_mass, a_tyre, b_tyre;
  Eigen::MatrixXcd h_delay;   // dH / d ln delay, with a free delay
  Eigen::MatrixXcd h_spread;  // dH / d spread (ms²), with the spread
};

Response Respond(const FrequencyModel& m, double f, bool derivatives, bool masses,
                 bool tyres = false) {
  const double w = 2 * kPi * f;
  const FullCarMatrices& x = m.matrices;
  const Matrix7c z = x.stiffness.cast<Complex>() - w * w * x.mass.cast<Complex>() +
                     Complex(0, w) * x.damping.cast<Complex>();
  const Eigen::PartialPivLU<Matrix7c> lu(z);
  // Tyre force per unit road velocity: (Kt + i w Ct) / (i w + wc), times E.
  Eigen::Matrix<Complex, kNumDofs, Eigen::Dynamic> force(
      kNumDofs, m.inputs + (m.suspension_forces ? kNumCorners : 0));
  const double coherence = Coherence(m, f);
  const Eigen::Matrix<Complex, kNumDofs, kNumCorners> tyre =
      (x.road_stiffness.cast<Complex>() + Complex(0, w) * x.road_damping.cast<Complex>()) /
      Complex(m.cutoff, w);
  const Eigen::Matrix<Complex, kNumCorners, Eigen::Dynamic> under_wheels =
      InputToWheel(m.inputs, m.delay, f, coherence);
  force.leftCols(m.inputs) = tyre * under_wheels;
  // A force across suspension i pushes body and wheel apart along g_i.
  if (m.suspension_forces) force.rightCols(kNumCorners) = m.deflection.cast<Complex>();
  const Eigen::Matrix<Complex, kNumDofs, Eigen::Dynamic> displacement = lu.solve(force);
  // Each reading is (i w)^d r q: the accelerometers' rows as they are, a rate's divided
  // by i w, so that every row of H is -w² times its row of P Z⁻¹ F.
  Eigen::MatrixXcd rows = m.body_rows.cast<Complex>();
  for (Eigen::Index s = 0; s < rows.rows(); ++s) {
    if (m.rates[s] && w != 0) rows.row(s) /= Complex(0, w);  // at w = 0 H is 0 anyway
  }
  Response r;
  r.h = -w * w * rows * displacement;
  // The lag's derivatives: d/d ln delay of c e^{-i w delay} is -i w delay times it, d/d
  // spread (ms²) -w² 1e-6 / 2 times it.
  const Complex lag = coherence * std::polar(1.0, -w * m.delay);
  const auto lag_response = [&](Complex factor) {
    Eigen::Matrix<Complex, kNumDofs, Eigen::Dynamic> moved =
        Eigen::Matrix<Complex, kNumDofs, Eigen::Dynamic>::Zero(kNumDofs, force.cols());
    moved.leftCols(m.inputs) = tyre * LagDerivative(m.inputs, factor * lag);
    return Eigen::MatrixXcd(-w * w * rows * lu.solve(moved));
  };
  if (derivatives && m.free_delay) r.h_delay = lag_response(Complex(0, -w * m.delay));
  if (derivatives && m.spread_model) r.h_spread = lag_response(-w * w * kSpreadUnit / 2);
  if (derivatives) {
    const Eigen::Matrix<Complex, kNumDofs, kNumCorners> g = m.deflection.cast<Complex>();
    // Z is symmetric, so Gᵀ Z⁻¹ = (Z⁻¹ G)ᵀ.
    const Eigen::Matrix<Complex, kNumDofs, kNumCorners> zg = lu.solve(g);
    r.a = rows * zg;
    r.b = zg.transpose() * force;
  }
  if (derivatives && masses) {
    r.a_mass = rows * lu.inverse();
    r.b_mass = displacement;
  }
  if (derivatives && tyres) {
    Eigen::Matrix<Complex, kNumDofs, kNumCorners> wheels =
        Eigen::Matrix<Complex, kNumDofs, kNumCorners>::Zero();
    for (Corner c : kAllCorners) wheels(WheelDof(c), Index(c)) = 1.0;
    r.a_tyre = rows * lu.solve(wheels);
    r.b_tyre = -displacement.middleRows(WheelDof(Corner::kFL), kNumCorners);
    r.b_tyre.leftCols(m.inputs) += under_wheels / Complex(m.cutoff, w);
  }
  return r;
}

// d <- d + dᴴ, in place (the Hermitian part of a derivative term, twice).
void AddAdjointInPlace(Eigen::MatrixXcd* d) {
  for (Eigen::Index i = 0; i < d->rows(); ++i) {
    for (Eigen::Index j = i; j < d->cols(); ++j) {
      const Complex v = (*d)(i, j) + std::conj((*d)(j, i));
      (*d)(i, j) = v;
      (*d)(j, i) = std::conj(v);
    }
  }
}

// The weights of the shape's nodes at f: linear in ln f between neighbours, the end
// node's beyond the ends.
Eigen::VectorXd ShapeWeights(const std::vector<double>& nodes, double f) {
  Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(nodes.size()));
  const double af = std::abs(f);
  if (af <= nodes.front()) {
    w(0) = 1;
  } else if (af >= nodes.back()) {
    w(w.size() - 1) = 1;
  } else {
    size_t j = 1;
    while (nodes[j] < af) ++j;
    const double t = std::log(af / nodes[j - 1]) / std::log(nodes[j] / nodes[j - 1]);
    w(j - 1) = 1 - t;
    w(j) = t;
  }
  return w;
}

}  // namespace

int RoadInputs(const RoadOptions& road, const InputModel& inputs) {
  const int forces = inputs.suspension_forces ? kNumCorners : 0;
  if (road.speed_m_s <= 0) return kNumCorners + forces;
  return (inputs.independent_rear ? kNumCorners : 2) + forces;
}

double InputDensity(const RoadOptions& road) {
  const double one_sided = road.type == RoadType::kIso8608
                               ? Iso8608VelocityPsd(road.iso_class, road.speed_m_s)
                               : road.white_velocity_psd;
  return one_sided / 2;
}

Eigen::VectorXd SignalVariance(const Vehicle& vehicle, const SensorLayout& layout,
                               const RoadOptions& road, double nyquist) {
  const FrequencyModel model = MakeFrequencyModel(vehicle, layout, road, InputModel());
  const double step = nyquist / kVariancePoints;
  Eigen::VectorXd variance = Eigen::VectorXd::Zero(layout.size());
  for (int k = 0; k < kVariancePoints; ++k) {
    variance += Respond(model, (k + 0.5) * step, false, false).h.rowwise().squaredNorm();
  }
  // Both signs of f: 2 ∫_0^nyquist q |H|² df.
  return 2 * InputDensity(road) * step * variance;
}

Eigen::MatrixXcd RoadHeightResponse(const Vehicle& vehicle, const SensorLayout& layout,
                                    double f) {
  const FrequencyModel model =
      MakeFrequencyModel(vehicle, layout, RoadOptions(), InputModel());
  // Standing, E = I: undo the cut-off's 1 / (i w + wc).
  return Respond(model, f, false, false).h * Complex(model.cutoff, 2 * kPi * f);
}

VehicleSpectrum MakeVehicleSpectrum(const Vehicle& vehicle, const SensorLayout& layout,
                                    const RoadOptions& road,
                                    const Eigen::VectorXd& input_density,
                                    const Eigen::VectorXd& noise_density,
                                    const InputModel& inputs, bool masses,
                                    const Eigen::VectorXd& force_shape, double delay_s,
                                    double spread, bool tyres) {
  const int count = RoadInputs(road, inputs);
  assert(input_density.size() == count);
  assert(noise_density.size() == layout.size());
  const int shape_parameters = inputs.ShapeParameters();
  assert(force_shape.size() == shape_parameters);
  const int correlations = inputs.unknown_correlation ? count * (count - 1) / 2 : 0;
  VehicleSpectrum spectrum;
  const bool free_delay = HasDelayParameter(road, inputs);
  const bool spread_model = HasSpreadParameter(road, inputs);
  spectrum.nuisance = count + shape_parameters + correlations + layout.size() +
                      (free_delay ? 1 : 0) + (spread_model ? 1 : 0);
  spectrum.parameters =
      kCornerParameters + (tyres ? kTyreParameters : 0) + (masses ? kMassParameters : 0) +
      spectrum.nuisance;
  Eigen::VectorXd shape_values = Eigen::VectorXd::Zero(shape_parameters + 1);
  shape_values.tail(shape_parameters) = force_shape;
  FrequencyModel frequency_model = MakeFrequencyModel(vehicle, layout, road, inputs);
  if (free_delay) frequency_model.delay = delay_s;
  if (spread_model) frequency_model.spread = spread * kSpreadUnit;
  spectrum.model = [m = std::move(frequency_model),
                    q_flat = input_density, noise = noise_density, count, correlations,
                    masses, tyres, nodes = inputs.force_shape_hz, shape_values,
                    shape_parameters](double f, Eigen::MatrixXcd* s,
                                      std::vector<Eigen::MatrixXcd>* derivatives) {
    const Response r = Respond(m, f, derivatives != nullptr, masses, tyres);
    // The forces' densities times the shape at f.
    Eigen::VectorXd q = q_flat;
    Eigen::VectorXd weights;
    if (shape_parameters > 0) {
      weights = ShapeWeights(nodes, f);
      q.tail(kNumCorners) *= std::exp(weights.dot(shape_values));
    }
    // The tracks' power the rear wheels lose to the spread is theirs alone (eq. 11.15).
    const double coherence = Coherence(m, f);
    const double lost = 1 - coherence * coherence;
    Eigen::VectorXd q_rear = q;
    if (m.spread_model) q_rear.segment(2, 2) += lost * q.head(2);
    const Eigen::MatrixXcd hq = r.h * q_rear.cast<Complex>().asDiagonal();
    *s = hq * r.h.adjoint();
    s->diagonal() += noise.cast<Complex>();
    if (!derivatives) return;
    const double w = 2 * kPi * f;
    const Eigen::MatrixXcd bqh = r.b * hq.adjoint();  // corners x sensors
    int p = 0;
    for (int part = 0; part < 2; ++part) {  // springs, then dampers
      for (int i = 0; i < kNumCorners; ++i) {
        const Complex scale =
            w * w * (part == 0 ? Complex(m.spring[i]) : Complex(0, w * m.damper[i]));
        Eigen::MatrixXcd& d = (*derivatives)[p++];
        d.noalias() = (scale * r.a.col(i)) * bqh.row(i);
        AddAdjointInPlace(&d);
      }
    }
    if (tyres) {  // both tyres of an axle together
      const Eigen::MatrixXcd bqh_tyre = r.b_tyre * hq.adjoint();  // wheels x sensors
      for (Corner left : {Corner::kFL, Corner::kRL}) {
        Eigen::MatrixXcd& d = (*derivatives)[p++];
        d.setZero(s->rows(), s->cols());
        for (int i : {Index(left), Index(left) + 1})
          d.noalias() += (-w * w * m.tyre[i] * r.a_tyre.col(i)) * bqh_tyre.row(i);
        AddAdjointInPlace(&d);
      }
    }
    if (masses) {
      const Eigen::MatrixXcd bqh_mass = r.b_mass * hq.adjoint();  // 7 x sensors
      for (int j = 0; j < kMassParameters; ++j) {
        const Complex scale = w * w * (-w * w * m.matrices.mass(j, j));
        Eigen::MatrixXcd& d = (*derivatives)[p++];
        d.noalias() = (scale * r.a_mass.col(j)) * bqh_mass.row(j);
        AddAdjointInPlace(&d);
      }
    }
    for (int t = 0; t < count; ++t) {  // log level of input t
      Eigen::MatrixXcd& d = (*derivatives)[p++];
      d.noalias() = (q(t) * r.h.col(t)) * r.h.col(t).adjoint();
      if (m.spread_model && t < 2) {
        d.noalias() += (lost * q(t) * r.h.col(t + 2)) * r.h.col(t + 2).adjoint();
      }
    }
    if (shape_parameters > 0) {
      // The forces' part of S, once; each shape value scales it by its weight at f.
      const auto forces = r.h.rightCols(kNumCorners);
      const Eigen::MatrixXcd force_part =
          forces * q.tail(kNumCorners).cast<Complex>().asDiagonal() * forces.adjoint();
      for (int j = 1; j <= shape_parameters; ++j) (*derivatives)[p++] = weights(j) * force_part;
    }
    for (int t = 0; t < count && correlations > 0; ++t) {
      for (int u = t + 1; u < count; ++u) {  // covariance of inputs t and u, scaled
        Eigen::MatrixXcd& d = (*derivatives)[p++];
        d.noalias() = (std::sqrt(q(t) * q(u)) * r.h.col(t)) * r.h.col(u).adjoint();
        AddAdjointInPlace(&d);
      }
    }
    for (Eigen::Index j = 0; j < noise.size(); ++j) {  // log noise of channel j
      Eigen::MatrixXcd& d = (*derivatives)[p++];
      d.setZero(s->rows(), s->cols());
      d(j, j) = noise(j);
    }
    if (m.free_delay) {  // log delay
      Eigen::MatrixXcd& d = (*derivatives)[p++];
      d.noalias() = r.h_delay * q_rear.cast<Complex>().asDiagonal() * r.h.adjoint();
      AddAdjointInPlace(&d);
    }
    if (m.spread_model) {  // the spread, ms²: the lag's coherence and the power it loses
      Eigen::MatrixXcd& d = (*derivatives)[p++];
      d.noalias() = r.h_spread * q_rear.cast<Complex>().asDiagonal() * r.h.adjoint();
      AddAdjointInPlace(&d);
      const double gained = w * w * kSpreadUnit * coherence * coherence;
      for (int t = 0; t < 2; ++t) {
        d.noalias() += (gained * q(t) * r.h.col(t + 2)) * r.h.col(t + 2).adjoint();
      }
    }
  };
  return spectrum;
}

}  // namespace suspcal::internal
