// Small statistics shared by the library's estimators and the benchmarks.
#ifndef SUSPCAL_INTERNAL_STATISTICS_H_
#define SUSPCAL_INTERNAL_STATISTICS_H_

#include <algorithm>
#include <cmath>
#include <vector>

namespace suspcal::internal {

// The median: the middle value, or the mean of the two middle values for an even count;
// NaN for none.
inline double Median(std::vector<double> values) {
  if (values.empty()) return NAN;
  const size_t half = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + half, values.end());
  if (values.size() % 2 == 1) return values[half];
  return 0.5 * (values[half] + *std::max_element(values.begin(), values.begin() + half));
}

// 1.4826 x the median absolute deviation from `centre`: the standard deviation for
// normal data (Rousseeuw & Croux, JASA 88(424), 1993).
inline double RobustStd(const std::vector<double>& values, double centre) {
  std::vector<double> deviation;
  for (double x : values) deviation.push_back(std::abs(x - centre));
  return 1.4826 * Median(deviation);
}

// Regularised upper incomplete gamma function Q(a, x).
double UpperGamma(double a, double x);

// Regularised incomplete beta function I_x(a, b).
double IncompleteBeta(double a, double b, double x);

// z with P(Z > z) = p for a standard normal Z.
double UpperNormalQuantile(double p);

// t with P(T > t) = p for Student's T of `dof` (> 0, not necessarily whole) degrees of
// freedom.
double UpperStudentQuantile(double p, double dof);

// Upper tail of the chi² distribution, P(X >= x) for dof degrees of freedom.
double ChiSquareUpperTail(double x, int dof);

// The high median: the value of rank n / 2 (from 0) in ascending order, the median for an
// odd count and the upper of the two middle values for an even one; NaN for none. The
// benchmarks' tables are of it.
inline double HighMedian(std::vector<double> values) {
  if (values.empty()) return NAN;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// The root mean square of `values`; NaN for none.
inline double Rms(const std::vector<double>& values) {
  if (values.empty()) return NAN;
  double sum = 0;
  for (double x : values) sum += x * x;
  return std::sqrt(sum / static_cast<double>(values.size()));
}

}  // namespace suspcal::internal

#endif  // SUSPCAL_INTERNAL_STATISTICS_H_
