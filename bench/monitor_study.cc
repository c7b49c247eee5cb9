// The subspace test over seeds: the distribution of chi2 on healthy records against one
// reference and against references of their own (mean, variance and the
// Kolmogorov-Smirnov distance of the p-values to the uniform distribution), the test
// records' scatter against their covariance (eq. 9.4b or 9.4), the alarm rate on healthy
// records of another road, the detection rate of each fault and how often the sensitivity
// test (eq. 9.8) and the min-max test (eq. 9.10) point to a changed part. Prints
// Markdown.
// Usage: monitor_study [seeds=40 [first_lag=1 [band=body|ride [ORDER NULL ROWS
//                      [SECONDS=600 [COVARIANCE]]]]]]
//        (band ride: RideBandMonitorOptions; ORDER, NULL and ROWS replace the band's
//        order, null vectors and block rows, ROWS 0 keeping its default; SECONDS is
//        every record's duration; COVARIANCE, bootstrap or first-order, replaces the
//        band's method, eq. 9.4b or 9.4)
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "internal/parallel.h"
#include "internal/statistics.h"
#include "monitor/internal/model_hankel.h"
#include "problems/calibrated_record.h"
#include "suspcal/error.h"
#include "suspcal/fleet/fleet.h"
#include "suspcal/monitor/monitor.h"
#include "suspcal/simulation/road.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

MonitorOptions StudyOptions(int argc, char** argv) {
  const std::string band = argc > 3 ? argv[3] : "body";
  MonitorOptions options = band == "ride" ? RideBandMonitorOptions() : MonitorOptions();
  options.first_lag = argc > 2 ? std::atoi(argv[2]) : 1;
  if (argc > 6) {
    options.order = std::atoi(argv[4]);
    options.null_vectors = std::atoi(argv[5]);
    options.block_rows = std::atoi(argv[6]);
  }
  if (argc > 8 && !ParseCovarianceMethod(argv[8], &options.covariance)) {
    std::fprintf(stderr, "unknown covariance method %s\n", argv[8]);
    std::exit(2);
  }
  return options;
}

// Every record's duration, s: set once from the command line, before any thread.
double record_seconds = 600;

// A record as the study makes them: 30 dB noise, `record_seconds` long.
SimulationOptions StudyRecord(std::uint64_t seed) {
  SimulationOptions options;
  options.noise_snr_db = 30;
  options.duration_s = record_seconds;
  options.seed = seed;
  return options;
}

struct Outcome {
  MonitorResult test;
  ChangeLocation location;  // by the sensitivity test (eq. 9.8)
  ChangeLocation min_max;   // by the min-max test (eq. 9.10)
};

// With `shift`, the model's residual for the speed change is taken out (eq. 9.9), and
// `model` is the one at the record's speed.
Outcome RunOnce(const MonitorReference& reference, const ChangeModel& model,
                const Eigen::VectorXd* shift, const MonitorOptions& monitor,
                const std::string& road, double speed, const std::vector<Fault>& faults,
                std::uint64_t seed) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  SimulationOptions options = StudyRecord(seed);
  options.faults = faults;
  options.road = ParseRoad(road, speed);
  const Eigen::MatrixXd y = SimulatedRecord(v, layout, options);
  Outcome out;
  out.test =
      TestRecording(reference, y, SimulatedRecordInfo(layout, options, y), monitor);
  if (shift != nullptr) out.test = ShiftResidual(out.test, *shift);
  out.location = LocateChange(reference, out.test, model);
  out.min_max = LocateChange(reference, out.test, model, LocationTest::kMinMax);
  return out;
}

// How close the model's subspace (eq. 9.6) is to the reference's: the squared cosines of
// their principal angles, and the largest share of P in a null vector.
void PrintAgreement(const MonitorReference& reference, const ChangeModel& model) {
  auto eigenvalues = [&](const Eigen::MatrixXd& basis) {
    const Eigen::MatrixXd m = basis.transpose() * model.nominal * basis;
    return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m).eigenvalues();
  };
  const Eigen::VectorXd cos2 = eigenvalues(reference.subspace);
  const Eigen::VectorXd null_share = eigenvalues(reference.null_space);
  std::printf(
      "The model's subspace against the reference's: squared cosines of the principal "
      "angles %.3f-%.3f, largest share of a null vector %.4f\n\n",
      cos2.minCoeff(), cos2.maxCoeff(), null_share.maxCoeff());
}

// The gap at the reference's order in the model's own Hankel matrix (eq. 9.6) at each
// speed: singular values n and n + 1 over the first. Where they are close, the test
// record's n-dimensional subspace is ill-determined and the first-order covariance of
// eq. 9.3 does not hold.
void PrintGapAtTheOrder(const MonitorReference& reference, const Vehicle& vehicle,
                        const SensorLayout& layout) {
  const int n = static_cast<int>(reference.subspace.cols());
  std::printf("The model's Hankel singular values %d and %d over the first:", n, n + 1);
  for (double speed : {0.0, 8.0, 15.0}) {
    const RoadOptions road = speed > 0 ? ParseRoad("iso8608:C", speed) : RoadOptions();
    const Eigen::VectorXd sv =
        Eigen::JacobiSVD<Eigen::MatrixXd>(
            internal::ModelHankel(vehicle, layout, road, reference))
            .singularValues();
    std::printf(" %s %.3f and %.3f;",
                speed > 0 ? (std::to_string(static_cast<int>(speed)) + " m/s").c_str()
                          : "standing",
                sv(n - 1) / sv(0), sv(n) / sv(0));
  }
  std::printf("\n\n");
}

// Mean and variance of p F(p, m), m = nu - p + 1: the healthy statistic of eq. 9.5.
std::array<double, 2> StatisticMoments(int p, double nu) {
  const double m = nu - p + 1;
  return {p * m / (m - 2), 2 * p * m * m * (p + m - 2) / ((m - 2) * (m - 2) * (m - 4))};
}

// Mean, variance and the Kolmogorov-Smirnov distance of the p-values to the uniform
// distribution over healthy tests, with the moments eq. 9.5 expects (averaged over
// the tests' ν).
void PrintHealthyDistribution(const std::vector<MonitorResult>& tests, const char* what,
                              const char* road = "white road") {
  const int n = static_cast<int>(tests.size());
  std::vector<double> cdf;
  double mean = 0, var = 0, nu = 0, expected_mean = 0, expected_var = 0;
  int alarms = 0;
  for (const MonitorResult& t : tests) {
    cdf.push_back(1 - t.p_value);
    mean += t.chi2 / n;
    nu += t.covariance_dof / n;
    const std::array<double, 2> moments = StatisticMoments(t.dof, t.covariance_dof);
    expected_mean += moments[0] / n;
    expected_var += moments[1] / n;
    alarms += t.alarm;
  }
  for (const MonitorResult& t : tests) var += (t.chi2 - mean) * (t.chi2 - mean) / (n - 1);
  std::sort(cdf.begin(), cdf.end());
  double ks = 0;
  for (int k = 0; k < n; ++k) {
    ks = std::max({ks, std::abs(cdf[k] - static_cast<double>(k) / n),
                   std::abs(cdf[k] - static_cast<double>(k + 1) / n)});
  }
  std::printf(
      "Healthy records, %s, %d seeds, %s: chi2 mean %.2f (dof %d; p F(p, ν - p + "
      "1) has %.2f), variance %.1f (2 dof = %d; p F: %.1f), covariance's effective "
      "degrees of freedom %.1f (mean); Kolmogorov-Smirnov distance of the p-values to "
      "the uniform distribution %.3f (5 %% critical value %.3f); alarms at the "
      "false-alarm rate 0.01: %d\n\n",
      road, n, what, mean, tests[0].dof, expected_mean, var, 2 * tests[0].dof,
      expected_var, nu, ks, 1.36 / std::sqrt(n), alarms);
}

// The covariance of the test record's share (eq. 9.4b or 9.4) against the scatter
// it predicts: over healthy tests against one reference, ζ_k = b + e_k with b the
// reference's error, shared, and e_k the test's; C = the sample covariance of ζ_k
// estimates Cov(e), and tr(Σ̄_test⁻¹ C) / p is 1 when the share is right on average.
void PrintTestShareScatter(const std::vector<MonitorResult>& tests,
                           const MonitorReference& reference) {
  const int n = static_cast<int>(tests.size());
  const Eigen::Index p = tests[0].residual.size();
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(p);
  Eigen::MatrixXd predicted = Eigen::MatrixXd::Zero(p, p);
  for (const MonitorResult& t : tests) {
    mean += t.residual / n;
    // The result's covariance is scaled as the statistic (eq. 9.5).
    const double nu = t.covariance_dof;
    predicted += (t.covariance * (nu - p + 1) / nu - reference.covariance) / n;
  }
  Eigen::MatrixXd scatter = Eigen::MatrixXd::Zero(p, p);
  for (const MonitorResult& t : tests) {
    scatter += (t.residual - mean) * (t.residual - mean).transpose() / (n - 1);
  }
  const double ratio = predicted.ldlt().solve(scatter).trace() / p;
  std::printf(
      "The test records' share against the one reference: the scatter of the residual "
      "over the %d healthy tests against the mean of their covariances' test shares, "
      "tr(Σ_test⁻¹ C) / p = %.3f (1 when they are right; its standard error is about "
      "%.3f)\n\n",
      n, ratio, std::sqrt(2.0 / (n - 1) / p));
}

// The test record's share of the covariance in whitened terms, tr(Σ⁻¹ Σ_test) / p:
// 0.5 for records alike, near 0 when the reference's share carries Σ alone.
double TestShare(const MonitorResult& test, const MonitorReference& reference) {
  // The result's covariance is scaled as the statistic (eq. 9.5).
  const double nu = test.covariance_dof, p = test.dof;
  const Eigen::MatrixXd sum = test.covariance * (nu - p + 1) / nu;
  return sum.ldlt().solve(sum - reference.covariance).trace() / p;
}

// A bias check over tests with independent references: each residual whitened by its
// own covariance's Cholesky factor; with no bias n |mean|² is about χ²(p) (the
// whitenings differ a little from test to test).
void PrintWhitenedMean(const std::vector<MonitorResult>& tests) {
  const int n = static_cast<int>(tests.size());
  const Eigen::Index p = tests[0].residual.size();
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(p);
  for (const MonitorResult& t : tests) {
    mean += Eigen::LLT<Eigen::MatrixXd>(t.covariance).matrixL().solve(t.residual) / n;
  }
  const double statistic = n * mean.squaredNorm();
  std::printf(
      "Their whitened residuals' mean: n |mean|² = %.1f (with no bias about χ²(%d); "
      "P(χ²(%d) >= it) = %.3f)\n",
      statistic, static_cast<int>(p), static_cast<int>(p),
      internal::ChiSquareUpperTail(statistic, static_cast<int>(p)));
}

// The reference's own term, ζ_ref = Sᵀ P U1 with P the projector of the exact model
// (eq. 9.6): the residual of an infinitely long healthy test. Returns its T² against
// the reference's share of the covariance over T²'s mean for a Wishart covariance of the
// share's ν degrees of freedom (eq. 9.5b), p ν / (ν - p - 1): 1 on average when the
// share is right.
double ReferenceTermRatio(const MonitorReference& reference, const Vehicle& exact,
                          const SensorLayout& layout) {
  const Eigen::MatrixXd z =
      reference.null_space.transpose() *
      internal::ModelProjector(exact, layout, RoadOptions(), reference,
                               reference.subspace.cols()) *
      reference.subspace;
  const Eigen::VectorXd zeta = Eigen::Map<const Eigen::VectorXd>(z.data(), z.size());
  const double p = static_cast<double>(zeta.size());
  const double nu = ShareDegreesOfFreedom(reference);
  return zeta.dot(reference.covariance.ldlt().solve(zeta)) * (nu - p - 1) / (p * nu);
}

// Each healthy test record (seeds 100 + k, as in the table) against a reference of
// its own (seed 3000 + k): the references' errors are then independent, as eq. 9.5
// assumes, while against the one reference of the table they are one shared draw.
void PrintIndependentReferences(const MonitorOptions& monitor, int seeds) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  std::vector<MonitorResult> tests(seeds);
  std::vector<double> test_shares(seeds), reference_ratio(seeds);
  internal::ParallelFor(seeds, [&](int k) {
    SimulationOptions options = StudyRecord(3000 + k);
    const Eigen::MatrixXd y = SimulatedRecord(v, layout, options);
    const MonitorReference reference =
        BuildMonitorReference(y, SimulatedRecordInfo(layout, options, y), monitor);
    options.seed = 100 + k;
    const Eigen::MatrixXd test = SimulatedRecord(v, layout, options);
    tests[k] = TestRecording(reference, test, SimulatedRecordInfo(layout, options, test),
                             monitor);
    test_shares[k] = TestShare(tests[k], reference);
    reference_ratio[k] = ReferenceTermRatio(reference, v, layout);
  });
  PrintHealthyDistribution(tests, "each against its own reference");
  std::printf(
      "The test records' share of the covariance, tr(Σ⁻¹ Σ_test) / p: mean %.3f. The "
      "references' own term against the exact model (Sᵀ P U1, an infinitely long "
      "healthy test) and their share of the covariance: T² over its mean for a Wishart "
      "share of eq. 9.5b's degrees of freedom, mean %.3f (1 when the share is right)\n\n",
      std::accumulate(test_shares.begin(), test_shares.end(), 0.0) / seeds,
      std::accumulate(reference_ratio.begin(), reference_ratio.end(), 0.0) / seeds);
}

// Cars with the fleet's default manufacturing spread, each against its own standing
// reference, healthy at 15 m/s: the alarms with the shift of eq. 9.9 from the nominal
// model, from the car's own (its true parts) and from the car's calibration of its
// reference record (monitor --vehicle with calibrate --write-vehicle's file).
void PrintSpreadCarsAtSpeed(const MonitorOptions& monitor, int cars) {
  const Vehicle nominal = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(nominal);
  // Per car: raw, with the nominal model's shift, with its own, with its calibrated
  // model's; the threshold.
  std::vector<std::array<double, 5>> chi2(cars);
  std::vector<double> nus(cars), test_shares(cars), reference_ratio(cars);
  std::vector<MonitorResult> exact(cars);  // with the car's own model's shift
  internal::ParallelFor(cars, [&](int k) {
    const Vehicle car = SampleVehicle(nominal, ManufacturingSpread(), 7, k + 1);
    SimulationOptions options = StudyRecord(1000 + k);
    const Eigen::MatrixXd y = SimulatedRecord(car, layout, options);
    const RecordingInfo info = SimulatedRecordInfo(layout, options, y);
    const MonitorReference reference = BuildMonitorReference(y, info, monitor);
    std::optional<Vehicle> calibrated;
    try {
      calibrated =
          problems::CalibrateRecord(nominal, layout, y, info, RoadOptions()).fitted;
    } catch (const Error&) {
    }
    options.seed = 2000 + k;
    options.road = ParseRoad("iso8608:C", 15.0);
    const Eigen::MatrixXd test = SimulatedRecord(car, layout, options);
    const MonitorResult r = TestRecording(
        reference, test, SimulatedRecordInfo(layout, options, test), monitor);
    auto shifted = [&](const Vehicle& model) {
      return ShiftResidual(r, SpeedShift(reference, model, layout, 0, 15)).chi2;
    };
    nus[k] = r.covariance_dof;
    exact[k] = ShiftResidual(r, SpeedShift(reference, car, layout, 0, 15));
    test_shares[k] = TestShare(r, reference);
    reference_ratio[k] = ReferenceTermRatio(reference, car, layout);
    chi2[k] = {r.chi2, shifted(nominal), exact[k].chi2,
               calibrated ? shifted(*calibrated) : std::nan(""), r.threshold};
  });
  int alarms[4] = {0, 0, 0, 0}, uncalibrated = 0;
  for (const auto& c : chi2) {
    for (int j = 0; j < 4; ++j) alarms[j] += c[j] > c[4];
    uncalibrated += std::isnan(c[3]);
  }
  std::printf(
      "\n%d healthy cars with the default manufacturing spread, each at 15 m/s against "
      "its own standing reference: alarms %d (no shift), %d (the nominal model's shift), "
      "%d (the car's own model's shift), %d (the shift of the car's calibration from its "
      "reference record; %d could not be calibrated); median ν %.1f\n",
      cars, alarms[0], alarms[1], alarms[2], alarms[3], uncalibrated,
      internal::Median(nus));
  PrintHealthyDistribution(exact,
                           "spread cars, each against its own standing reference, "
                           "the car's own model's shift",
                           "ISO 8608 C at 15 m/s");
  PrintWhitenedMean(exact);
  std::printf(
      "The test records' share of the covariance, tr(Σ⁻¹ Σ_test) / p: mean %.3f (the "
      "rest is the reference's)\n",
      std::accumulate(test_shares.begin(), test_shares.end(), 0.0) / cars);
  std::printf(
      "Their references' own term against the car's exact model (Sᵀ P U1, an infinitely "
      "long healthy test) and the references' share of the covariance: T² over its mean "
      "for a Wishart share of eq. 9.5b's degrees of freedom, mean %.3f (1 when the share "
      "is right)\n",
      std::accumulate(reference_ratio.begin(), reference_ratio.end(), 0.0) / cars);
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = std::max(5, std::atoi(argc > 1 ? argv[1] : "40"));
  const MonitorOptions monitor = StudyOptions(argc, argv);
  if (argc > 7) record_seconds = std::atof(argv[7]);
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  const SimulationOptions ref_options = StudyRecord(1);
  const Eigen::MatrixXd y = SimulatedRecord(v, layout, ref_options);
  const MonitorReference reference =
      BuildMonitorReference(y, SimulatedRecordInfo(layout, ref_options, y), monitor);
  const ChangeModel model = MakeChangeModel(reference, v, layout);
  PrintAgreement(reference, model);
  PrintGapAtTheOrder(reference, v, layout);

  // The model at each tested speed: the residual's shift from the standing reference's
  // (eq. 9.9) and the change model at that speed.
  std::map<double, Eigen::VectorXd> shifts;
  std::map<double, ChangeModel> models;
  for (double speed : {8.0, 15.0}) {
    shifts[speed] = SpeedShift(reference, v, layout, 0, speed);
    models.emplace(speed, MakeChangeModel(reference, v, layout, speed));
  }

  struct Case {
    std::string road;
    double speed_m_s;  // m/s
    std::vector<Fault> faults;
    std::string name;
    bool shifted = false;  // the model's speed shift taken out
  };
  std::vector<Case> cases = {{"white", 0.0, {}, "healthy, white road"},
                             {"iso8608:C", 15.0, {}, "healthy, ISO 8608 C at 15 m/s"},
                             {"iso8608:C", 8.0, {}, "healthy, ISO 8608 C at 8 m/s"}};
  for (const char* f : {"FL:damper:0.25", "FL:damper:0.5", "FL:damper:0.8",
                        "FR:damper:0.5", "RL:damper:0.5", "RR:damper:0.5",
                        "RR:damper:0.8", "FL:spring:0.2", "RR:spring:0.2"}) {
    cases.push_back({"white", 0.0, {ParseFault(f)}, f});
  }
  // Two parts changed at once: the location counts an alarm pointing to either.
  cases.push_back({"white",
                   0.0,
                   {ParseFault("FL:damper:0.8"), ParseFault("RR:spring:0.2")},
                   "FL:damper:0.8 and RR:spring:0.2"});
  const std::string shifted = ", the model's speed shift out";
  cases.push_back(
      {"iso8608:C", 15.0, {}, "healthy, ISO 8608 C at 15 m/s" + shifted, true});
  cases.push_back({"iso8608:C", 8.0, {}, "healthy, ISO 8608 C at 8 m/s" + shifted, true});
  for (const char* f : {"FL:damper:0.25", "FL:damper:0.5", "RR:damper:0.5"}) {
    cases.push_back({"iso8608:C",
                     15.0,
                     {ParseFault(f)},
                     std::string(f) + ", ISO 8608 C at 15 m/s" + shifted,
                     true});
  }
  std::vector<Outcome> results(cases.size() * seeds);
  internal::ParallelFor(static_cast<int>(results.size()), [&](int k) {
    const Case& c = cases[k / seeds];
    results[k] = c.shifted
                     ? RunOnce(reference, models.at(c.speed_m_s), &shifts.at(c.speed_m_s),
                               monitor, c.road, c.speed_m_s, c.faults, 100 + k % seeds)
                     : RunOnce(reference, model, nullptr, monitor, c.road, c.speed_m_s,
                               c.faults, 100 + k % seeds);
  });

  // Healthy, white road: the chi2 distribution against the one reference, and against
  // independent ones.
  std::vector<MonitorResult> healthy;
  for (int k = 0; k < seeds; ++k) healthy.push_back(results[k].test);
  PrintHealthyDistribution(healthy, "against the one reference");
  PrintTestShareScatter(healthy, reference);
  PrintIndependentReferences(monitor, seeds);
  std::printf(
      "| records | alarms (false-alarm rate 0.01) | median p-value | median ν (eq. 9.5b) "
      "| alarms pointing to the faulty part | median estimated change of it "
      "| min-max (eq. 9.10): alarms pointing to it | its median change "
      "| its median separability |\n"
      "|---|---|---|---|---|---|---|---|---|\n");
  for (size_t c = 0; c < cases.size(); ++c) {
    int alarms = 0, located = 0, min_max_located = 0;
    std::vector<double> p, change, nus, min_max_change, separability;
    auto changed = [&](const std::string& name) {
      return std::any_of(cases[c].faults.begin(), cases[c].faults.end(),
                         [&](const Fault& f) { return ParameterName(f) == name; });
    };
    for (int s = 0; s < seeds; ++s) {
      const Outcome& o = results[c * seeds + s];
      alarms += o.test.alarm;
      p.push_back(o.test.p_value);
      nus.push_back(o.test.covariance_dof);
      if (cases[c].faults.empty()) continue;
      const std::string part = ParameterName(cases[c].faults[0]);
      // The test's alarms (eq. 9.5), located by the part that explains the residual
      // best.
      located += o.test.alarm && changed(o.location.parts.front().part);
      for (const PartSensitivity& ps : o.location.parts) {
        if (ps.part == part) change.push_back(ps.change);
      }
      min_max_located += o.test.alarm && changed(o.min_max.parts.front().part);
      for (const PartSensitivity& ps : o.min_max.parts) {
        if (ps.part != part) continue;
        min_max_change.push_back(ps.change);
        separability.push_back(ps.separability);
      }
    }
    std::nth_element(p.begin(), p.begin() + p.size() / 2, p.end());
    std::string where = "-", how_much = "-", min_max_where = "-", min_max_how_much = "-",
                separable = "-";
    // The upper median, in percent.
    auto percent = [](std::vector<double> x) {
      std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
      return std::to_string(static_cast<int>(std::lround(100 * x[x.size() / 2]))) + " %";
    };
    if (!change.empty()) {
      where = std::to_string(located) + "/" + std::to_string(alarms);
      how_much = percent(change);
      min_max_where = std::to_string(min_max_located) + "/" + std::to_string(alarms);
      min_max_how_much = percent(min_max_change);
      char buffer[32];
      std::snprintf(buffer, sizeof buffer, "%.2f", internal::Median(separability));
      separable = buffer;
    }
    std::printf("| %s | %d/%d | %.3g | %.1f | %s | %s | %s | %s | %s |\n",
                cases[c].name.c_str(), alarms, seeds, p[p.size() / 2],
                internal::Median(nus), where.c_str(), how_much.c_str(),
                min_max_where.c_str(), min_max_how_much.c_str(), separable.c_str());
  }
  PrintSpreadCarsAtSpeed(monitor, seeds);
  return 0;
}
