#include "vehicle/internal/assignment.h"

#include <algorithm>
#include <limits>

namespace suspcal::internal {

std::vector<int> MinimumCostAssignment(const Eigen::MatrixXd& cost) {
  const int rows = static_cast<int>(cost.rows()), cols = static_cast<int>(cost.cols());
  const int n = std::max(rows, cols);
  // Square it with zero-cost dummies; 1-based arrays as in the classical formulation.
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(n, n);
  c.topLeftCorner(rows, cols) = cost;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0.0), v(n + 1, 0.0);
  std::vector<int> column_owner(n + 1, 0), way(n + 1, 0);
  for (int r = 1; r <= n; ++r) {
    column_owner[0] = r;
    int j0 = 0;
    std::vector<double> min_value(n + 1, inf);
    std::vector<bool> used(n + 1, false);
    do {
      used[j0] = true;
      const int i0 = column_owner[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= n; ++j) {
        if (used[j]) continue;
        const double reduced = c(i0 - 1, j - 1) - u[i0] - v[j];
        if (reduced < min_value[j]) {
          min_value[j] = reduced;
          way[j] = j0;
        }
        if (min_value[j] < delta) {
          delta = min_value[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= n; ++j) {
        if (used[j]) {
          u[column_owner[j]] += delta;
          v[j] -= delta;
        } else {
          min_value[j] -= delta;
        }
      }
      j0 = j1;
    } while (column_owner[j0] != 0);
    do {
      const int j1 = way[j0];
      column_owner[j0] = column_owner[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> assignment(rows, -1);
  for (int j = 1; j <= n; ++j) {
    const int r = column_owner[j] - 1;
    if (r >= 0 && r < rows && j - 1 < cols) assignment[r] = j - 1;
  }
  return assignment;
}

}  // namespace suspcal::internal
