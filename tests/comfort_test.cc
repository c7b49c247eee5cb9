#include "suspcal/simulation/comfort.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

namespace suspcal {
namespace {

TEST(Comfort, WkGainsAtTheCheckFrequencies) {
  // ISO 2631-1 Annex A values.
  const std::pair<double, double> checks[] = {{0.5, 0.418}, {1.0, 0.482},  {4.0, 0.967},
                                              {6.3, 1.054}, {12.5, 0.902}, {80.0, 0.132}};
  for (const auto& [f, gain] : checks) {
    SCOPED_TRACE(f);
    EXPECT_NEAR(std::abs(WkWeighting(f)), gain, 0.01 * gain);
  }
}

TEST(Comfort, StateSpaceFilterHasTheWkResponse) {
  const WeightingFilter w = WkWeightingFilter();
  ASSERT_EQ(w.a.rows(), 8);
  for (double f : {0.1, 0.5, 2.0, 5.0, 12.5, 40.0}) {
    SCOPED_TRACE(f);
    const std::complex<double> s(0, 2 * 3.141592653589793 * f);
    const Eigen::MatrixXcd resolvent =
        (s * Eigen::MatrixXcd::Identity(8, 8) - w.a.cast<std::complex<double>>())
            .inverse();
    const std::complex<double> h = (w.c.cast<std::complex<double>>() * resolvent *
                                    w.b.cast<std::complex<double>>())(0) +
                                   w.d;
    EXPECT_NEAR(std::abs(h - WkWeighting(f)), 0.0, 1e-9 * std::abs(WkWeighting(f)));
  }
}

TEST(Comfort, BandsOfIso2631) {
  EXPECT_EQ(ComfortBand(0.2), "not uncomfortable");
  EXPECT_EQ(ComfortBand(0.4), "a little uncomfortable");
  EXPECT_EQ(ComfortBand(0.55), "a little uncomfortable to fairly uncomfortable");
  EXPECT_EQ(ComfortBand(1.1), "uncomfortable");
  EXPECT_EQ(ComfortBand(3.0), "extremely uncomfortable");
}

}  // namespace
}  // namespace suspcal
