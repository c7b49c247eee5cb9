#include "internal/statistics.h"

#include <cmath>

namespace suspcal::internal {

// Regularised upper incomplete gamma Q(a, x) (Numerical Recipes, 3rd ed., §6.2: series
// below a + 1, continued fraction above).
double UpperGamma(double a, double x) {
  if (x <= 0) return 1.0;
  const double log_prefactor = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1) {
    double term = 1 / a, sum = term;
    for (int k = 1; k < 1000 && std::abs(term) > 1e-16 * std::abs(sum); ++k) {
      term *= x / (a + k);
      sum += term;
    }
    return 1 - sum * std::exp(log_prefactor);
  }
  constexpr double kTiny = 1e-300;
  double b = x + 1 - a, c = 1 / kTiny, d = 1 / b, h = d;
  for (int k = 1; k < 1000; ++k) {
    const double an = -k * (k - a);
    b += 2;
    d = an * d + b;
    d = std::abs(d) < kTiny ? kTiny : d;
    c = b + an / c;
    c = std::abs(c) < kTiny ? kTiny : c;
    d = 1 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < 1e-16) break;
  }
  return std::exp(log_prefactor) * h;
}

namespace {

// Lentz's continued fraction of the incomplete beta function (Numerical Recipes, 3rd ed.,
// §6.4, eq. 6.4.5).
double BetaFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  auto guard = [](double v) { return std::abs(v) < kTiny ? kTiny : v; };
  double c = 1, d = 1 / guard(1 - (a + b) * x / (a + 1)), h = d;
  for (int m = 1; m < 1000; ++m) {
    const double even = m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m));
    d = 1 / guard(1 + even * d);
    c = guard(1 + even / c);
    h *= d * c;
    const double odd = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1));
    d = 1 / guard(1 + odd * d);
    c = guard(1 + odd / c);
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < 1e-15) break;
  }
  return h;
}

}  // namespace

// Regularised incomplete beta I_x(a, b), by the fraction on the side where it converges.
double IncompleteBeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1) / (a + b + 2)) return front * BetaFraction(a, b, x) / a;
  return 1 - front * BetaFraction(b, a, 1 - x) / b;
}

double ChiSquareUpperTail(double x, int dof) { return UpperGamma(0.5 * dof, 0.5 * x); }

// By bisection on erfc (exact to 1e-12).
double UpperNormalQuantile(double p) {
  double lo = -40, hi = 40;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double UpperStudentQuantile(double p, double dof) {
  // P(T > t) = I_{dof / (dof + t²)}(dof / 2, 1/2) / 2 for t > 0, decreasing in t: bisect.
  const auto tail = [dof](double t) {
    return 0.5 * IncompleteBeta(dof / 2, 0.5, dof / (dof + t * t));
  };
  double low = 0, high = 1;
  while (tail(high) > p && high < 1e6) high *= 2;
  for (int k = 0; k < 100; ++k) {
    const double mid = 0.5 * (low + high);
    (tail(mid) > p ? low : high) = mid;
  }
  return 0.5 * (low + high);
}

}  // namespace suspcal::internal
