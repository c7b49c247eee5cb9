#include "suspcal/simulation/road.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "suspcal/error.h"
#include "test_util.h"

namespace suspcal {
namespace {

// Road heights under each wheel: zr' = -wc zr + u integrated exactly over each held step.
std::vector<std::vector<double>> RoadHeights(const RoadOptions& road, double wheelbase,
                                             double step, int steps, std::uint64_t seed) {
  RoadGenerator generator(road, wheelbase, step, seed, 0.0);
  Eigen::MatrixXd u(kNumCorners, steps);
  generator.Next(u);
  const double wc = RoadCutoff(road);
  const double decay = std::exp(-wc * step);
  const double gain = wc > 0 ? (1 - decay) / wc : step;
  std::vector<std::vector<double>> z(kNumCorners, std::vector<double>(steps));
  for (int i = 0; i < kNumCorners; ++i) {
    double height = 0;
    for (int k = 0; k < steps; ++k) z[i][k] = height = decay * height + gain * u(i, k);
  }
  return z;
}

TEST(Iso8608, ClassReferencePsdIsTheGeometricMean) {
  // 16e-6 m³ for A ... 262144e-6 m³ for H, not 1..256e-6 (a common slip).
  EXPECT_DOUBLE_EQ(Iso8608ReferencePsd('A'), 16e-6);
  EXPECT_DOUBLE_EQ(Iso8608ReferencePsd('C'), 256e-6);
  EXPECT_DOUBLE_EQ(Iso8608ReferencePsd('H'), 262144e-6);
  EXPECT_DOUBLE_EQ(Iso8608Psd('C', 0.2), 64e-6);
  EXPECT_THROW(Iso8608ReferencePsd('I'), Error);
  // Velocity PSD (2 pi n0)² Gd(n0) v; the white road's default equals class C at 15 m/s.
  EXPECT_NEAR(Iso8608VelocityPsd('C', 15), RoadOptions().white_velocity_psd, 1e-7);
}

TEST(Iso8608, GeneratedProfilePsdFollowsGdOfN) {
  RoadOptions road = ParseRoad("iso8608:C", 15.0);
  const double step = 1e-3, fs = 1 / step, v = road.speed_m_s;
  const int segment = 1 << 14;
  const auto z = RoadHeights(road, 2.814, step, 400 * 1000, 3);
  const std::vector<double> psd = testing::WelchPsd(z[0], fs, segment);  // m²/Hz
  // In octave bands of spatial frequency n in [0.05, 0.8] cycles/m (0.75-12 Hz at 15
  // m/s): Gd(n) = v G(f) with f = n v. The cut-off at n_c = 0.011 lowers the lowest band
  // by at most 5 %; statistical scatter of a band is about 3 %.
  for (double n = 0.05; n < 0.8; n *= 2) {
    SCOPED_TRACE(n);
    const double measured = v * testing::BandMean(psd, fs, segment, n * v, 2 * n * v);
    // Band average of Gd over [n, 2n] for Gd ~ n^-2: Gd(n0) n0² / (n 2n).
    const double expected = Iso8608ReferencePsd('C') * 0.01 / (2 * n * n);
    EXPECT_NEAR(measured / expected, 1.0, 0.10);
  }
  // The 16x too smooth pitfall would be far outside: class A is 16x below class C.
}

TEST(Iso8608, LeftAndRightTracksAreIndependent) {
  const RoadOptions road = ParseRoad("iso8608:D", 20.0);
  RoadGenerator generator(road, 2.8, 1e-3, 11, 0.0);
  Eigen::MatrixXd u(kNumCorners, 200000);
  generator.Next(u);
  const double rho = u.row(0).dot(u.row(1)) / (u.row(0).norm() * u.row(1).norm());
  EXPECT_LT(std::abs(rho), 0.01);
}

TEST(Iso8608, RearWheelsFollowFrontWithTheWheelbaseDelay) {
  // Delay (l1 + l2) / v = 2.814 / 15 = 187.6 ms: 187.6 steps of 1 ms, a fractional delay.
  const double wheelbase = 2.814, step = 1e-3;
  const RoadOptions road = ParseRoad("iso8608:C", 15.0);
  RoadGenerator generator(road, wheelbase, step, 5, 0.0);
  const int n = 300000;
  Eigen::MatrixXd u(kNumCorners, n);
  generator.Next(u);
  // Smooth both velocity sequences with the same 25-step moving average: their
  // cross-correlation is then a broad symmetric peak whose centroid locates the delay to
  // a small fraction of a step.
  auto smooth = [](const Eigen::RowVectorXd& x) {
    Eigen::RowVectorXd y = Eigen::RowVectorXd::Zero(x.size());
    double sum = 0;
    for (Eigen::Index k = 0; k < x.size(); ++k) {
      sum += x(k) - (k >= 25 ? x(k - 25) : 0.0);
      y(k) = sum;
    }
    return y;
  };
  const Eigen::RowVectorXd front = smooth(u.row(0)), rear = smooth(u.row(2));
  const int lag_min = 150, lag_max = 230;
  std::vector<double> r(lag_max - lag_min + 1);
  for (int lag = lag_min; lag <= lag_max; ++lag) {
    r[lag - lag_min] =
        front.segment(1000, n - 2000).dot(rear.segment(1000 + lag, n - 2000));
  }
  const int peak = static_cast<int>(std::max_element(r.begin(), r.end()) - r.begin());
  double weight = 0, moment = 0;
  for (size_t k = 0; k < r.size(); ++k) {
    if (r[k] > 0.3 * r[peak]) {
      weight += r[k];
      moment += r[k] * (lag_min + static_cast<double>(k));
    }
  }
  const double lag = moment / weight;
  EXPECT_NEAR(lag * step, wheelbase / 15.0, 0.05 * step);
  // Left rear follows left front, not right front.
  const double cross =
      smooth(u.row(1)).segment(1000, n - 2000).dot(rear.segment(1000 + 188, n - 2000));
  EXPECT_LT(std::abs(cross), 0.05 * r[peak]);
}

TEST(WhiteRoad, StandingWheelsAreIndependentWithTheRequestedVelocityPsd) {
  RoadOptions road;  // white, standing
  road.white_velocity_psd = 2e-3;
  const double step = 1e-2;
  RoadGenerator generator(road, 2.8, step, 9, 0.0);
  Eigen::MatrixXd u(kNumCorners, 400000);
  generator.Next(u);
  for (int i = 0; i < kNumCorners; ++i) {
    // Held samples of variance s²: one-sided PSD 2 s² h.
    const double variance = u.row(i).squaredNorm() / u.cols();
    EXPECT_NEAR(2 * variance * step / road.white_velocity_psd, 1.0, 0.01);
  }
  const Eigen::MatrixXd corr = u * u.transpose() / u.cols();
  for (int i = 0; i < kNumCorners; ++i) {
    for (int j = i + 1; j < kNumCorners; ++j) {
      EXPECT_LT(std::abs(corr(i, j)) / std::sqrt(corr(i, i) * corr(j, j)), 0.01);
    }
  }
}

TEST(Road, SameSeedSameRoadOtherSeedOtherRoad) {
  const RoadOptions road = ParseRoad("iso8608:B", 10.0);
  Eigen::MatrixXd a(kNumCorners, 1000), b(kNumCorners, 1000), c(kNumCorners, 1000);
  RoadGenerator(road, 2.8, 1e-3, 42, 0.0).Next(a);
  RoadGenerator(road, 2.8, 1e-3, 42, 0.0).Next(b);
  RoadGenerator(road, 2.8, 1e-3, 43, 0.0).Next(c);
  EXPECT_EQ(a, b);
  EXPECT_GT((a - c).norm(), 0.1 * a.norm());
}

TEST(Bump, ProfileRisesToItsHeightUnderFrontThenRearWheels) {
  const RoadOptions road = ParseRoad("bump", std::nullopt);
  EXPECT_NEAR(road.speed_m_s, 8 / 3.6, 1e-12);
  const double wheelbase = 2.814, step = 1e-3;
  const auto z = RoadHeights(road, wheelbase, step, 3000, 1);
  // Front wheels: top of the bump (50 mm) when half its length is passed.
  const double front_top = road.bump_time + 0.5 * road.bump_length / road.speed_m_s;
  const double rear_top = front_top + wheelbase / road.speed_m_s;
  EXPECT_NEAR(z[0][static_cast<int>(std::lround(front_top / step))], 0.05, 1e-4);
  EXPECT_NEAR(z[1][static_cast<int>(std::lround(front_top / step))], 0.05, 1e-4);
  EXPECT_NEAR(z[2][static_cast<int>(std::lround(rear_top / step))], 0.05, 1e-4);
  EXPECT_DOUBLE_EQ(z[2][static_cast<int>(std::lround(front_top / step))], 0.0);
  EXPECT_NEAR(z[0].back(), 0.0, 1e-12);  // back to level after the bump
}

TEST(Road, RefusesImpossibleOptions) {
  EXPECT_THROW(ParseRoad("gravel", std::nullopt), Error);
  EXPECT_THROW(ParseRoad("iso8608:Z", std::nullopt), Error);
  EXPECT_THROW(ParseRoad("iso8608:C", 0.0), Error);
  EXPECT_THROW(ParseRoad("bump", -1.0), Error);
  EXPECT_THROW(ParseRoad("white", std::nan("")), Error);
}

// The integrated velocities (heights without the cut-off) of each wheel.
Eigen::MatrixXd Heights(const RoadOptions& road, double wheelbase, double step, int steps) {
  RoadGenerator generator(road, wheelbase, step, 11, 0.0);
  Eigen::MatrixXd u(kNumCorners, steps);
  generator.Next(u);
  Eigen::MatrixXd h(kNumCorners, steps);
  for (int i = 0; i < kNumCorners; ++i) {
    double sum = 0;
    for (int k = 0; k < steps; ++k) h(i, k) = sum += step * u(i, k);
  }
  return h;
}

// With a speed profile the rear wheels drive over the front ones' road: the rear
// height at each step is the front's where the front wheels were wheelbase behind, and
// the velocity's density is the constant speed's.
TEST(SpeedProfile, RearWheelsReadTheFrontRoadWheelbaseBehind) {
  const double wheelbase = 2.8, step = 1e-3;
  const int steps = 100000;
  RoadOptions road = ParseRoad("iso8608:C", 10.0);
  road.speed_profile = SpeedRamp(8, 12, steps * step);
  road.speed_m_s = road.speed_profile.Mean(steps * step);
  EXPECT_NEAR(road.speed_m_s, 10, 1e-12);
  const Eigen::MatrixXd h = Heights(road, wheelbase, step, steps);
  // The front wheels' distance at the end of each step.
  std::vector<double> x(steps);
  double driven = 0;
  for (int k = 0; k < steps; ++k) x[k] = driven += road.speed_profile.At((k + 0.5) * step) * step;
  // h_rear(k) - h_front(where the front was wheelbase behind) is the height between
  // the rear and front wheels' starts, the same at every step.
  double offset[2] = {NAN, NAN};
  int checked = 0;
  for (int k = 2000; k < steps; k += 997) {
    const double behind = x[k] - wheelbase;
    const int j = static_cast<int>(std::lower_bound(x.begin(), x.end(), behind) - x.begin());
    ASSERT_GT(j, 0);
    const double t = (behind - x[j - 1]) / (x[j] - x[j - 1]);
    for (int side = 0; side < 2; ++side) {
      const int front = side == 0 ? Index(Corner::kFL) : Index(Corner::kFR);
      const int rear = side == 0 ? Index(Corner::kRL) : Index(Corner::kRR);
      const double d = h(rear, k) - ((1 - t) * h(front, j - 1) + t * h(front, j));
      if (std::isnan(offset[side])) offset[side] = d;
      EXPECT_NEAR(d, offset[side], 1e-9) << "step " << k;
    }
    ++checked;
  }
  EXPECT_GT(checked, 90);
  // The front wheels' velocity: the constant speed's density at the mean speed.
  double power = 0;
  for (int k = 1; k < steps; ++k) power += std::pow((h(0, k) - h(0, k - 1)) / step, 2);
  const double expected = Iso8608VelocityPsd('C', road.speed_m_s) / (2 * step);
  EXPECT_NEAR(power / (steps - 1) / expected, 1.0, 0.03);
}

TEST(SpeedProfile, IsReadAndCheckedByLine) {
  const std::string path = ::testing::TempDir() + "/profile.csv";
  std::ofstream(path) << "time,speed\n0,10\n60,20\n";
  const SpeedProfile p = ReadSpeedProfile(path);
  EXPECT_DOUBLE_EQ(p.At(30), 15);
  EXPECT_DOUBLE_EQ(p.At(-1), 10);
  EXPECT_DOUBLE_EQ(p.At(100), 20);
  EXPECT_DOUBLE_EQ(p.Mean(120), (60 * 15 + 60 * 20) / 120.0);
  for (const auto& [text, words] :
       {std::pair<std::string, std::string>{"0,10\n0,12\n", ":2: the speed profile's times"},
        {"0,10\n5,-1\n", ":2: the speed profile's speeds"},
        {"0,10\n5,x\n", ":2: a speed profile row"}}) {
    std::ofstream(path) << text;
    try {
      ReadSpeedProfile(path);
      ADD_FAILURE() << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  }
  RoadOptions white;
  white.speed_profile = SpeedRamp(1, 2, 10);
  std::string error;
  EXPECT_FALSE(white.IsValid(&error));
  EXPECT_NE(error.find("iso8608"), std::string::npos) << error;
}

}  // namespace
}  // namespace suspcal
