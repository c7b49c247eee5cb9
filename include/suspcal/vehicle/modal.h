// Analytic modal analysis of the 7-DOF model: natural frequencies, damping ratios,
// complex mode shapes and labels. Method: docs/model.md §5.
#ifndef SUSPCAL_VEHICLE_MODAL_H_
#define SUSPCAL_VEHICLE_MODAL_H_

#include <Eigen/Core>
#include <array>
#include <complex>
#include <string>
#include <vector>

#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/model.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// The seven modes of a car. Order is the reporting order.
enum class ModeLabel { kBounce, kPitch, kRoll, kHopFL, kHopFR, kHopRL, kHopRR };
inline constexpr int kNumModes = 7;

// "bounce", "pitch", "roll", "hop_FL", "hop_FR", "hop_RL", "hop_RR".
const char* ModeLabelName(ModeLabel label);
bool ParseModeLabel(const std::string& text, ModeLabel* label);
inline ModeLabel HopLabel(Corner c) { return static_cast<ModeLabel>(3 + Index(c)); }
// Bounce, pitch and roll are body modes; the other four are wheel hops.
inline bool IsBodyMode(ModeLabel label) { return label <= ModeLabel::kRoll; }
// The coordinate of q that carries a label's motion (bounce -> zs, hop_FL -> zu_FL, ...).
inline int LabelDof(ModeLabel label) { return static_cast<int>(label); }

// One mode of the damped system M q'' + C q' + K q = 0.
struct Mode {
  ModeLabel label = ModeLabel::kBounce;
  // Continuous-time pole, 1/s, with Im >= 0. For an overdamped mode (two real poles)
  // the slower pole.
  std::complex<double> eigenvalue;
  double frequency_hz = 0;   // undamped natural frequency |lambda| / 2 pi, Hz
  double damping_ratio = 0;  // -Re(lambda) / |lambda|; >= 1 when overdamped
  // The sensors' readings in the mode (dim layout.size(), ModalOutputRows): for
  // accelerometers alone, the displacement shape at the sensors; scaled so that its
  // entry of largest modulus is 1 + 0i.
  Eigen::VectorXcd shape;
  // The eigenvector's displacement part (dim 7), scaled as `shape`.
  Eigen::Matrix<std::complex<double>, kNumDofs, 1> dof_shape;
  // Share of each coordinate in the mode's kinetic energy, M_jj |psi_j|² / sum (dim 7).
  Eigen::Matrix<double, kNumDofs, 1> energy_fraction;
};

// The seven modes of the vehicle in label order (bounce, pitch, roll, hop_FL..hop_RR).
// Labels come from the modal kinetic energy (docs/model.md §5): a one-to-one assignment
// of modes to the body, the front axle and the rear axle, then of the body modes to
// bounce, pitch and roll; within an axle the left label goes to the mode localised on
// the left wheel, or, when neither is (a left/right symmetric axle has in-phase and
// anti-phase hop modes), to the lower frequency, so labels do not flip between nearly
// equal vehicles.
std::vector<Mode> ComputeModes(const Vehicle& vehicle, const SensorLayout& layout);

// Modal assurance criterion |a^H b|² / (|a|² |b|²) of two complex shapes, in [0, 1].
double Mac(const Eigen::Ref<const Eigen::VectorXcd>& a,
           const Eigen::Ref<const Eigen::VectorXcd>& b);

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_MODAL_H_
