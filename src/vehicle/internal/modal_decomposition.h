// The eigen-decomposition of the 7-DOF model's first-order form with its seven labelled
// modes located in it: shared by ComputeModes and the calibration residuals, which need
// every eigenvector for the sensitivities (docs/calibration.md §2).
#ifndef SUSPCAL_VEHICLE_INTERNAL_MODAL_DECOMPOSITION_H_
#define SUSPCAL_VEHICLE_INTERNAL_MODAL_DECOMPOSITION_H_

#include <Eigen/Core>
#include <array>
#include <complex>

#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/model.h"

namespace suspcal::internal {

inline constexpr int kNumStates = 2 * kNumDofs;  // first-order form x = [q; q']

using StateMatrix = Eigen::Matrix<double, kNumStates, kNumStates>;
using ComplexStateMatrix = Eigen::Matrix<std::complex<double>, kNumStates, kNumStates>;
using ComplexStateVector = Eigen::Matrix<std::complex<double>, kNumStates, 1>;

// The upper-left block of the state matrix (eq. 5.1 of docs/model.md):
// [[0, I], [-M^-1 K, -M^-1 C]], 1/s and 1/s².
StateMatrix FirstOrderMatrix(const FullCarMatrices& m);

struct ModalDecomposition {
  ComplexStateVector eigenvalues;   // 1/s
  ComplexStateMatrix eigenvectors;  // right eigenvectors, by column
  // For each mode in label order (bounce, pitch, roll, hop_FL..RR): the indices of its
  // two poles. poles[k][0] carries the mode's shape: the pole with Im > 0 of a
  // conjugate pair, or the slower of the two real poles of an overdamped mode.
  std::array<std::array<int, 2>, kNumModes> poles;
  // The modes themselves (shapes at the sensors left empty).
  std::array<Mode, kNumModes> modes;
};

// Throws Error (computation) when the eigenvalue problem fails or does not give seven
// modes.
ModalDecomposition DecomposeModes(const FullCarMatrices& m);

}  // namespace suspcal::internal

#endif  // SUSPCAL_VEHICLE_INTERNAL_MODAL_DECOMPOSITION_H_
