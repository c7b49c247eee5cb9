// The distributions of the subspace test's statistics on a healthy record: the test's
// p-value and threshold (eq. 9.5) and the location statistics' (eqs. 9.14, 9.15).
#ifndef SUSPCAL_MONITOR_DISTRIBUTIONS_H_
#define SUSPCAL_MONITOR_DISTRIBUTIONS_H_

#include "suspcal/monitor/change_location.h"

namespace suspcal {

// The test's p-value (eq. 9.5): P(p F >= chi2) with F ~ F(p, nu - p + 1), p = `dof` and
// nu = `covariance_dof` (> p - 1); chi²(p)'s tail as nu grows.
double MonitorPValue(double chi2, int dof, double covariance_dof);

// The chi2 above which the test alarms at `false_alarm` (in (0, 1)): MonitorPValue's
// quantile. Both throw Error (bad input) for arguments out of range.
double MonitorThreshold(int dof, double covariance_dof, double false_alarm);

// The p-value of one part's location statistic (eqs. 9.8, 9.10) with no change of the
// part, the test's covariance estimated with nu = `covariance_dof` (> dof - 1) degrees of
// freedom (eq. 9.14): in the linear limit the statistic is (m / m') F(1, m') / (1 - b),
// m = nu - dof + 1, m' = nu - p' + 1, b ~ Beta((p' - 1) / 2, (nu - p' + 2) / 2)
// independent of the F, where p' = dof - free_directions are the residual's dimensions
// left when the other parts' directions are fitted too (the min-max test:
// free_directions = 7; the sensitivity test: 0). chi²(1)'s tail as nu grows.
double LocationPValue(double chi2, int dof, double covariance_dof,
                      int free_directions = 0);

// The directional alarm's threshold (eq. 9.15): the level at which each of `parts`
// location statistics alone has LocationPValue 1 - (1 - false_alarm)^(1 / parts), so
// that the largest exceeds it with probability at most `false_alarm` (Šidák); for
// AlarmSide::kLoss twice that p-value (eq. 9.15b). Both throw Error (bad input) for
// arguments out of range.
double DirectionalThreshold(int dof, double covariance_dof, double false_alarm, int parts,
                            AlarmSide side, int free_directions = 0);

}  // namespace suspcal

#endif  // SUSPCAL_MONITOR_DISTRIBUTIONS_H_
