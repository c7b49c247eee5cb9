// The verdict's adequacy test over seeds (docs/verdict.md §4): calibrate's pipeline on
// simulated records of the shipped vehicles, standing on a white road and at 15 m/s on
// an ISO 8608 class C road (the speed given, as `calibrate --speed 15`), 10 min at 100 Hz,
// 30 dB. Counts the verdicts and each no-verdict reason, and prints the adequacy
// statistics against their bounds. Prints Markdown tables.
// Usage: verdict_study [seeds=50 [DURATION_S=600]] [fault=CORNER:PART:REDUCTION]
#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "internal/parallel.h"
#include "internal/statistics.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/error.h"
#include "suspcal/health/health.h"
#include "suspcal/identification/identification.h"
#include "suspcal/simulation/road.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

struct Case {
  std::string vehicle;
  std::string road;  // "white" (standing) or "iso8608:C" (15 m/s)
  std::vector<Fault> faults;
  double duration_s = 600;
};

struct Outcome {
  std::string error;  // the pipeline threw
  Verdict verdict = Verdict::kNoVerdict;
  std::vector<std::string> reasons;
  bool wrong_flag = false;  // a part flagged that was not faulty
  bool found = false;       // the faulty part flagged, and no other
  // The adequacy statistics over their bounds' statistical part, and their values.
  double mismatch = 0, mismatch_limit = 0;
  double worst_band = 0;      // the largest band mismatch / its limit
  double worst_power_db = 0;  // the largest |power_db| / its limit
  // Some statistic beyond its bound's statistical part alone (the allowances at 0).
  bool statistical_rejection = false;
};

Outcome RunOnce(const Case& c, std::uint64_t seed) {
  const Vehicle nominal = ReadVehicle(c.vehicle);
  const SensorLayout layout = CornerLayout(nominal);
  SimulationOptions simulation;
  simulation.duration_s = c.duration_s;
  simulation.noise_snr_db = 30;
  simulation.seed = seed;
  simulation.faults = c.faults;
  simulation.road = ParseRoad(c.road, c.road == "white" ? 0.0 : 15.0);
  const Eigen::MatrixXd y = SimulatedRecord(nominal, layout, simulation);
  const RecordingInfo info = SimulatedRecordInfo(layout, simulation, y, "simulated");
  Outcome out;
  try {
    IdentificationOptions identification = CalibrationIdentificationOptions();
    if (simulation.road.speed_m_s > 0)
      identification.input_delay_s = InputDelay(simulation.road, nominal.wheelbase());
    const IdentificationResult id = IdentifyData(y, info, identification);
    const SpectralCalibrationOptions spectral;
    const CalibrationSummary s = CalibrateModalThenSpectral(
        nominal, layout, id.modes, RecordSpectrum(y, simulation.sample_rate_hz, spectral),
        simulation.road, CalibrationOptions(), spectral);
    const HealthAssessment h = AssessHealth(s, nominal, HealthOptions());
    out.verdict = h.verdict;
    for (const AdequacyFinding& f : h.reasons) out.reasons.push_back(f.reason);
    bool faulty_flagged = false;
    for (Corner corner : kAllCorners) {
      for (Part part : {Part::kSpring, Part::kDamper}) {
        const PartHealth& p =
            part == Part::kSpring ? h.corner(corner).spring : h.corner(corner).damper;
        const bool faulty = std::any_of(c.faults.begin(), c.faults.end(), [&](auto& f) {
          return f.corner == corner && f.part == part;
        });
        if (p.flagged && !faulty) out.wrong_flag = true;
        if (p.flagged && faulty) faulty_flagged = true;
      }
    }
    out.found = faulty_flagged && !out.wrong_flag;
    out.mismatch = s.adequacy.mismatch;
    out.mismatch_limit = s.adequacy.mismatch_limit;
    const AdequacyOptions a;
    out.statistical_rejection = out.mismatch > out.mismatch_limit - a.mismatch_allowance;
    for (const BandAdequacy& b : s.adequacy.bands) {
      out.worst_band = std::max(out.worst_band, b.mismatch / b.mismatch_limit);
      out.statistical_rejection |= b.mismatch > b.mismatch_limit - a.band_allowance;
      for (double p : b.power_db) {
        out.worst_power_db =
            std::max(out.worst_power_db, std::abs(p) / b.power_limit_db);
        out.statistical_rejection |=
            std::abs(p) > b.power_limit_db - a.power_allowance_db;
      }
    }
  } catch (const Error& e) {
    out.error = e.what();
  }
  return out;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

void Report(const Case& c, const std::vector<Outcome>& outcomes) {
  int healthy = 0, faults = 0, open = 0, errors = 0, wrong = 0, found = 0,
      statistical = 0;
  std::map<std::string, int> reasons;
  std::vector<double> mismatch, band, power;
  double limit = 0;
  for (const Outcome& o : outcomes) {
    if (!o.error.empty()) {
      ++errors;
      continue;
    }
    healthy += o.verdict == Verdict::kHealthy;
    faults += o.verdict == Verdict::kFaults;
    open += o.verdict == Verdict::kNoVerdict;
    wrong += o.wrong_flag;
    found += o.found;
    statistical += o.statistical_rejection;
    for (const std::string& r : o.reasons) ++reasons[r];
    mismatch.push_back(o.mismatch);
    band.push_back(o.worst_band);
    power.push_back(o.worst_power_db);
    limit = o.mismatch_limit;
  }
  std::string why;
  for (const auto& [reason, count] : reasons)
    why += fmt::format("{}{} {}", why.empty() ? "" : ", ", reason, count);
  fmt::print(
      "| {} | {} | {} | {:.0f} s | {} | {} | {} | {} | {} | {} | {:.3f} / {:.3f} / {:.3f} "
      "| {:.2f} | {:.2f} | {} | {} |\n",
      c.vehicle, c.road, c.faults.empty() ? "healthy" : FaultToString(c.faults[0]),
      c.duration_s, outcomes.size(), healthy, faults, open, wrong,
      c.faults.empty() ? "-" : fmt::format("{}", found), Quantile(mismatch, 0.5),
      Quantile(mismatch, 0.99), limit, Quantile(band, 0.99), Quantile(power, 0.99),
      statistical, why.empty() ? (errors ? fmt::format("{} errors", errors) : "-") : why);
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 50;
  double duration_s = 600;
  std::vector<Fault> faults;
  int positional = 0;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg.rfind("fault=", 0) == 0) {
      try {
        faults.push_back(ParseFault(arg.substr(6)));
      } catch (const Error& e) {
        fmt::print(stderr, "{}\n", e.what());
        return 2;
      }
    } else if (positional++ == 0) {
      seeds = std::atoi(argv[a]);
    } else {
      duration_s = std::atof(argv[a]);
    }
  }
  fmt::print(
      "| vehicle | road | fault | length | runs | healthy | faults | no verdict | wrong "
      "part flagged | fault found alone | m median / 99 % / bound | worst band / bound "
      "(99 %) | worst power / bound (99 %) | beyond the statistical bounds alone | "
      "no-verdict reasons |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const char* vehicle : {"reference_sedan", "midsize_suv"}) {
    for (const char* road : {"white", "iso8608:C"}) {
      const Case c{vehicle, road, faults, duration_s};
      std::vector<Outcome> outcomes(seeds);
      internal::ParallelFor(seeds, [&](int k) { outcomes[k] = RunOnce(c, 1000 + k); });
      Report(c, outcomes);
    }
  }
  return 0;
}
