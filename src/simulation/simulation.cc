#include "suspcal/simulation/simulation.h"

#include <fmt/format.h>

#include <array>
#include <cassert>
#include <cmath>
#include <random>

#include "internal/json_io.h"
#include "suspcal/error.h"
#include "suspcal/simulation/comfort.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/model.h"
#include "vehicle/internal/serialize.h"

namespace suspcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Rows of the ride-figure output matrix (eq. 7.3), after the sensor rows.
constexpr int kCgRow = 0;
constexpr int kCgWeightedRow = 1;
inline int CornerAccelerationRow(Corner c) { return 2 + Index(c); }
inline int WheelDeflectionRow(Corner c) { return 6 + Index(c); }
inline int SuspensionTravelRow(Corner c) { return 10 + Index(c); }
constexpr int kNumRideRows = 14;

// SplitMix64 (Steele, Lea, Flood 2014): independent seeds for the road and noise streams.
std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// The vehicle with the Wk filter driven by its CG acceleration (eq. 7.2), lifted to
// one output sample: x[k+1] = transition x[k] + input [u_0; ...; u_{m-1}].
struct LiftedModel {
  Eigen::MatrixXd transition;  // 26 x 26
  Eigen::MatrixXd input;       // 26 x 4m
  Eigen::MatrixXd sensors;     // sensors x 26: body accelerations, m/s²
  Eigen::MatrixXd ride;        // kNumRideRows x 26
  int substeps = 1;
  // For a nonlinear car (docs/model.md §10): the continuous model x' = a x + b u +
  // e d, d the suspension forces' departures from the file's linear ones per corner,
  // which the outputs see through sensors_d and ride_d; extension * q is each corner's
  // extension.
  Eigen::MatrixXd a, b, e, sensors_d, ride_d;
  Eigen::Matrix<double, kNumCorners, kNumDofs> extension;
  std::array<double, kNumCorners> spring{}, damper{};
  double step = 0;  // s, one sub-step
};

// The logger's anti-alias filter (docs/model.md eq. 3.4): a Butterworth low-pass of
// order 6 at 0.4 fs on every channel, three second-order sections in cascade driven by
// the reading y = sensors x + feedthrough u + sensors_d d; the channels then read the
// last section's output, with no feed-through left.
void AddAntiAliasFilter(double sample_rate_hz, const Eigen::MatrixXd& feedthrough,
                        StateSpaceModel* model, LiftedModel* lifted) {
  constexpr int kSections = 3;
  constexpr double kCutoff = 0.4;  // of the sampling rate
  const int channels = static_cast<int>(lifted->sensors.rows());
  const int before = static_cast<int>(model->a.rows());
  const int states = before + 2 * kSections * channels;
  const double w = 2 * kPi * kCutoff * sample_rate_hz;
  const auto grow = [](Eigen::MatrixXd* matrix, int rows, int cols) {
    Eigen::MatrixXd grown = Eigen::MatrixXd::Zero(rows, cols);
    grown.topLeftCorner(matrix->rows(), matrix->cols()) = *matrix;
    matrix->swap(grown);
  };
  grow(&model->a, states, states);
  grow(&model->b, states, kNumCorners);
  grow(&lifted->e, states, kNumCorners);
  grow(&lifted->ride, kNumRideRows, states);
  Eigen::MatrixXd sensors = Eigen::MatrixXd::Zero(channels, states);
  for (int s = 0; s < channels; ++s) {
    for (int j = 0; j < kSections; ++j) {
      const int z = before + 2 * (kSections * s + j);  // [output, its rate]
      const double zeta = std::sin(kPi * (2 * j + 1) / (4 * kSections));
      model->a(z, z + 1) = 1;
      model->a(z + 1, z) = -w * w;
      model->a(z + 1, z + 1) = -2 * zeta * w;
      if (j > 0) {
        model->a(z + 1, z - 2) = w * w;
        continue;
      }
      model->a.row(z + 1).head(before) += w * w * lifted->sensors.row(s);
      model->b.row(z + 1) += w * w * feedthrough.row(s);
      lifted->e.row(z + 1) += w * w * lifted->sensors_d.row(s);
    }
    sensors(s, before + 2 * (kSections * s + kSections - 1)) = 1;
  }
  lifted->sensors = sensors;
  lifted->sensors_d.setZero();
}

LiftedModel BuildLiftedModel(const Vehicle& vehicle, const SensorLayout& layout,
                             const SimulationOptions& options) {
  constexpr int n = kNumDofs;
  const StateSpaceModel car = BuildStateSpace(vehicle, layout, RoadCutoff(options.road));
  const WeightingFilter wk = WkWeightingFilter();
  const int nc = StateSpaceModel::kNumStates;
  const int nw = static_cast<int>(wk.a.rows());
  const Eigen::MatrixXd accelerations = car.a.middleRows(n, n);  // q'' = this * x
  const Eigen::RowVectorXd cg = BodyPointRow({0.0, 0.0}) * accelerations;

  StateSpaceModel extended;
  extended.a.setZero(nc + nw, nc + nw);
  extended.a.topLeftCorner(nc, nc) = car.a;
  extended.a.bottomLeftCorner(nw, nc) = wk.b * cg;
  extended.a.bottomRightCorner(nw, nw) = wk.a;
  extended.b.setZero(nc + nw, kNumCorners);
  extended.b.topRows(nc) = car.b;

  // The body's twist mode: two more states [φ, φ'], φ'' = −ω² φ − 2ζω φ' + Σ s_i F_i /
  // m_f with F_i = −(k_i g_iᵀ q + c_i g_iᵀ q') the suspension forces on the body.
  const BodyFlex& flex = options.flex;
  const int nf = flex.frequency_hz > 0 ? 2 : 0;
  const auto twist = [&](const BodyPoint& p) {
    double mean = 0;
    for (Corner c : kAllCorners) {
      const BodyPoint w = vehicle.CornerPosition(c);
      mean += std::abs(w.x * w.y) / kNumCorners;
    }
    return p.x * p.y / mean;
  };
  const double flex_mass = flex.mass_fraction * vehicle.sprung_mass;
  Eigen::RowVectorXd flex_row = Eigen::RowVectorXd::Zero(nc + nw + nf);  // φ'' in x
  if (nf > 0) {
    const double w = 2 * kPi * flex.frequency_hz;
    for (Corner c : kAllCorners) {
      const auto g = SuspensionDeflectionVector(vehicle, c);
      const double s = twist(vehicle.CornerPosition(c)) / flex_mass;
      flex_row.head(n) -= s * vehicle.corner(c).spring_stiffness * g.transpose();
      flex_row.segment(n, n) -= s * vehicle.corner(c).damper_coefficient * g.transpose();
    }
    flex_row(nc + nw) = -w * w;
    flex_row(nc + nw + 1) = -2 * flex.damping_ratio * w;
    extended.a.conservativeResize(nc + nw + nf, nc + nw + nf);
    extended.a.rightCols(nf).setZero();
    extended.a.bottomRows(nf).setZero();
    extended.a(nc + nw, nc + nw + 1) = 1;
    extended.a.row(nc + nw + 1) = flex_row;
    extended.b.conservativeResize(nc + nw + nf, kNumCorners);
    extended.b.bottomRows(nf).setZero();
  }
  const int ns = nc + nw + nf;

  LiftedModel lifted;
  // A departure d_i of corner i's force resisting extension accelerates q by M⁻¹ g_i d_i.
  const FullCarMatrices matrices = AssembleMatrices(vehicle);
  Eigen::Matrix<double, n, kNumCorners> force_to_acceleration;
  for (Corner c : kAllCorners) {
    const auto g = SuspensionDeflectionVector(vehicle, c);
    lifted.extension.row(Index(c)) = g.transpose();
    force_to_acceleration.col(Index(c)) =
        matrices.mass.diagonal().cwiseInverse().cwiseProduct(g);
    lifted.spring[Index(c)] = vehicle.corner(c).spring_stiffness;
    lifted.damper[Index(c)] = vehicle.corner(c).damper_coefficient;
  }
  const Eigen::RowVectorXd cg_force = BodyPointRow({0.0, 0.0}) * force_to_acceleration;
  // A departure d_i adds to the force on the body, so to the twist's drive.
  Eigen::RowVectorXd twist_force = Eigen::RowVectorXd::Zero(kNumCorners);
  for (Corner c : kAllCorners)
    twist_force(Index(c)) = twist(vehicle.CornerPosition(c)) / flex_mass;
  lifted.e.setZero(ns, kNumCorners);
  lifted.e.middleRows(n, n) = force_to_acceleration;
  lifted.e.middleRows(nc, nw) = wk.b * cg_force;
  if (nf > 0) lifted.e.row(nc + nw + 1) = twist_force;
  // A force departure moves accelerations at once, rates only through the state; the
  // twist is seen by the body's accelerometers (a gyro's share of it is left out).
  lifted.sensors_d.setZero(layout.size(), kNumCorners);
  lifted.sensors.setZero(layout.size(), ns);
  lifted.sensors.leftCols(nc) = car.c;
  for (int s = 0; s < layout.size(); ++s) {
    const Sensor& sensor = layout.sensors[s];
    if (IsAngularRate(sensor.kind)) continue;
    lifted.sensors_d.row(s) = OutputOf(sensor).row * force_to_acceleration;
    if (nf == 0 || sensor.kind != SensorKind::kBodyAcceleration) continue;
    lifted.sensors_d.row(s) += twist(sensor.position) * twist_force;
    lifted.sensors.row(s) += twist(sensor.position) * flex_row;
  }
  lifted.ride_d.setZero(kNumRideRows, kNumCorners);
  lifted.ride_d.row(kCgRow) = cg_force;
  lifted.ride_d.row(kCgWeightedRow) = wk.d * cg_force;
  for (Corner c : kAllCorners) {
    lifted.ride_d.row(CornerAccelerationRow(c)) =
        BodyPointRow(vehicle.CornerPosition(c)) * force_to_acceleration;
  }
  lifted.ride.setZero(kNumRideRows, ns);
  lifted.ride.block(kCgRow, 0, 1, nc) = cg;
  lifted.ride.block(kCgWeightedRow, 0, 1, nc) = wk.d * cg;
  lifted.ride.block(kCgWeightedRow, nc, 1, nw) = wk.c;
  for (Corner c : kAllCorners) {
    const auto body = BodyPointRow(vehicle.CornerPosition(c));
    lifted.ride.block(CornerAccelerationRow(c), 0, 1, nc) = body * accelerations;
    lifted.ride(WheelDeflectionRow(c), WheelDof(c)) = 1.0;        // zu
    lifted.ride(WheelDeflectionRow(c), 2 * n + Index(c)) = -1.0;  // - zr
    lifted.ride.block(SuspensionTravelRow(c), 0, 1, n) = body;    // zs_i
    lifted.ride(SuspensionTravelRow(c), WheelDof(c)) -= 1.0;      // - zu
  }
  if (options.anti_alias || layout.HasWheelSensor()) {
    AddAntiAliasFilter(options.sample_rate_hz, car.d, &extended, &lifted);
  } else {
    assert(car.d.isZero());
  }

  lifted.substeps = std::max(
      1, static_cast<int>(std::ceil(options.min_input_rate_hz / options.sample_rate_hz)));
  const int m = lifted.substeps;
  const DiscreteModel step = Discretize(extended, 1.0 / (options.sample_rate_hz * m));
  const int states = static_cast<int>(extended.a.rows());
  lifted.input.resize(states, kNumCorners * m);
  Eigen::MatrixXd power = Eigen::MatrixXd::Identity(states, states);
  for (int j = m - 1; j >= 0; --j) {  // the input of sub-step j sees Ad^(m-1-j)
    lifted.input.middleCols(kNumCorners * j, kNumCorners) = power * step.bd;
    power = step.ad * power;
  }
  lifted.transition = power;
  lifted.a = extended.a;
  lifted.b = extended.b;
  lifted.step = 1.0 / (options.sample_rate_hz * m);
  return lifted;
}

// Accumulates the ride figures of the recorded samples.
class RideAccumulator {
 public:
  explicit RideAccumulator(int sensors)
      : sensor_squares_(Eigen::VectorXd::Zero(sensors)),
        ride_squares_(Eigen::VectorXd::Zero(kNumRideRows)),
        ride_peaks_(Eigen::VectorXd::Zero(kNumRideRows)) {}

  void Add(const Eigen::VectorXd& sensors, const Eigen::VectorXd& ride) {
    sensor_squares_ += sensors.cwiseAbs2();
    ride_squares_ += ride.cwiseAbs2();
    ride_peaks_ = ride_peaks_.cwiseMax(ride.cwiseAbs());
    ++count_;
  }

  Eigen::VectorXd SensorRms() const { return (sensor_squares_ / count_).cwiseSqrt(); }

  RideSummary Summary() const {
    const Eigen::VectorXd rms = (ride_squares_ / count_).cwiseSqrt();
    RideSummary s;
    s.cg_acceleration_rms = rms(kCgRow);
    s.cg_weighted_acceleration_rms = rms(kCgWeightedRow);
    s.comfort_band = ComfortBand(s.cg_weighted_acceleration_rms);
    for (Corner c : kAllCorners) {
      CornerRide& r = s.corners[Index(c)];
      r.body_acceleration_rms = rms(CornerAccelerationRow(c));
      r.peak_wheel_deflection = ride_peaks_(WheelDeflectionRow(c));
      r.peak_suspension_travel = ride_peaks_(SuspensionTravelRow(c));
    }
    return s;
  }

 private:
  Eigen::VectorXd sensor_squares_, ride_squares_, ride_peaks_;
  std::int64_t count_ = 0;
};

// The suspension forces of a state: each corner's extension and its velocity, and the
// forces' departures from the file's linear ones (docs/model.md eq. 10.1).
class SuspensionForces {
 public:
  SuspensionForces(const LiftedModel& model, const SuspensionNonlinearity& shape)
      : model_(model), shape_(shape) {}

  void Evaluate(const Eigen::VectorXd& x) {
    extension_ = model_.extension * x.head(kNumDofs);
    velocity_ = model_.extension * x.segment(kNumDofs, kNumDofs);
    for (int i = 0; i < kNumCorners; ++i) {
      spring_(i) = shape_.SpringForce(model_.spring[i], extension_(i));
      damper_(i) = shape_.DamperForce(model_.damper[i], velocity_(i));
      departure_(i) = model_.spring[i] * extension_(i) +
                      model_.damper[i] * velocity_(i) - spring_(i) - damper_(i);
    }
  }
  const Eigen::Vector4d& extension() const { return extension_; }
  const Eigen::Vector4d& velocity() const { return velocity_; }
  const Eigen::Vector4d& spring() const { return spring_; }
  const Eigen::Vector4d& damper() const { return damper_; }
  const Eigen::Vector4d& departure() const { return departure_; }

 private:
  const LiftedModel& model_;
  const SuspensionNonlinearity& shape_;
  Eigen::Vector4d extension_, velocity_, spring_, damper_, departure_;
};

// The sums of eq. 10.2 of docs/model.md over the recorded samples.
struct EquivalentLinear {
  Eigen::Vector4d spring_work = Eigen::Vector4d::Zero(), extension_squares = spring_work;
  Eigen::Vector4d damper_power = spring_work, velocity_squares = spring_work;

  void Add(const SuspensionForces& f) {
    spring_work += f.spring().cwiseProduct(f.extension());
    extension_squares += f.extension().cwiseAbs2();
    damper_power += f.damper().cwiseProduct(f.velocity());
    velocity_squares += f.velocity().cwiseAbs2();
  }
  void Fill(const LiftedModel& model, SimulationSummary* summary) const {
    for (int i = 0; i < kNumCorners; ++i) {
      summary->equivalent_spring_stiffness[i] = extension_squares(i) > 0
                                                    ? spring_work(i) / extension_squares(i)
                                                    : model.spring[i];
      summary->equivalent_damper_coefficient[i] =
          velocity_squares(i) > 0 ? damper_power(i) / velocity_squares(i)
                                  : model.damper[i];
    }
  }
};

// One sub-step of the nonlinear car by fourth-order Runge-Kutta, the road velocity u
// held over it.
void StepNonlinear(const LiftedModel& model, SuspensionForces* forces,
                   const Eigen::Ref<const Eigen::VectorXd>& u, Eigen::VectorXd* x) {
  const Eigen::VectorXd drive = model.b * u;
  const auto derivative = [&](const Eigen::VectorXd& at) {
    forces->Evaluate(at);
    return Eigen::VectorXd(model.a * at + drive + model.e * forces->departure());
  };
  const double h = model.step;
  const Eigen::VectorXd k1 = derivative(*x);
  const Eigen::VectorXd k2 = derivative(*x + 0.5 * h * k1);
  const Eigen::VectorXd k3 = derivative(*x + 0.5 * h * k2);
  const Eigen::VectorXd k4 = derivative(*x + h * k3);
  *x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
}

// One deterministic run. `noise_sigma` (per sensor, m/s²) may be empty: no noise.
SimulationSummary Run(const LiftedModel& model, const Vehicle& vehicle,
                      const SimulationOptions& options,
                      const Eigen::VectorXd& noise_sigma, SampleSink* sink) {
  const double fs = options.sample_rate_hz;
  const std::int64_t samples = std::llround(options.duration_s * fs);
  const std::int64_t settle =
      options.road.type == RoadType::kBump ? 0 : std::llround(options.settle_time_s * fs);
  const int m = model.substeps;
  RoadGenerator road(options.road, vehicle.wheelbase(), 1.0 / (fs * m),
                     DeriveSeed(options.seed, 0), -static_cast<double>(settle) / fs);
  std::mt19937_64 noise_random(DeriveSeed(options.seed, 1));
  std::normal_distribution<double> normal;

  const bool linear = options.nonlinearity.IsLinear();
  SuspensionForces forces(model, options.nonlinearity);
  EquivalentLinear equivalent;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(model.transition.rows());
  Eigen::MatrixXd u(kNumCorners, m);
  Eigen::VectorXd next(x.size()), y(model.sensors.rows()), ride(kNumRideRows);
  RideAccumulator accumulator(static_cast<int>(model.sensors.rows()));
  for (std::int64_t k = -settle; k < samples; ++k) {
    if (k >= 0) {
      forces.Evaluate(x);
      equivalent.Add(forces);
      y.noalias() = model.sensors * x;
      ride.noalias() = model.ride * x;
      if (!linear) {
        y.noalias() += model.sensors_d * forces.departure();
        ride.noalias() += model.ride_d * forces.departure();
      }
      accumulator.Add(y, ride);
      if (noise_sigma.size() > 0) {
        for (Eigen::Index s = 0; s < y.size(); ++s)
          y(s) += noise_sigma(s) * normal(noise_random);
      }
      if (!y.allFinite()) {
        ThrowComputation(fmt::format(
            "the simulation of {} diverged at t = {:g} s: a sample is not finite ({})",
            vehicle.name, static_cast<double>(k) / fs,
            linear ? "the vehicle's values give a model that cannot be discretised"
                   : fmt::format("the vehicle's values make its nonlinear equations of "
                                 "motion too stiff to integrate in steps of 1/{:g} s; a "
                                 "higher --fs shortens them",
                                 fs * m)));
      }
      if (sink != nullptr) sink->Consume(static_cast<double>(k) / fs, y);
    }
    road.Next(u);
    if (linear) {
      next.noalias() = model.transition * x;
      next.noalias() += model.input * Eigen::Map<const Eigen::VectorXd>(u.data(), u.size());
      x.swap(next);
    } else {
      for (int j = 0; j < m; ++j) StepNonlinear(model, &forces, u.col(j), &x);
    }
  }
  SimulationSummary summary;
  summary.samples = samples;
  summary.sample_rate_hz = fs;
  const Eigen::VectorXd rms = accumulator.SensorRms();
  summary.signal_rms.assign(rms.data(), rms.data() + rms.size());
  summary.noise_rms.assign(rms.size(), 0.0);
  for (Eigen::Index s = 0; s < noise_sigma.size(); ++s)
    summary.noise_rms[s] = noise_sigma(s);
  summary.ride = accumulator.Summary();
  equivalent.Fill(model, &summary);
  return summary;
}

}  // namespace

bool BodyFlex::IsValid(std::string* error) const {
  if ((frequency_hz == 0 || (frequency_hz > 0 && frequency_hz <= 1000)) &&
      damping_ratio > 0 && damping_ratio < 1 && mass_fraction > 0 && mass_fraction <= 1) {
    return true;
  }
  if (error != nullptr) {
    *error = fmt::format(
        "body flex: frequency must be 0 or in (0, 1000] Hz, damping ratio in (0, 1) and "
        "mass fraction in (0, 1]; got {:g} Hz, {:g}, {:g}",
        frequency_hz, damping_ratio, mass_fraction);
  }
  return false;
}

bool SuspensionNonlinearity::IsLinear() const {
  return rebound_factor == 1 && bound_factor == 1 &&
         (knee_velocity_m_s == 0 || knee_slope == 1) && progression == 0 &&
         (bump_clearance_m == 0 || bump_stop_factor == 0);
}

bool SuspensionNonlinearity::IsValid(std::string* error) const {
  const auto in = [](double v, double low, double high) {
    return std::isfinite(v) && v >= low && v <= high;
  };
  if (in(rebound_factor, 0.1, 10) && in(bound_factor, 0.1, 10) &&
      in(knee_velocity_m_s, 0, 10) && in(knee_slope, 0, 10) && in(progression, 0, 100) &&
      in(bump_clearance_m, 0, 1) && in(bump_stop_factor, 0, 1000)) {
    return true;
  }
  if (error != nullptr) {
    *error = fmt::format(
        "nonlinearity: rebound and bound factors must be in [0.1, 10], knee velocity in "
        "[0, 10] m/s, knee slope in [0, 10], progression in [0, 100], bump clearance in "
        "[0, 1] m and bump-stop factor in [0, 1000]; got {:g}, {:g}, {:g}, {:g}, {:g}, "
        "{:g}, {:g}",
        rebound_factor, bound_factor, knee_velocity_m_s, knee_slope, progression,
        bump_clearance_m, bump_stop_factor);
  }
  return false;
}

double SuspensionNonlinearity::SpringForce(double k, double x) const {
  constexpr double kProgressionTravel = 0.05;  // m
  const double r = x / kProgressionTravel;
  double force = k * x * (1 + progression * r * r);
  const double compression = -x;
  if (bump_clearance_m > 0 && compression > bump_clearance_m)
    force -= bump_stop_factor * k * (compression - bump_clearance_m);
  return force;
}

double SuspensionNonlinearity::DamperForce(double c, double v) const {
  const double slope = c * (v > 0 ? rebound_factor : bound_factor);
  const double speed = std::abs(v);
  const double knee = knee_velocity_m_s;
  const double magnitude =
      knee > 0 && speed > knee ? slope * (knee + knee_slope * (speed - knee)) : slope * speed;
  return std::copysign(magnitude, v);
}

bool SimulationOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (!(std::isfinite(sample_rate_hz) && sample_rate_hz > 0 && sample_rate_hz <= 10000)) {
    return fail(fmt::format("sample rate must be in (0, 10000] Hz, got {}", sample_rate_hz));
  }
  if (!(std::isfinite(duration_s) && duration_s > 0)) {
    return fail(fmt::format("duration must be > 0 s, got {}", duration_s));
  }
  if (duration_s * sample_rate_hz < 1) {
    return fail(
        fmt::format("duration {} s at {} Hz gives no sample", duration_s, sample_rate_hz));
  }
  if (duration_s * sample_rate_hz > 1e10) {
    return fail(fmt::format("duration {} s at {} Hz gives more than 1e10 samples",
                            duration_s, sample_rate_hz));
  }
  if (!logger.IsValid(sample_rate_hz, duration_s, error)) return false;
  if (noise_snr_db && !std::isfinite(*noise_snr_db)) {
    return fail(fmt::format("noise SNR must be finite dB, got {}", *noise_snr_db));
  }
  if (!(std::isfinite(min_input_rate_hz) && min_input_rate_hz > 0 && min_input_rate_hz <= 1e5)) {
    return fail(
        fmt::format("min input rate must be in (0, 1e5] Hz, got {}", min_input_rate_hz));
  }
  if (!(std::isfinite(settle_time_s) && settle_time_s >= 0 && settle_time_s <= 3600)) {
    return fail(fmt::format("settle time must be 0-3600 s, got {:g}", settle_time_s));
  }
  for (const Fault& fault : faults) {
    if (!(fault.reduction >= 0 && fault.reduction < 1)) {
      return fail(
          fmt::format("fault {} must have a reduction in [0, 1)", FaultToString(fault)));
    }
  }
  std::string road_error;
  if (!road.IsValid(&road_error)) return fail("road: " + road_error);
  return nonlinearity.IsValid(error) && flex.IsValid(error);
}

SimulationSummary Simulate(const Vehicle& vehicle, const SensorLayout& layout,
                           const SimulationOptions& options, SampleSink* sink) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("simulation options: " + error);
  if (!layout.IsValid(&error)) ThrowBadInput("sensor layout: " + error);
  if (!vehicle.IsValid(&error))
    ThrowBadInput(fmt::format("vehicle {}: {}", vehicle.name, error));
  const Vehicle faulty = ApplyFaults(vehicle, options.faults);
  const LiftedModel model = BuildLiftedModel(faulty, layout, options);
  if (!options.noise_snr_db) return Run(model, faulty, options, Eigen::VectorXd(), sink);
  // First pass: the noise-free signal RMS of each channel sets its noise level.
  const SimulationSummary clean = Run(model, faulty, options, Eigen::VectorXd(), nullptr);
  const double ratio = std::pow(10.0, -*options.noise_snr_db / 20.0);
  Eigen::VectorXd sigma(layout.size());
  for (int s = 0; s < layout.size(); ++s) sigma(s) = clean.signal_rms[s] * ratio;
  return Run(model, faulty, options, sigma, sink);
}

std::string SimulationSummary::Report(const SensorLayout& layout) const {
  std::string out = fmt::format(
      "Ride (noise-free response, {} samples at {:g} Hz)\n"
      "  body acceleration at CG: {:.3f} m/s² RMS, {:.3f} m/s² Wk-weighted: {}{}\n",
      samples, sample_rate_hz, ride.cg_acceleration_rms, ride.cg_weighted_acceleration_rms,
      ride.comfort_band,
      ride.cg_weighted_acceleration_rms > kComfortLimit ? " (above 0.315)" : "");
  out += fmt::format("  {:<6} {:>14} {:>18} {:>18}\n", "corner", "body acc RMS",
                     "peak wheel defl.", "peak susp. travel");
  for (Corner c : kAllCorners) {
    const CornerRide& r = ride.corners[Index(c)];
    out +=
        fmt::format("  {:<6} {:>10.3f} m/s² {:>13.1f} mm{} {:>13.1f} mm{}\n",
                    CornerName(c), r.body_acceleration_rms, 1e3 * r.peak_wheel_deflection,
                    r.peak_wheel_deflection > kWheelDeflectionLimit ? "!" : " ",
                    1e3 * r.peak_suspension_travel,
                    r.peak_suspension_travel > kSuspensionTravelLimit ? "!" : " ");
  }
  out += fmt::format(
      "  limits: wheel deflection {:.1f} mm, suspension travel {:.1f} mm "
      "(! = exceeded)\n",
      1e3 * kWheelDeflectionLimit, 1e3 * kSuspensionTravelLimit);
  out += "  sensor signal RMS / noise RMS (m/s²):";
  for (int s = 0; s < layout.size(); ++s) {
    out += fmt::format(" {} {:.3f}/{:.3f}", layout.sensors[s].name, signal_rms[s],
                       noise_rms[s]);
  }
  return out + "\n";
}

std::string TruthJson(const Vehicle& nominal, const SensorLayout& layout,
                      const SimulationOptions& options,
                      const SimulationSummary& summary) {
  const Vehicle faulty = ApplyFaults(nominal, options.faults);
  nlohmann::ordered_json doc;
  doc["vehicle"] = internal::VehicleJson(faulty);
  doc["nominal_vehicle"] = internal::VehicleJson(nominal);
  doc["faults"] = nlohmann::ordered_json::array();
  for (const Fault& fault : options.faults) {
    doc["faults"].push_back({{"corner", CornerName(fault.corner)},
                             {"part", PartName(fault.part)},
                             {"reduction", fault.reduction}});
  }
  auto& sim = doc["simulation"];
  sim["duration_s"] = options.duration_s;
  sim["sampling_rate_hz"] = options.sample_rate_hz;
  sim["road"] = DescribeRoad(options.road);
  sim["speed_m_per_s"] = options.road.speed_m_s;
  if (!options.road.speed_profile.empty()) {
    sim["speed_profile"] = {{"times_s", options.road.speed_profile.times_s},
                            {"speeds_m_s", options.road.speed_profile.speeds_m_s}};
  }
  sim["noise_snr_db"] = options.noise_snr_db
                            ? nlohmann::ordered_json(*options.noise_snr_db)
                            : nlohmann::ordered_json(nullptr);
  sim["seed"] = options.seed;
  sim["samples"] = summary.samples;
  sim["anti_alias"] = options.anti_alias || layout.HasWheelSensor();
  if (options.logger.active()) {
    const LoggerEffects& l = options.logger;
    sim["logger"] = {{"clock_jitter_s", l.clock_jitter_s}, {"gaps", l.gaps},
                     {"gap_s", l.gap_s},                   {"units", l.units},
                     {"time_unit", TimeUnitName(l.time_unit)}, {"gravity", l.gravity}};
  }
  doc["sensors"] = internal::LayoutJson(layout);
  doc["modes"] = internal::ModesJson(layout, ComputeModes(faulty, layout));
  auto& ride = doc["ride"];
  ride["cg_acceleration_rms"] = summary.ride.cg_acceleration_rms;
  ride["cg_weighted_acceleration_rms"] = summary.ride.cg_weighted_acceleration_rms;
  ride["comfort_band"] = summary.ride.comfort_band;
  for (Corner c : kAllCorners) {
    const CornerRide& r = summary.ride.corners[Index(c)];
    ride["corners"][CornerName(c)] = {
        {"body_acceleration_rms", r.body_acceleration_rms},
        {"peak_wheel_deflection", r.peak_wheel_deflection},
        {"peak_suspension_travel", r.peak_suspension_travel}};
  }
  const SuspensionNonlinearity& n = options.nonlinearity;
  doc["nonlinearity"] = {{"rebound_factor", n.rebound_factor},
                         {"bound_factor", n.bound_factor},
                         {"knee_velocity_m_s", n.knee_velocity_m_s},
                         {"knee_slope", n.knee_slope},
                         {"progression", n.progression},
                         {"bump_clearance_m", n.bump_clearance_m},
                         {"bump_stop_factor", n.bump_stop_factor}};
  doc["body_flex"] = {{"frequency_hz", options.flex.frequency_hz},
                      {"damping_ratio", options.flex.damping_ratio},
                      {"mass_fraction", options.flex.mass_fraction}};
  for (Corner c : kAllCorners) {
    doc["equivalent_linear"][CornerName(c)] = {
        {"spring_stiffness", summary.equivalent_spring_stiffness[Index(c)]},
        {"damper_coefficient", summary.equivalent_damper_coefficient[Index(c)]}};
  }
  return internal::DumpFinite(doc, 2, "the truth file");
}

}  // namespace suspcal
