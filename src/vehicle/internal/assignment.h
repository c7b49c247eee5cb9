// Minimum-cost one-to-one assignment (Hungarian algorithm, Kuhn 1955 / Munkres 1957,
// in the O(n³) potential form of Jonker and Volgenant).
#ifndef SUSPCAL_VEHICLE_INTERNAL_ASSIGNMENT_H_
#define SUSPCAL_VEHICLE_INTERNAL_ASSIGNMENT_H_

#include <Eigen/Core>
#include <vector>

namespace suspcal::internal {

// For a rows x cols cost matrix, returns for each row the column assigned to it (-1 if
// rows > cols and the row is left out), minimising the summed cost.
std::vector<int> MinimumCostAssignment(const Eigen::MatrixXd& cost);

}  // namespace suspcal::internal

#endif  // SUSPCAL_VEHICLE_INTERNAL_ASSIGNMENT_H_
