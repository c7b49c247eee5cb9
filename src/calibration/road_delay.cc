#include "suspcal/calibration/road_delay.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <complex>

#include "internal/parallel.h"
#include "simulation/internal/vehicle_spectrum.h"
#include "suspcal/error.h"
#include "suspcal/simulation/road.h"

namespace suspcal {
namespace {

using Complex = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;
// Grid points per period of the delay's phase at the band's top frequency: the profile
// swings with that period, so the grid's best point lies in the best minimum's basin.
constexpr int kGridPerPeriod = 8;
// Local minima of the grid refined, the best first.
constexpr int kRefinedMinima = 3;
// Golden-section steps of each refinement: the bracket shrinks to 0.618^30 ~ 6e-7 of
// two grid steps.
constexpr int kGoldenSteps = 30;
// Newton steps of the levels at one delay, and the fall of the deviance below
// which they have settled: a level the record does not have sinks towards its floor
// for ever, at a vanishing gain.
// The grid's fits only rank the delays; the refinements' give the curvature.
constexpr int kMaxNewtonSteps = 60;
constexpr double kSettled = 1e-3;
constexpr double kGridSettled = 0.1;
// Log levels are held within these of their start: an input or a channel's noise the
// record does not have goes to its floor (e^-12 ~ 6e-6 of the start, an input that
// gives that much of the record's power, a noise 72 dB below a channel's power), not to
// minus infinity.
constexpr double kLogFloor = -12;
constexpr double kLogCeiling = 10;

// What the profile needs of the record and the vehicle, per bin of the band.
struct ProfileData {
  std::vector<double> omega;                 // rad/s
  std::vector<Eigen::MatrixXcd> response;    // sensors x wheels, per unit road height
  std::vector<Eigen::MatrixXcd> measured;    // the Welch estimate
  std::vector<double> log_det_measured;
  double worth = 0;      // independent spectra per bin: samples / segment
  double wheelbase = 0;  // m
};

// Standing (delay 0): each wheel's own input. Else the left and right tracks, the rear
// wheels driven after `delay`, and the rear wheels' own inputs beside them.
Eigen::MatrixXcd InputColumns(const Eigen::MatrixXcd& g, double omega, double delay) {
  if (delay == 0) return g;
  const Complex lag = std::polar(1.0, -omega * delay);
  Eigen::MatrixXcd v(g.rows(), kNumCorners);
  v.col(0) = g.col(Index(Corner::kFL)) + lag * g.col(Index(Corner::kRL));
  v.col(1) = g.col(Index(Corner::kFR)) + lag * g.col(Index(Corner::kRR));
  v.col(2) = g.col(Index(Corner::kRL));
  v.col(3) = g.col(Index(Corner::kRR));
  return v;
}

// The road height's cut-off as the record's model has it: 1 / (w² + wc²) scales the
// road velocity's white density into the height's.
double CutoffScale(double omega, double delay, double wheelbase) {
  RoadOptions road;
  road.speed_m_s = delay > 0 ? wheelbase / delay : 0;
  const double cutoff = RoadCutoff(road);
  return 1 / (omega * omega + cutoff * cutoff);
}

// The levels' log values: the inputs' densities, then each channel's noise density.
struct LevelFit {
  Eigen::VectorXd log_levels;
  double deviance = 0;
};

// At `delay` and log levels `phi`: the deviance 2 w Σ_k [tr(S⁻¹Ŝ) - ln det(S⁻¹Ŝ) - m]
// and, when asked, its gradient and Hessian in phi, both / (2 w). With
// S = Σ_a α_a w_a w_aᴴ (w_a the inputs' columns c^½ V, then the unit vectors of the
// channels' noise; α_a = e^phi_a), A = S⁻¹, B = A - AŜA and C = AŜA:
//   g_a = α_a w_aᴴ B w_a,
//   H_ab = δ_ab g_a + α_a α_b (2 Re[(w_aᴴ A w_b)(w_bᴴ C w_a)] - |w_aᴴ A w_b|²).
// False when a model spectrum is not positive.
bool Evaluate(const ProfileData& data, double delay, const Eigen::VectorXd& phi,
              double* deviance, Eigen::VectorXd* gradient, Eigen::MatrixXd* hessian) {
  const int m = static_cast<int>(data.measured[0].rows());
  const int n = static_cast<int>(phi.size());
  const Eigen::VectorXd alpha = phi.array().exp();
  const int bins = static_cast<int>(data.omega.size());
  std::vector<double> terms(bins, 0);
  std::vector<Eigen::VectorXd> gradients(gradient ? bins : 0);
  std::vector<Eigen::MatrixXd> hessians(gradient ? bins : 0);
  std::vector<char> positive(bins, 1);
  internal::ParallelFor(bins, [&](int k) {
    Eigen::MatrixXcd w(m, n);
    w.leftCols(n - m) =
        std::sqrt(CutoffScale(data.omega[k], delay, data.wheelbase)) *
        InputColumns(data.response[k], data.omega[k], delay);
    w.rightCols(m).setIdentity();
    const Eigen::MatrixXcd s = w * alpha.cast<Complex>().asDiagonal() * w.adjoint();
    const Eigen::LLT<Eigen::MatrixXcd> llt(s);
    if (llt.info() != Eigen::Success) {
      positive[k] = 0;
      return;
    }
    const Eigen::MatrixXcd a = llt.solve(Eigen::MatrixXcd::Identity(m, m));
    const Eigen::MatrixXcd as = a * data.measured[k];
    double log_det = 0;
    for (int i = 0; i < m; ++i) log_det += 2 * std::log(std::real(llt.matrixL()(i, i)));
    terms[k] = std::real(as.trace()) + log_det - data.log_det_measured[k] - m;
    if (!gradient) return;
    const Eigen::MatrixXcd c = as * a;
    const Eigen::MatrixXcd p = w.adjoint() * a * w;
    const Eigen::MatrixXcd q = w.adjoint() * c * w;
    Eigen::VectorXd& g = gradients[k];
    Eigen::MatrixXd& h = hessians[k];
    g = alpha.cwiseProduct((p - q).diagonal().real());
    h.resize(n, n);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        h(i, j) = alpha(i) * alpha(j) *
                  (2 * std::real(p(i, j) * q(j, i)) - std::norm(p(i, j)));
      }
    }
    h.diagonal() += g;
  });
  if (std::find(positive.begin(), positive.end(), 0) != positive.end()) return false;
  double sum = 0;
  for (double t : terms) sum += t;
  *deviance = 2 * data.worth * sum;
  if (gradient) {
    gradient->setZero(n);
    hessian->setZero(n, n);
    for (int k = 0; k < bins; ++k) {
      *gradient += gradients[k];
      *hessian += hessians[k];
    }
  }
  return true;
}

// The levels that fit the record best at `delay`, by Newton's method with a
// Levenberg-Marquardt damping from `start`, each held within [floor, ceiling].
LevelFit FitLevels(const ProfileData& data, double delay, const Eigen::VectorXd& start,
                   const Eigen::VectorXd& floor, const Eigen::VectorXd& ceiling,
                   double settled) {
  LevelFit fit{start, 0};
  Eigen::VectorXd gradient;
  Eigen::MatrixXd hessian;
  if (!Evaluate(data, delay, fit.log_levels, &fit.deviance, &gradient, &hessian)) {
    ThrowComputation("the road delay's search reached a model spectrum that is not positive");
  }
  double damping = 1e-3;
  for (int step = 0; step < kMaxNewtonSteps; ++step) {
    Eigen::MatrixXd damped = hessian;
    damped.diagonal() += damping * hessian.diagonal().cwiseAbs().cwiseMax(1e-12);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(damped);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) {
      damping *= 10;
      if (damping > 1e8) break;
      continue;
    }
    const Eigen::VectorXd move = ldlt.solve(-gradient);
    const Eigen::VectorXd trial =
        (fit.log_levels + move.cwiseMax(-3).cwiseMin(3)).cwiseMax(floor).cwiseMin(ceiling);
    double deviance = 0;
    Eigen::VectorXd trial_gradient;
    Eigen::MatrixXd trial_hessian;
    if (Evaluate(data, delay, trial, &deviance, &trial_gradient, &trial_hessian) &&
        deviance <= fit.deviance) {
      const double fall = fit.deviance - deviance;
      fit = {trial, deviance};
      gradient = trial_gradient;
      hessian = trial_hessian;
      damping = std::max(damping / 2, 1e-9);
      if (fall < settled) break;
    } else {
      damping *= 10;
      if (damping > 1e8) break;
    }
  }
  return fit;
}

// The profile: the best deviance over the levels at each delay, each fit started from
// the last one's levels.
class Profile {
 public:
  Profile(ProfileData data, const Eigen::VectorXd& standing_start,
          Eigen::VectorXd delayed_start)
      : data_(std::move(data)),
        delayed_(std::move(delayed_start)),
        delayed_floor_(delayed_.array() + kLogFloor),
        delayed_ceiling_(delayed_.array() + kLogCeiling) {
    standing_deviance_ =
        FitLevels(data_, 0, standing_start, standing_start.array() + kLogFloor,
                  standing_start.array() + kLogCeiling, kSettled)
            .deviance;
  }

  // The delayed model's deviance at `delay`, less the standing one's, its levels
  // settled to `settled`.
  double At(double delay, double settled = kSettled) {
    const LevelFit fit =
        FitLevels(data_, delay, delayed_, delayed_floor_, delayed_ceiling_, settled);
    delayed_ = fit.log_levels;
    return fit.deviance - standing_deviance_;
  }

 private:
  ProfileData data_;
  double standing_deviance_ = 0;
  Eigen::VectorXd delayed_;  // the last fit's levels, the next one's start
  Eigen::VectorXd delayed_floor_, delayed_ceiling_;
};

// The record's bins in the options' band, and the vehicle's responses there.
ProfileData MakeProfileData(const Vehicle& vehicle, const SensorLayout& layout,
                            const CrossSpectrum& spectrum, const RoadDelayOptions& options) {
  ProfileData data;
  std::vector<double> frequencies;
  for (size_t k = 0; k < spectrum.frequencies.size(); ++k) {
    const double f = spectrum.frequencies[k];
    if (f < options.band_low_hz || f > options.band_high_hz) continue;
    frequencies.push_back(f);
    data.measured.push_back(spectrum.matrices[k]);
  }
  if (frequencies.size() < 2) {
    ThrowBadInput(fmt::format(
        "the road delay's band {}:{} Hz holds {} bins of the record's spectrum",
        options.band_low_hz, options.band_high_hz, frequencies.size()));
  }
  const int bins = static_cast<int>(frequencies.size());
  data.omega.resize(bins);
  data.response.resize(bins);
  data.log_det_measured.resize(bins);
  data.worth = static_cast<double>(spectrum.samples) / spectrum.segment;
  data.wheelbase = vehicle.wheelbase();
  std::vector<char> positive(bins, 1);
  internal::ParallelFor(bins, [&](int k) {
    data.omega[k] = 2 * kPi * frequencies[k];
    data.response[k] = internal::RoadHeightResponse(vehicle, layout, frequencies[k]);
    const Eigen::LLT<Eigen::MatrixXcd> llt(data.measured[k]);
    if (llt.info() != Eigen::Success) {
      positive[k] = 0;
      return;
    }
    double log_det = 0;
    for (Eigen::Index i = 0; i < llt.matrixL().rows(); ++i)
      log_det += 2 * std::log(std::real(llt.matrixL()(i, i)));
    data.log_det_measured[k] = log_det;
  });
  for (int k = 0; k < bins; ++k) {
    if (!positive[k]) {
      ThrowBadInput(fmt::format(
          "the record's spectrum at {:.3g} Hz is singular: a channel is constant or two "
          "channels are the same",
          frequencies[k]));
    }
  }
  return data;
}

// Start levels: every input at the density that gives the record's power at `delay`,
// each channel's noise at 1 % of its power.
Eigen::VectorXd StartLevels(const ProfileData& data, double delay) {
  const int m = static_cast<int>(data.measured[0].rows());
  double measured = 0, model = 0;
  Eigen::VectorXd power = Eigen::VectorXd::Zero(m);
  for (size_t k = 0; k < data.omega.size(); ++k) {
    measured += std::real(data.measured[k].trace());
    power += data.measured[k].diagonal().real();
    model += CutoffScale(data.omega[k], delay, data.wheelbase) *
             InputColumns(data.response[k], data.omega[k], delay).squaredNorm();
  }
  power /= static_cast<double>(data.omega.size());
  Eigen::VectorXd phi(kNumCorners + m);
  phi.head(kNumCorners).setConstant(std::log(measured / model));
  phi.tail(m) = (0.01 * power).array().log();
  return phi;
}

// The indices of `values`' local minima, the lowest first.
std::vector<int> LocalMinima(const std::vector<double>& values) {
  const int n = static_cast<int>(values.size());
  std::vector<int> minima;
  for (int i = 0; i < n; ++i) {
    if ((i == 0 || values[i] <= values[i - 1]) && (i == n - 1 || values[i] <= values[i + 1]))
      minima.push_back(i);
  }
  std::sort(minima.begin(), minima.end(),
            [&](int a, int b) { return values[a] < values[b]; });
  return minima;
}

// Golden-section search of the profile in [low, high] around a grid minimum.
std::pair<double, double> RefineMinimum(Profile* profile, double low, double high) {
  constexpr double kGolden = 0.6180339887498949;
  double a = low, b = high;
  double x1 = b - kGolden * (b - a), x2 = a + kGolden * (b - a);
  double f1 = profile->At(x1), f2 = profile->At(x2);
  for (int step = 0; step < kGoldenSteps; ++step) {
    if (f1 < f2) {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - kGolden * (b - a);
      f1 = profile->At(x1);
    } else {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + kGolden * (b - a);
      f2 = profile->At(x2);
    }
  }
  return f1 < f2 ? std::pair(x1, f1) : std::pair(x2, f2);
}

// sigma of the delay from the profile's curvature at its minimum (deviance = (τ - τ̂)² /
// σ² near it): the step is widened until the deviance rises by about one.
double CurvatureStd(Profile* profile, double delay, double deviance) {
  double h = 1e-5 * delay;
  for (int tries = 0; tries < 30; ++tries) {
    const double rise = (profile->At(delay + h) + profile->At(delay - h)) / 2 - deviance;
    if (rise > 0.5 || tries == 29) return rise > 0 ? h / std::sqrt(rise) : 0;
    h *= rise > 0 ? std::min(4.0, std::sqrt(1 / rise)) : 4.0;
  }
  return 0;
}

// The delay and its sigma from the spectral fit with the springs and dampers free: the
// profile's are given the vehicle file's values. A fit that cannot be made, or whose
// delay stops at its bound, leaves them as they are.
void Refine(const Vehicle& vehicle, const SensorLayout& layout, const CrossSpectrum& spectrum,
            const RoadDelayOptions& options, RoadDelay* delay) {
  RoadOptions road;
  road.speed_m_s = vehicle.wheelbase() / delay->delay_s;
  SpectralCalibrationOptions fit;
  fit.band_low_hz = options.band_low_hz;
  fit.band_high_hz = options.band_high_hz;
  fit.free_delay = true;
  try {
    const CalibrationSummary s = CalibrateFromSpectrum(vehicle, layout, spectrum, road, vehicle, fit);
    if (!s.road_delay || !s.road_delay->determined) return;
    delay->delay_s = s.road_delay->value;
    delay->std_s = s.road_delay->std_dev;
    delay->refined = true;
  } catch (const Error& e) {
    if (e.kind() != ErrorKind::kComputation) throw;
  }
}

}  // namespace

bool RoadDelayOptions::IsValid(std::string* error) const {
  if (!(min_speed_m_s > 0 && min_speed_m_s < max_speed_m_s && std::isfinite(max_speed_m_s))) {
    if (error) {
      *error = fmt::format("the searched speeds must satisfy 0 < min < max, got {}:{} m/s",
                           min_speed_m_s, max_speed_m_s);
    }
    return false;
  }
  if (!(band_low_hz > 0 && band_low_hz < band_high_hz && std::isfinite(band_high_hz))) {
    if (error) {
      *error = fmt::format("the band must satisfy 0 < low < high, got {}:{} Hz",
                           band_low_hz, band_high_hz);
    }
    return false;
  }
  if (!(min_deviance_gain >= 0 && std::isfinite(min_deviance_gain))) {
    if (error) *error = fmt::format("the deviance gain must be >= 0, got {}", min_deviance_gain);
    return false;
  }
  return true;
}

std::string RoadDelay::Report(double wheelbase) const {
  if (found) {
    return fmt::format(
        "road delay from the record: {:.5g} ± {:.2g} s{}, {:.4g} m/s for the {:.4g} m "
        "wheelbase (the delayed model beats the standing one by a deviance of {:.0f})",
        delay_s, std_s, refined ? "" : " given the vehicle file's values",
        wheelbase / delay_s, wheelbase, deviance_gain);
  }
  if (at_range_end) {
    return fmt::format(
        "no road delay found: the best delay, {:.4g} s, is at the end of the searched "
        "range; fitted standing",
        delay_s);
  }
  if (deviance_gain <= 0) {
    return fmt::format(
        "no road delay found: the standing model explains the record better than any "
        "delayed one (by a deviance of {:.0f}); fitted standing",
        -deviance_gain);
  }
  return fmt::format(
      "no road delay found: the best delayed model, at {:.4g} s, beats the standing one "
      "by a deviance of only {:.1f}; fitted standing",
      delay_s, deviance_gain);
}

RoadDelay FindRoadDelay(const Vehicle& vehicle, const SensorLayout& layout,
                        const CrossSpectrum& spectrum, const RoadDelayOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("invalid road delay options: " + error);
  if (!vehicle.IsValid(&error)) ThrowBadInput("invalid vehicle: " + error);
  if (!layout.IsValid(&error)) ThrowBadInput("invalid sensor layout: " + error);
  if (spectrum.frequencies.empty() || spectrum.segments < 2) {
    ThrowBadInput(fmt::format(
        "the road delay's search needs a spectrum of two segments or more over a band, "
        "got {} segments and {} bins",
        spectrum.segments, spectrum.frequencies.size()));
  }
  if (spectrum.matrices[0].rows() != layout.size()) {
    ThrowBadInput(fmt::format("the spectrum has {} channels, the layout {} sensors",
                              spectrum.matrices[0].rows(), layout.size()));
  }
  ProfileData data = MakeProfileData(vehicle, layout, spectrum, options);
  const double wheelbase = vehicle.wheelbase();
  const double shortest = wheelbase / options.max_speed_m_s;
  const double longest = wheelbase / options.min_speed_m_s;
  const double step = 1 / (kGridPerPeriod * options.band_high_hz);
  const Eigen::VectorXd standing_start = StartLevels(data, 0);
  Eigen::VectorXd delayed_start = StartLevels(data, std::sqrt(shortest * longest));
  Profile profile(std::move(data), standing_start, std::move(delayed_start));

  RoadDelay out;
  const int points = std::max(3, static_cast<int>(std::ceil((longest - shortest) / step)) + 1);
  for (int i = 0; i < points; ++i) {
    const double delay = shortest + (longest - shortest) * i / (points - 1);
    out.grid_delays_s.push_back(delay);
    out.grid_deviances.push_back(profile.At(delay, kGridSettled));
  }
  const std::vector<int> minima = LocalMinima(out.grid_deviances);
  double best = out.grid_deviances[minima[0]];
  out.delay_s = out.grid_delays_s[minima[0]];
  for (int r = 0; r < std::min<int>(kRefinedMinima, static_cast<int>(minima.size())); ++r) {
    const int i = minima[r];
    const double low = out.grid_delays_s[std::max(0, i - 1)];
    const double high = out.grid_delays_s[std::min(points - 1, i + 1)];
    const auto [delay, deviance] = RefineMinimum(&profile, low, high);
    if (deviance < best) {
      best = deviance;
      out.delay_s = delay;
    }
  }
  const double spacing = out.grid_delays_s[1] - out.grid_delays_s[0];
  out.at_range_end = out.delay_s - shortest < spacing || longest - out.delay_s < spacing;
  out.deviance_gain = -best;
  out.found = !out.at_range_end && out.deviance_gain > options.min_deviance_gain;
  if (!out.found) return out;
  out.std_s = CurvatureStd(&profile, out.delay_s, best);
  if (options.refine) Refine(vehicle, layout, spectrum, options, &out);
  return out;
}

}  // namespace suspcal
