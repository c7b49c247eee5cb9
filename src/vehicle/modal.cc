#include "suspcal/vehicle/modal.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "suspcal/error.h"
#include "vehicle/internal/modal_decomposition.h"

namespace suspcal {
namespace {

using ComplexVector7 = Eigen::Matrix<std::complex<double>, kNumDofs, 1>;

constexpr double kTwoPi = 6.283185307179586;

struct Pole {
  std::complex<double> lambda;  // 1/s
  ComplexVector7 psi;           // displacement part of the state eigenvector
  double omega = 0;             // undamped natural frequency, rad/s
  double zeta = 0;              // damping ratio
  int index = 0;                // in the eigen-decomposition
  int partner = 0;              // the mode's other pole (conjugate, or second real)
};

Pole MakePole(const internal::ModalDecomposition& d, int k) {
  const std::complex<double> lambda = d.eigenvalues(k);
  return {lambda,
          d.eigenvectors.col(k).head(kNumDofs),
          std::abs(lambda),
          -lambda.real() / std::abs(lambda),
          k,
          k};
}

double Norm2(const ComplexVector7& v) { return v.squaredNorm(); }

// The conjugate of a complex pole: the other pole closest to conj(lambda).
int ConjugateIndex(const internal::ModalDecomposition& d, int k) {
  int best = k;
  double best_distance = std::numeric_limits<double>::infinity();
  for (int j = 0; j < internal::kNumStates; ++j) {
    const double distance = std::abs(d.eigenvalues(j) - std::conj(d.eigenvalues(k)));
    if (j != k && distance < best_distance) {
      best = j;
      best_distance = distance;
    }
  }
  return best;
}

// Complex poles give one mode per conjugate pair (the one with Im > 0). Real poles
// come from overdamped modes, two per mode: pair each with the real pole whose
// eigenvector is most alike, and keep the slower one.
std::vector<Pole> ModePoles(const internal::ModalDecomposition& d) {
  constexpr double kRealTolerance = 1e-9;
  std::vector<Pole> modes;
  std::vector<Pole> real;
  for (int k = 0; k < internal::kNumStates; ++k) {
    Pole p = MakePole(d, k);
    const double scale = std::max(1.0, std::abs(p.lambda));
    if (std::abs(p.lambda.imag()) <= kRealTolerance * scale) {
      p.lambda = p.lambda.real();
      real.push_back(p);
    } else if (p.lambda.imag() > 0) {
      p.partner = ConjugateIndex(d, k);
      modes.push_back(p);
    }
  }
  std::sort(real.begin(), real.end(), [](const Pole& x, const Pole& y) {
    return std::abs(x.lambda) < std::abs(y.lambda);
  });
  std::vector<bool> used(real.size(), false);
  for (size_t i = 0; i < real.size(); ++i) {
    if (used[i]) continue;
    size_t best = i;
    double best_mac = -1;
    for (size_t j = i + 1; j < real.size(); ++j) {
      const double mac = std::norm(real[i].psi.dot(real[j].psi)) /
                         (Norm2(real[i].psi) * Norm2(real[j].psi));
      if (!used[j] && mac > best_mac) {
        best = j;
        best_mac = mac;
      }
    }
    used[i] = used[best] = true;
    // Undamped frequency and ratio of the pair: lambda1 lambda2 = w², sum = -2 zeta w.
    Pole mode = real[i];
    mode.partner = real[best].index;
    mode.omega = std::sqrt(real[i].lambda.real() * real[best].lambda.real());
    mode.zeta = -(real[i].lambda.real() + real[best].lambda.real()) / (2 * mode.omega);
    modes.push_back(mode);
  }
  if (modes.size() != static_cast<size_t>(kNumModes)) {
    ThrowComputation(fmt::format("the vehicle model has {} modes, expected {}",
                                 modes.size(), kNumModes));
  }
  return modes;
}

// A mode and where its poles sit in the decomposition, labelled together.
struct LabelledPole {
  Mode mode;
  std::array<int, 2> poles;
};

LabelledPole MakeMode(const Pole& pole, const FullCarMatrices& m) {
  LabelledPole out;
  Mode& mode = out.mode;
  mode.eigenvalue = pole.lambda;
  mode.frequency_hz = pole.omega / kTwoPi;
  mode.damping_ratio = pole.zeta;
  mode.dof_shape = pole.psi;
  const Eigen::Matrix<double, kNumDofs, 1> energy =
      m.mass.diagonal().cwiseProduct(pole.psi.cwiseAbs2());
  mode.energy_fraction = energy / energy.sum();
  out.poles = {pole.index, pole.partner};
  return out;
}

// Which group a label belongs to: the body (bounce, pitch, roll), the front wheels or
// the rear wheels.
enum Group { kBody = 0, kFrontWheels = 1, kRearWheels = 2 };

double GroupEnergy(const Mode& mode, int group) {
  const auto& e = mode.energy_fraction;
  switch (group) {
    case kBody:
      return e(kBounceDof) + e(kPitchDof) + e(kRollDof);
    case kFrontWheels:
      return e(WheelDof(Corner::kFL)) + e(WheelDof(Corner::kFR));
    default:
      return e(WheelDof(Corner::kRL)) + e(WheelDof(Corner::kRR));
  }
}

// Step 1 (eq. 5.3): modes to groups, three body modes and two of each axle, maximising
// the summed group energy; 7! / (3! 2! 2!) = 210 distinct assignments.
std::array<int, kNumModes> AssignGroups(const std::vector<LabelledPole>& modes) {
  std::array<int, kNumModes> groups = {
      kBody, kBody, kBody, kFrontWheels, kFrontWheels, kRearWheels, kRearWheels};
  std::array<int, kNumModes> best = groups;
  double best_score = -1;
  do {
    double score = 0;
    for (int k = 0; k < kNumModes; ++k) score += GroupEnergy(modes[k].mode, groups[k]);
    if (score > best_score) {
      best_score = score;
      best = groups;
    }
  } while (std::next_permutation(groups.begin(), groups.end()));
  return best;
}

// Step 2: bounce, pitch and roll to the body modes by their energy share (3! orders).
void LabelBodyModes(const std::vector<Mode*>& body) {
  std::array<int, 3> labels = {kBounceDof, kPitchDof, kRollDof};
  std::array<int, 3> best = labels;
  double best_score = -1;
  do {
    double score = 0;
    for (int k = 0; k < 3; ++k) score += body[k]->energy_fraction(labels[k]);
    if (score > best_score) {
      best_score = score;
      best = labels;
    }
  } while (std::next_permutation(labels.begin(), labels.end()));
  for (int k = 0; k < 3; ++k) body[k]->label = static_cast<ModeLabel>(best[k]);
}

// Step 3: the two hop modes of an axle (sorted by frequency). The left-wheel label goes
// to the mode whose energy sits more on the left wheel when the two modes differ by
// more than kLocalisation in their left share (eq. 5.4); a left/right symmetric axle has
// in-phase and anti-phase modes sharing their energy equally, and its labels then follow
// frequency (lower = left), so they do not flip between nearly equal vehicles.
void LabelHopPair(Mode* lower, Mode* upper, Corner left, Corner right) {
  constexpr double kLocalisation = 0.2;
  auto left_share = [&](const Mode* m) {
    const double l = m->energy_fraction(WheelDof(left));
    const double r = m->energy_fraction(WheelDof(right));
    return l / (l + r);
  };
  const bool swap = left_share(upper) - left_share(lower) > kLocalisation;
  lower->label = HopLabel(swap ? right : left);
  upper->label = HopLabel(swap ? left : right);
}

// Labels the modes and returns them in label order.
void AssignLabels(std::vector<LabelledPole>* modes) {
  std::sort(modes->begin(), modes->end(),
            [](const LabelledPole& a, const LabelledPole& b) {
              return a.mode.frequency_hz < b.mode.frequency_hz;
            });
  const std::array<int, kNumModes> groups = AssignGroups(*modes);
  std::vector<Mode*> members[3];
  for (int k = 0; k < kNumModes; ++k) members[groups[k]].push_back(&(*modes)[k].mode);
  LabelBodyModes(members[kBody]);
  LabelHopPair(members[kFrontWheels][0], members[kFrontWheels][1], Corner::kFL,
               Corner::kFR);
  LabelHopPair(members[kRearWheels][0], members[kRearWheels][1], Corner::kRL,
               Corner::kRR);
  std::sort(modes->begin(), modes->end(),
            [](const LabelledPole& a, const LabelledPole& b) {
              return a.mode.label < b.mode.label;
            });
}

}  // namespace

const char* ModeLabelName(ModeLabel label) {
  static constexpr const char* kNames[] = {"bounce", "pitch",  "roll",  "hop_FL",
                                           "hop_FR", "hop_RL", "hop_RR"};
  return kNames[static_cast<int>(label)];
}

bool ParseModeLabel(const std::string& text, ModeLabel* label) {
  for (int k = 0; k < kNumModes; ++k) {
    if (text == ModeLabelName(static_cast<ModeLabel>(k))) {
      *label = static_cast<ModeLabel>(k);
      return true;
    }
  }
  return false;
}

std::vector<Mode> ComputeModes(const Vehicle& vehicle, const SensorLayout& layout) {
  std::string error;
  if (!vehicle.IsValid(&error)) ThrowBadInput("invalid vehicle: " + error);
  if (!layout.IsValid(&error)) ThrowBadInput("invalid sensor layout: " + error);
  const internal::ModalDecomposition d =
      internal::DecomposeModes(AssembleMatrices(vehicle));
  std::vector<Mode> modes(d.modes.begin(), d.modes.end());
  const Eigen::MatrixXcd rows = ModalOutputRows(layout).cast<std::complex<double>>();
  for (Mode& mode : modes) {
    Eigen::Matrix<std::complex<double>, 2 * kNumDofs, 1> state;
    state << mode.dof_shape, mode.eigenvalue * mode.dof_shape;
    const Eigen::VectorXcd shape = rows * state;
    Eigen::Index largest = 0;
    shape.cwiseAbs().maxCoeff(&largest);
    const std::complex<double> scale = 1.0 / shape(largest);
    mode.shape = shape * scale;
    mode.dof_shape *= scale;
    if (!std::isfinite(mode.frequency_hz) || !std::isfinite(mode.damping_ratio) ||
        !mode.shape.allFinite()) {
      ThrowComputation(fmt::format("the modes of {} could not be computed: its {} mode is "
                                   "not finite",
                                   vehicle.name, ModeLabelName(mode.label)));
    }
  }
  return modes;
}

double Mac(const Eigen::Ref<const Eigen::VectorXcd>& a,
           const Eigen::Ref<const Eigen::VectorXcd>& b) {
  const double denominator = a.squaredNorm() * b.squaredNorm();
  return denominator > 0 ? std::norm(a.dot(b)) / denominator : 0.0;
}

namespace internal {

StateMatrix FirstOrderMatrix(const FullCarMatrices& m) {
  constexpr int n = kNumDofs;
  // M is diagonal and positive for a valid vehicle.
  const Eigen::Matrix<double, n, 1> inverse_mass = m.mass.diagonal().cwiseInverse();
  StateMatrix a = StateMatrix::Zero();
  a.topRightCorner(n, n).setIdentity();
  a.bottomLeftCorner(n, n) = -(inverse_mass.asDiagonal() * m.stiffness);
  a.bottomRightCorner(n, n) = -(inverse_mass.asDiagonal() * m.damping);
  return a;
}

ModalDecomposition DecomposeModes(const FullCarMatrices& m) {
  Eigen::EigenSolver<StateMatrix> solver(FirstOrderMatrix(m));
  if (solver.info() != Eigen::Success) {
    ThrowComputation("the eigenvalue problem of the vehicle model did not converge");
  }
  ModalDecomposition d;
  d.eigenvalues = solver.eigenvalues();
  d.eigenvectors = solver.eigenvectors();
  std::vector<LabelledPole> modes;
  for (const Pole& pole : ModePoles(d)) modes.push_back(MakeMode(pole, m));
  AssignLabels(&modes);
  for (int k = 0; k < kNumModes; ++k) {
    d.modes[k] = modes[k].mode;
    d.poles[k] = modes[k].poles;
  }
  return d;
}

}  // namespace internal

}  // namespace suspcal
