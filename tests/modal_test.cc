#include "suspcal/vehicle/modal.h"

#include <gtest/gtest.h>

#include <cmath>

#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

const Mode& Find(const std::vector<Mode>& modes, ModeLabel label) {
  for (const Mode& m : modes) {
    if (m.label == label) return m;
  }
  throw std::runtime_error("label missing");
}

TEST(ModalAnalysis, ReferenceSedanMatchesPublishedEigenAnalysis) {
  // The study this project follows (no tyre damping, docs/model.md §5): bounce 1.0 Hz /
  // 0.18, pitch 1.3 / 0.34, roll 1.5 / 0.33, front hop 11.0 Hz, rear hop 11.5 Hz. Our
  // tyre damping (100 N s/m) moves the body modes by far less than these tolerances.
  const Vehicle v = ReadVehicle("reference");
  const std::vector<Mode> modes = ComputeModes(v, CornerLayout(v));
  ASSERT_EQ(modes.size(), 7u);
  EXPECT_NEAR(Find(modes, ModeLabel::kBounce).frequency_hz, 1.0, 0.02);
  EXPECT_NEAR(Find(modes, ModeLabel::kBounce).damping_ratio, 0.18, 0.01);
  EXPECT_NEAR(Find(modes, ModeLabel::kPitch).frequency_hz, 1.3, 0.02);
  EXPECT_NEAR(Find(modes, ModeLabel::kPitch).damping_ratio, 0.34, 0.01);
  EXPECT_NEAR(Find(modes, ModeLabel::kRoll).frequency_hz, 1.5, 0.02);
  EXPECT_NEAR(Find(modes, ModeLabel::kRoll).damping_ratio, 0.33, 0.01);
  for (ModeLabel hop : {ModeLabel::kHopFL, ModeLabel::kHopFR}) {
    EXPECT_NEAR(Find(modes, hop).frequency_hz, 11.0, 0.1);
  }
  for (ModeLabel hop : {ModeLabel::kHopRL, ModeLabel::kHopRR}) {
    EXPECT_NEAR(Find(modes, hop).frequency_hz, 11.5, 0.1);
  }
  for (int k = 0; k < kNumModes; ++k)
    EXPECT_EQ(modes[k].label, static_cast<ModeLabel>(k));
}

TEST(ModalAnalysis, SymmetricVehicleHasLeftRightSymmetricShapes) {
  for (const char* name : {"reference", "midsize_suv"}) {
    SCOPED_TRACE(name);
    const Vehicle v = ReadVehicle(name);
    for (const Mode& m : ComputeModes(v, CornerLayout(v))) {
      SCOPED_TRACE(ModeLabelName(m.label));
      // Left = +right (symmetric) or -right (antisymmetric), at both axles alike.
      const std::complex<double> fl = m.shape(0), fr = m.shape(1), rl = m.shape(2),
                                 rr = m.shape(3);
      const bool symmetric = std::abs(fl - fr) < 1e-8 && std::abs(rl - rr) < 1e-8;
      const bool antisymmetric = std::abs(fl + fr) < 1e-8 && std::abs(rl + rr) < 1e-8;
      EXPECT_TRUE(symmetric != antisymmetric) << fl << fr << rl << rr;
      if (m.label == ModeLabel::kRoll) {
        EXPECT_TRUE(antisymmetric);
      }
      if (m.label == ModeLabel::kBounce || m.label == ModeLabel::kPitch) {
        EXPECT_TRUE(symmetric);
      }
    }
  }
}

TEST(ModalAnalysis, EnergyLabelsMatchTheDominantCoordinate) {
  const Vehicle v = ReadVehicle("reference");
  for (const Mode& m : ComputeModes(v, CornerLayout(v))) {
    SCOPED_TRACE(ModeLabelName(m.label));
    EXPECT_NEAR(m.energy_fraction.sum(), 1.0, 1e-12);
    Eigen::Index dominant = 0;
    m.energy_fraction.maxCoeff(&dominant);
    if (m.label == ModeLabel::kBounce || m.label == ModeLabel::kPitch ||
        m.label == ModeLabel::kRoll) {
      EXPECT_EQ(dominant, LabelDof(m.label));
    } else {
      const bool front = m.label == ModeLabel::kHopFL || m.label == ModeLabel::kHopFR;
      EXPECT_EQ(dominant >= WheelDof(Corner::kRL), !front);
      EXPECT_GE(dominant, WheelDof(Corner::kFL));
    }
  }
}

TEST(ModalAnalysis, HopLabelsStableForNearlyRepeatedPair) {
  // Tiny asymmetries either way must not swap the labels of the front hop pair.
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  const std::vector<Mode> base = ComputeModes(v, layout);
  for (double scale : {1 - 1e-6, 1 + 1e-6, 1 - 1e-3, 1 + 1e-3}) {
    SCOPED_TRACE(scale);
    Vehicle w = v;
    w.corner(Corner::kFL).damper_coefficient *= scale;
    w.corner(Corner::kFR).spring_stiffness /= scale;
    const std::vector<Mode> modes = ComputeModes(w, layout);
    for (int k = 0; k < kNumModes; ++k) {
      EXPECT_NEAR(modes[k].frequency_hz, base[k].frequency_hz, 0.01);
      EXPECT_GT(Mac(modes[k].shape, base[k].shape), 0.99);
    }
  }
}

TEST(ModalAnalysis, FrontLeftDamperFaultLowersFrontLeftHopDamping) {
  // The study this project follows: FL hop zeta 0.24 -> 0.18 / 0.12 / 0.05 at -25/-50/-80
  // %, body frequencies move < 1.5 %. Our model has tyre damping, hence slightly higher
  // values.
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  const std::vector<Mode> healthy = ComputeModes(v, layout);
  const double expected[] = {0.18, 0.12, 0.05};
  const double reductions[] = {0.25, 0.5, 0.8};
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(reductions[i]);
    const std::vector<Mode> faulty = ComputeModes(
        ApplyFaults(v, {{Corner::kFL, Part::kDamper, reductions[i]}}), layout);
    EXPECT_NEAR(Find(faulty, ModeLabel::kHopFL).damping_ratio, expected[i], 0.03);
    EXPECT_GT(Find(faulty, ModeLabel::kHopFR).damping_ratio, 0.23);
    for (ModeLabel body : {ModeLabel::kBounce, ModeLabel::kPitch, ModeLabel::kRoll}) {
      EXPECT_NEAR(Find(faulty, body).frequency_hz / Find(healthy, body).frequency_hz, 1.0,
                  0.015);
    }
    EXPECT_LT(Find(faulty, ModeLabel::kBounce).damping_ratio,
              Find(healthy, ModeLabel::kBounce).damping_ratio);
  }
}

TEST(ModalAnalysis, ShapesAtArbitrarySensorPositions) {
  const Vehicle v = ReadVehicle("reference");
  SensorLayout layout;
  layout.sensors = {{"front", {1.0, 0.0}}, {"rear", {-1.5, 0.0}}, {"left", {0.0, 0.7}}};
  const std::vector<Mode> modes = ComputeModes(v, layout);
  const Mode& roll = Find(modes, ModeLabel::kRoll);
  ASSERT_EQ(roll.shape.size(), 3);
  EXPECT_LT(std::abs(roll.shape(0)), 0.05);  // centre line hardly moves in roll
  EXPECT_NEAR(std::abs(roll.shape(2)), 1.0, 1e-12);
}

TEST(ModalAnalysis, OverdampedModeIsReported) {
  Vehicle v = ReadVehicle("reference");
  for (auto& c : v.corners) c.damper_coefficient *= 3;  // pitch and roll overdamped
  const std::vector<Mode> modes = ComputeModes(v, CornerLayout(v));
  ASSERT_EQ(modes.size(), 7u);
  int overdamped = 0;
  for (const Mode& m : modes) {
    EXPECT_TRUE(std::isfinite(m.frequency_hz) && m.frequency_hz > 0);
    overdamped += m.damping_ratio > 1.0;
  }
  EXPECT_GE(overdamped, 1);
}

TEST(ModalAnalysis, MacOfShapes) {
  Eigen::VectorXcd a(2), b(2);
  a << 1.0, std::complex<double>(0, 1);
  b = a * std::complex<double>(0.3, -2.0);
  EXPECT_NEAR(Mac(a, b), 1.0, 1e-12);
  b << 1.0, std::complex<double>(0, -1);
  EXPECT_NEAR(Mac(a, b), 0.0, 1e-12);
}

}  // namespace
}  // namespace suspcal
