// How much power the subspace test's residual holds for a fault, against what the
// monitor finds (docs/monitor.md §6, eqs. 9.11-9.15). For each single fault: the
// residual a faulty car shows in the limit of a long record, μ = vec(Sᵀ (P_f - P_0) U1)
// with P the model's projector (eq. 9.6) at the record's speed; its noncentrality
// λ = μᵀ Σ⁻¹ μ against each test's own covariance, and the same fault's in the records
// themselves (their Whittle information); the Neyman-Pearson bound on the power of any
// test of this residual, Φ(√λ - z_α), and the record length at which it reaches 95 %;
// the alarms and the alarms at the right part of the omnibus test (eq. 9.5) and of the
// directional alarm (eq. 9.15), predicted for a Gaussian residual of that mean and a
// Wishart covariance (Monte Carlo) and seen on the simulated records; and, over the
// healthy records, each part's statistic against its null mean (eq. 9.14). Each test
// record (seed 100 + k, the fault's) has a standing healthy reference of its own (seed
// 3000 + k), so that the records are independent draws. Prints Markdown.
// Usage: monitor_power [seeds=40 [band=body|ride [speed=0 [SECONDS=600
//                      [ORDER NULL ROWS [BLOCKS [ORDERS [COVARIANCE]]]]]]]]
//        (speed > 0: the test records on ISO 8608 C at that speed, m/s, with the
//        nominal model's speed shift taken out, eq. 9.9; SECONDS: every record's
//        duration; ORDER, NULL, ROWS, BLOCKS: the test's order, null vectors, block
//        rows and data blocks in place of the band's; ORDERS, as 10 or 6,10: more
//        tests at those orders, the directional alarm then taken over all the tests'
//        parts, "" for none; COVARIANCE: bootstrap or first-order)
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <array>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "internal/parallel.h"
#include "internal/statistics.h"
#include "monitor/internal/location_statistics.h"
#include "monitor/internal/model_hankel.h"
#include "suspcal/calibration/information_bound.h"
#include "suspcal/monitor/monitor.h"
#include "suspcal/simulation/road.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

constexpr double kFalseAlarm = 0.01;
constexpr double kGoal = 0.95;
double record_seconds = 600;       // every record's duration, s; set before any thread
constexpr int kDraws = 2000;       // Monte Carlo draws of the residual per record
constexpr int kHealthyFactor = 4;  // healthy records per faulty case's

double NormalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

// The noncentrality at which the Neyman-Pearson test of μ against 0 reaches the goal at
// the false-alarm rate: (z_{1-α} + z_goal)² (eq. 9.12).
double BoundNoncentralityForGoal() {
  const double z = internal::UpperNormalQuantile(kFalseAlarm) +
                   internal::UpperNormalQuantile(1 - kGoal);
  return z * z;
}

// μ = vec(Sᵀ (P_f - P_0) U1) (eq. 9.11) for the reference's S and U1.
Eigen::VectorXd LimitResidual(const MonitorReference& reference,
                              const Eigen::MatrixXd& faulty,
                              const Eigen::MatrixXd& healthy) {
  const Eigen::MatrixXd m =
      reference.null_space.transpose() * (faulty - healthy) * reference.subspace;
  return Eigen::Map<const Eigen::VectorXd>(m.data(), m.size());
}

// The noncentrality λ = μᵀ Σ⁻¹ μ with Σ the covariance the result's statistic
// estimates: the result's covariance is scaled as the statistic, Σ̂ ν / m with
// m = ν - p + 1 (eq. 9.5), and μᵀ Σ̂⁻¹ μ (ν - p - 1) / ν is unbiased for λ when ν Σ̂ is
// Wishart.
double Noncentrality(const MonitorResult& test, const Eigen::VectorXd& mu) {
  const double nu = test.covariance_dof, p = test.dof;
  return mu.dot(test.covariance.ldlt().solve(mu)) * (nu - p - 1) / (nu - p + 1);
}

// The record's residual along μ in the test's metric over μ's length, μᵀ Σ⁻¹ ζ / μᵀ Σ⁻¹
// μ: 1 on average when the residual's mean is the limit's.
double AlongTheLimit(const MonitorResult& test, const Eigen::VectorXd& mu) {
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(test.covariance);
  return mu.dot(ldlt.solve(test.residual)) / mu.dot(ldlt.solve(mu));
}

// What each alarm says of a record: the omnibus test (eq. 9.5) and the directional
// alarm (eq. 9.15), each raised or not and, raised, pointing to `part` or not.
struct Decision {
  bool omnibus = false, omnibus_located = false;
  bool directional = false, directional_located = false;
  bool losses = false, losses_located = false;
  std::vector<PartSensitivity> parts;  // the sensitivity tests, largest first
  int dof = 0;                         // p
  double covariance_dof = 0;           // ν

  // The six in the tables' order, to be counted.
  std::array<int, 6> Flags() const {
    return {omnibus, omnibus_located, directional, directional_located,
            losses,  losses_located};
  }
};

// From the parts' statistics, largest first, and the directional threshold
// (eq. 9.15; DirectionalThreshold).
Decision Decide(const MonitorResult& test, std::vector<PartSensitivity> parts,
                const std::string& part, double threshold, double loss_threshold) {
  Decision d;
  d.parts = std::move(parts);
  d.dof = test.dof;
  d.covariance_dof = test.covariance_dof;
  const PartSensitivity& best = d.parts.front();
  d.omnibus = test.alarm;
  d.omnibus_located = d.omnibus && best.part == part;
  d.directional = best.chi2 > threshold;
  d.directional_located = d.directional && best.part == part;
  for (const PartSensitivity& p : d.parts) {
    if (p.change >= 0) continue;
    d.losses = p.chi2 > loss_threshold;
    d.losses_located = d.losses && p.part == part;
    break;
  }
  return d;
}

// The directional alarm of tests at several orders of one record (eq. 9.16: each at
// JointFalseAlarm, the alarms joint), for either side and then for losses only: raised,
// and raised pointing to `part`.
std::array<int, 4> JointDirectionalAlarm(const std::vector<MonitorReference>& references,
                                         std::vector<MonitorResult> tests,
                                         const std::vector<const ChangeModel*>& models,
                                         const std::string& part) {
  std::vector<int> orders;
  for (size_t t = 0; t < tests.size(); ++t) {
    tests[t].false_alarm = JointFalseAlarm(kFalseAlarm, static_cast<int>(tests.size()));
    orders.push_back(static_cast<int>(references[t].subspace.cols()));
  }
  std::array<int, 4> flags{};
  for (AlarmSide side : {AlarmSide::kEither, AlarmSide::kLoss}) {
    std::vector<ChangeLocation> locations;
    for (size_t t = 0; t < tests.size(); ++t) {
      locations.push_back(LocateChange(references[t], tests[t], *models[t],
                                       LocationTest::kSensitivity, side));
    }
    const JointMonitorResult joint = CombineTests(orders, tests, locations);
    const int at = side == AlarmSide::kEither ? 0 : 2;
    flags[at] = joint.directional_alarm;
    flags[at + 1] = joint.directional_alarm && joint.points_to == part;
  }
  return flags;
}

// The four rates over draws of the Gaussian-Wishart model of eq. 9.5b (eq. 9.13): the
// residual N(μ, Σ) and its covariance's estimate W(Σ, ν) / ν, with Σ the test's (as
// estimated) and |Σ^(-1/2) μ|² the unbiased λ of Noncentrality. In Σ's whitened
// coordinates the estimate is A Aᵀ / ν with A Bartlett's lower-triangular factor
// (A_ii² ~ χ²(ν - i), A_ij ~ N(0, 1) below; Muirhead 1982, Theorem 3.2.14).
std::array<double, 6> PredictedRates(const MonitorReference& reference,
                                     const MonitorResult& test, const Eigen::VectorXd& mu,
                                     const ChangeModel& model, const std::string& part,
                                     double threshold, double loss_threshold,
                                     std::uint64_t seed) {
  const double nu = test.covariance_dof;
  const int p = test.dof;
  const double m = nu - p + 1;
  // The result's covariance is scaled as the statistic: Σ̂ ν / m (eq. 9.5).
  const Eigen::MatrixXd l =
      Eigen::LLT<Eigen::MatrixXd>(test.covariance * m / nu).matrixL();
  const Eigen::VectorXd mu_w =
      l.triangularView<Eigen::Lower>().solve(mu) * std::sqrt((nu - p - 1) / nu);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::vector<std::chi_squared_distribution<double>> diagonal;
  for (int i = 0; i < p; ++i) diagonal.emplace_back(nu - i);
  std::array<double, 6> rates{};
  MonitorResult draw = test;
  for (int d = 0; d < kDraws; ++d) {
    Eigen::VectorXd z = mu_w;
    for (int i = 0; i < p; ++i) z(i) += normal(rng);
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(p, p);
    for (int i = 0; i < p; ++i) {
      a(i, i) = std::sqrt(diagonal[i](rng));
      for (int j = 0; j < i; ++j) a(i, j) = normal(rng);
    }
    const Eigen::MatrixXd la = l * a;
    draw.covariance = la * la.transpose() / m;
    draw.residual = l * z;
    draw.chi2 = m * a.triangularView<Eigen::Lower>().solve(z).squaredNorm();
    draw.alarm = draw.chi2 > draw.threshold;
    const std::array<int, 6> flags =
        Decide(draw,
               internal::LocationStatistics(reference, draw, model,
                                            LocationTest::kSensitivity),
               part, threshold, loss_threshold)
            .Flags();
    for (int j = 0; j < 6; ++j) rates[j] += flags[j];
  }
  for (double& r : rates) r /= kDraws;
  return rates;
}

// The same fault's noncentrality in the records themselves, to first order:
// δ² F_jj with δ = ln(1 - reduction) and F the Whittle information of the 8 log
// parameters over the test's band, the noise levels and the input's covariance
// estimated along (docs/spectral_fit.md §1): what a test of the data against the
// model, this part changed or not, would have (eq. 9.12b).
double DataNoncentrality(const Eigen::MatrixXd& information, const Fault& fault) {
  const int j =
      (fault.part == Part::kDamper ? kNumCorners : 0) + static_cast<int>(fault.corner);
  const double delta = std::log1p(-fault.reduction);
  return delta * delta * information(j, j);
}

// eq. 9.14's null mean of a part's statistic, E[1 + T² / ν] E[F(1, m)] =
// (1 + (p - 1) / (ν - p)) m / (m - 2).
double PartStatisticMean(int p, double nu) {
  const double m = nu - p + 1;
  return (1 + (p - 1) / (nu - p)) * m / (m - 2);
}

// Over healthy records, each part's sensitivity statistic against its null mean
// (eq. 9.14), and the directional false alarms by the part that raised them.
void PrintPartsOnHealthyRecords(const std::vector<Decision>& healthy,
                                const ChangeModel& model) {
  std::vector<double> nu;
  for (const Decision& d : healthy) nu.push_back(d.covariance_dof);
  std::string line = fmt::format(
      "\nHealthy records (p = {}, median ν = {:.1f}): each part's statistic (eq. 9.8), "
      "mean over eq. 9.14's mean, and the directional alarms it raised:",
      healthy.front().dof, internal::Median(nu));
  for (const std::string& name : model.parts) {
    double mean = 0;
    int alarms = 0;
    for (const Decision& d : healthy) {
      for (const PartSensitivity& part : d.parts) {
        if (part.part != name) continue;
        mean += part.chi2 / PartStatisticMean(d.dof, d.covariance_dof) / healthy.size();
      }
      alarms += d.directional && d.parts.front().part == name;
    }
    line += fmt::format(" {} {:.2f}, {};", name, mean, alarms);
  }
  fmt::print("{}\n", line);
}

struct Case {
  std::string name;
  std::vector<Fault> faults;
};

std::vector<Case> Cases() {
  std::vector<Case> cases = {{"healthy", {}}};
  for (const char* f :
       {"FL:damper:0.25", "FL:damper:0.5", "FL:damper:0.8", "RR:damper:0.25",
        "RR:damper:0.5", "RR:damper:0.8", "FL:spring:0.2", "RR:spring:0.2"}) {
    cases.push_back({f, {ParseFault(f)}});
  }
  return cases;
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = std::max(5, std::atoi(argc > 1 ? argv[1] : "40"));
  const std::string band = argc > 2 ? argv[2] : "body";
  const double speed = argc > 3 ? std::atof(argv[3]) : 0.0;
  if (argc > 4) record_seconds = std::atof(argv[4]);
  MonitorOptions monitor = band == "ride" ? RideBandMonitorOptions() : MonitorOptions();
  if (argc > 7) {
    monitor.order = std::atoi(argv[5]);
    monitor.null_vectors = std::atoi(argv[6]);
    monitor.block_rows = std::atoi(argv[7]);
  }
  if (argc > 8) monitor.blocks = std::atoi(argv[8]);
  // The further tests' options: the first's at other orders.
  std::vector<MonitorOptions> more;
  for (std::string list = argc > 9 ? argv[9] : ""; !list.empty();) {
    const size_t comma = list.find(',');
    more.push_back(monitor);
    more.back().order = std::atoi(list.substr(0, comma).c_str());
    list = comma == std::string::npos ? "" : list.substr(comma + 1);
  }
  if (argc > 10 && !ParseCovarianceMethod(argv[10], &monitor.covariance)) {
    fmt::print(stderr, "monitor_power: unknown covariance \"{}\"\n", argv[10]);
    return 2;
  }
  monitor.false_alarm = kFalseAlarm;
  for (MonitorOptions& o : more) {
    o.false_alarm = kFalseAlarm;
    o.covariance = monitor.covariance;
  }
  std::vector<MonitorOptions> all = more;
  all.push_back(monitor);
  for (const MonitorOptions& o : all) {
    std::string invalid;
    if (!o.IsValid(&invalid)) {
      fmt::print(stderr, "monitor_power: {}\n", invalid);
      return 2;
    }
  }
  const Vehicle nominal = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(nominal);
  const RoadOptions road = speed > 0 ? ParseRoad("iso8608:C", speed) : RoadOptions();

  SimulationOptions options;
  options.noise_snr_db = 30;
  options.duration_s = record_seconds;
  // The healthy case has more records, for its false alarms.
  const int healthy_records = kHealthyFactor * seeds;
  std::vector<MonitorReference> references(healthy_records);
  // more_references[t][k]: record k's reference for the further test t.
  std::vector<std::vector<MonitorReference>> more_references(
      more.size(), std::vector<MonitorReference>(healthy_records));
  internal::ParallelFor(healthy_records, [&](int k) {
    SimulationOptions o = options;
    o.seed = 3000 + k;
    const Eigen::MatrixXd y = SimulatedRecord(nominal, layout, o);
    const RecordingInfo info = SimulatedRecordInfo(layout, o, y);
    references[k] = BuildMonitorReference(y, info, monitor);
    for (size_t t = 0; t < more.size(); ++t)
      more_references[t][k] = BuildMonitorReference(y, info, more[t]);
  });
  // The change model and the projectors depend on a reference only through its geometry.
  const ChangeModel model = MakeChangeModel(references[0], nominal, layout, speed);
  std::vector<ChangeModel> more_models;
  std::string more_orders;
  for (size_t t = 0; t < more.size(); ++t) {
    more_models.push_back(MakeChangeModel(more_references[t][0], nominal, layout, speed));
    more_orders += fmt::format("{}{}", t > 0 ? ", " : "", more[t].order);
  }
  const Eigen::MatrixXd healthy_projector =
      internal::ModelProjector(nominal, layout, road, references[0], monitor.order);
  InformationBoundOptions bound_options;
  bound_options.duration_s = record_seconds;
  bound_options.band_low_hz = monitor.band_low_hz;
  bound_options.band_high_hz = monitor.band_high_hz;
  bound_options.unknown_input_correlation = true;
  const Eigen::MatrixXd information =
      ComputeInformationBound(nominal, layout, road, bound_options).covariance.inverse();
  const double bound_lambda = BoundNoncentralityForGoal();
  const double z_alarm = internal::UpperNormalQuantile(kFalseAlarm);

  fmt::print(
      "{} band (order {}, {} null vectors, {} block rows, {} blocks, {} covariance), "
      "test records {}, "
      "{} s, 30 dB, {} per fault and {} healthy, each against its own standing "
      "reference; false-alarm rate {}. The Neyman-Pearson bound reaches {:.0f} % at "
      "λ = {:.2f}. Each cell \"predicted / seen\".\n\n",
      band, monitor.order, monitor.null_vectors, references[0].block_rows, monitor.blocks,
      CovarianceMethodName(monitor.covariance),
      speed > 0 ? fmt::format("on ISO 8608 C at {} m/s", speed) : "standing",
      record_seconds, seeds, healthy_records, kFalseAlarm, 100 * kGoal, bound_lambda);
  fmt::print(
      "| records | median λ (eq. 9.11) | the residual along μ over ‖μ‖, mean | "
      "Neyman-Pearson bound (eq. 9.12), mean | the records' own λ (eq. 9.12b) | record "
      "length for the bound's {:.0f} %, median [s] | omnibus test (eq. 9.5): alarms | "
      "at the right part | directional alarm (eq. 9.15): alarms | at the right part | "
      "losses only: alarms | at the right part |{}\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|{}\n",
      100 * kGoal,
      more.empty() ? ""
                   : fmt::format(" with order {} too: alarms | at the right part | "
                                 "losses only: alarms | at the right part |",
                                 more_orders),
      more.empty() ? "" : "---|---|---|---|");
  std::vector<Decision> healthy;
  for (const Case& c : Cases()) {
    const int n = c.faults.empty() ? healthy_records : seeds;
    const std::string part =
        c.faults.empty() ? "" : ParameterName(c.faults[0].corner, c.faults[0].part);
    const Eigen::MatrixXd faulty_projector = internal::ModelProjector(
        ApplyFaults(nominal, c.faults), layout, road, references[0], monitor.order);
    std::vector<double> lambda(n), bound(n), along(n);
    std::vector<std::array<double, 6>> predicted(n);
    std::vector<Decision> seen(n);
    std::vector<std::array<int, 4>> joint(n);
    internal::ParallelFor(n, [&](int k) {
      SimulationOptions o = options;
      o.seed = 100 + k;
      o.road = road;
      o.faults = c.faults;
      const Eigen::MatrixXd y = SimulatedRecord(nominal, layout, o);
      const RecordingInfo info = SimulatedRecordInfo(layout, o, y);
      // The record tested against a standing reference, the speed's shift taken out.
      const auto test_at_speed = [&](const MonitorReference& r,
                                     const MonitorOptions& test_options) {
        const MonitorResult result = TestRecording(r, y, info, test_options);
        if (speed <= 0) return result;
        return ShiftResidual(result, SpeedShift(r, nominal, layout, 0, speed));
      };
      const MonitorReference& reference = references[k];
      const MonitorResult test = test_at_speed(reference, monitor);
      const ChangeLocation location = LocateChange(
          reference, test, model, LocationTest::kSensitivity, AlarmSide::kEither);
      if (!more.empty()) {
        std::vector<MonitorReference> all_references = {reference};
        std::vector<MonitorResult> tests = {test};
        std::vector<const ChangeModel*> models = {&model};
        for (size_t t = 0; t < more.size(); ++t) {
          all_references.push_back(more_references[t][k]);
          tests.push_back(test_at_speed(more_references[t][k], more[t]));
          models.push_back(&more_models[t]);
        }
        joint[k] = JointDirectionalAlarm(all_references, tests, models, part);
      }
      const double threshold = location.threshold;
      const double loss_threshold = DirectionalThreshold(
          test.dof, test.covariance_dof, kFalseAlarm, 8, AlarmSide::kLoss);
      seen[k] = Decide(test, location.parts, part, threshold, loss_threshold);
      const Eigen::VectorXd mu =
          LimitResidual(reference, faulty_projector, healthy_projector);
      lambda[k] = Noncentrality(test, mu);
      along[k] = c.faults.empty() ? 0 : AlongTheLimit(test, mu);
      bound[k] = NormalCdf(std::sqrt(lambda[k]) - z_alarm);
      predicted[k] = PredictedRates(reference, test, mu, model, part, threshold,
                                    loss_threshold, 7000 + k);
    });
    std::array<double, 6> predicted_sum{};
    std::array<int, 6> seen_sum{};
    std::vector<double> length;
    std::array<int, 4> joint_sum{};
    for (int k = 0; k < n; ++k) {
      for (int j = 0; j < 4; ++j) joint_sum[j] += joint[k][j];
      const std::array<int, 6> flags = seen[k].Flags();
      for (int j = 0; j < 6; ++j) {
        predicted_sum[j] += predicted[k][j];
        seen_sum[j] += flags[j];
      }
      if (lambda[k] > 0) length.push_back(record_seconds * bound_lambda / lambda[k]);
    }
    auto cell = [&](int j) {
      if (part.empty() && j % 2 == 1) return std::string("-");
      return fmt::format("{:.1f} / {}", predicted_sum[j], seen_sum[j]);
    };
    const auto mean = [n](const std::vector<double>& x) {
      return std::accumulate(x.begin(), x.end(), 0.0) / n;
    };
    const std::string joint_cells =
        more.empty()   ? ""
        : part.empty() ? fmt::format(" {} | - | {} | - |", joint_sum[0], joint_sum[2])
                       : fmt::format(" {} | {} | {} | {} |", joint_sum[0], joint_sum[1],
                                     joint_sum[2], joint_sum[3]);
    fmt::print(
        "| {} ({}) | {:.2f} | {} | {:.3f} | {} | {} | {} | {} | {} | {} | {} | {} |{}\n",
        c.name, n, internal::Median(lambda),
        part.empty() ? "-" : fmt::format("{:.2f}", mean(along)), mean(bound),
        part.empty() ? "-"
                     : fmt::format("{:.0f}", DataNoncentrality(information, c.faults[0])),
        length.empty() ? "-" : fmt::format("{:.0f}", internal::Median(length)), cell(0),
        cell(1), cell(2), cell(3), cell(4), cell(5), joint_cells);
    if (part.empty()) healthy = seen;
  }
  PrintPartsOnHealthyRecords(healthy, model);
  return 0;
}
