#include "suspcal/monitor/distributions.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "internal/statistics.h"
#include "suspcal/error.h"

namespace suspcal {

using internal::IncompleteBeta;

double MonitorPValue(double chi2, int dof, double covariance_dof) {
  if (!(covariance_dof > dof - 1)) {
    ThrowBadInput(fmt::format("the covariance's {} degrees of freedom are too few for {}",
                              covariance_dof, dof));
  }
  if (!(chi2 > 0)) return 1;
  // chi2 = p F with F ~ F(p, m), m = nu - p + 1: P(F >= f) = I_{m / (m + p f)}(m/2, p/2).
  const double m = covariance_dof - dof + 1;
  return IncompleteBeta(0.5 * m, 0.5 * dof, m / (m + chi2));
}

double MonitorThreshold(int dof, double covariance_dof, double false_alarm) {
  if (!(false_alarm > 0 && false_alarm < 1)) {
    ThrowBadInput(
        fmt::format("a false-alarm rate must be in (0, 1), got {}", false_alarm));
  }
  double lo = 0, hi = 10.0 * dof + 100;
  while (MonitorPValue(hi, dof, covariance_dof) > false_alarm) hi *= 2;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (MonitorPValue(mid, dof, covariance_dof) > false_alarm ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double LocationPValue(double chi2, int dof, double covariance_dof, int free_directions) {
  if (!(dof >= 1 && free_directions >= 0 && free_directions < dof &&
        covariance_dof > dof - 1)) {
    ThrowBadInput(fmt::format(
        "a location statistic needs 0 <= free directions < dof and more than dof - 1 "
        "degrees of freedom of its covariance, got {}, {} and {}",
        free_directions, dof, covariance_dof));
  }
  if (!(chi2 > 0)) return 1;
  const double nu = covariance_dof;
  const int left = dof - free_directions;  // p'
  const double m = nu - dof + 1, m_left = nu - left + 1;
  // The statistic over m / m' is F(1, m') / (1 - b); P(F(1, m') >= y) is MonitorPValue
  // with nu = m'.
  const double scaled = chi2 * m_left / m;
  const int q = left - 1;
  if (q == 0) return MonitorPValue(scaled, 1, m_left);
  // The mean over b ~ Beta(a, c), a = q / 2, c = n / 2, n = nu - q + 1, in its logit
  // y = ln(b / (1 - b)), whose density b^a (1 - b)^c / B(a, c) is smooth and unimodal at
  // ln(a / c) however concentrated b is; composite Simpson over the mode ± 12 of its
  // widths, with room for the tails' exponential decay, exp(a y) and exp(-c y), to
  // e^-40.
  constexpr int kIntervals = 512;
  const double a = 0.5 * q, c = 0.5 * (nu - q + 1);
  const double log_beta = std::lgamma(a) + std::lgamma(c) - std::lgamma(a + c);
  const double mode = std::log(a / c), width = std::sqrt(1 / a + 1 / c);
  const double low = mode - 12 * width - 40 / a, high = mode + 12 * width + 40 / c;
  const double step = (high - low) / kIntervals;
  double sum = 0;
  for (int k = 0; k <= kIntervals; ++k) {
    const double y = low + k * step;
    // ln b and ln(1 - b) without cancellation.
    const double log_b = -std::log1p(std::exp(-y)), log_rest = -std::log1p(std::exp(y));
    const double density = std::exp(a * log_b + c * log_rest - log_beta);
    const double weight = k == 0 || k == kIntervals ? 1 : (k % 2 == 1 ? 4 : 2);
    sum += weight * density * MonitorPValue(scaled * std::exp(log_rest), 1, m_left);
  }
  return std::clamp(sum * step / 3, 0.0, 1.0);
}

double DirectionalThreshold(int dof, double covariance_dof, double false_alarm, int parts,
                            AlarmSide side, int free_directions) {
  if (!(false_alarm > 0 && false_alarm < 1) || parts < 1) {
    ThrowBadInput(
        fmt::format("a directional alarm needs a false-alarm rate in (0, 1) and a part, "
                    "got {} and {}",
                    false_alarm, parts));
  }
  // Šidák's level for each part (eq. 9.15), twice it for losses alone (eq. 9.15b).
  const double per_part =
      -std::expm1(std::log1p(-false_alarm) / parts) * (side == AlarmSide::kLoss ? 2 : 1);
  if (per_part >= 1) return 0;  // every statistic alarms: the rate asked is that high
  // Regula falsi (the Illinois variant) on ln P(x) - ln level, which is nearly linear
  // in x, from a bracket widened until it holds the level.
  auto excess = [&](double x) {
    const double tail = LocationPValue(x, dof, covariance_dof, free_directions);
    return std::log(std::max(tail, 1e-300)) - std::log(per_part);
  };
  double lo = 1, hi = 30;
  double f_lo = excess(lo), f_hi = excess(hi);
  while (f_lo <= 0) f_lo = excess(lo *= 0.5);
  while (f_hi > 0) f_hi = excess(hi *= 2);
  int last_moved = 0;  // the end moved last: 1 lo, -1 hi
  for (int k = 0; k < 100 && hi - lo > 1e-10 * hi; ++k) {
    const double x = hi - f_hi * (hi - lo) / (f_hi - f_lo), f = excess(x);
    if (f > 0) {
      lo = x;
      f_lo = f;
      if (last_moved == 1) f_hi *= 0.5;
      last_moved = 1;
    } else {
      hi = x;
      f_hi = f;
      if (last_moved == -1) f_lo *= 0.5;
      last_moved = -1;
    }
    if (f == 0) return x;
  }
  return 0.5 * (lo + hi);
}

}  // namespace suspcal
