// The verdict over seeds (docs/verdict.md §4): calibrate's pipeline on simulated records
// of the shipped vehicles, standing on a white road and at 15 m/s on an ISO 8608 class C
// road (the speed given, as `calibrate --speed 15`), 10 min at 100 Hz, 30 dB. Counts the
// verdicts and each no-verdict reason, and prints the adequacy statistics against their
// bounds. Prints Markdown tables.
// Usage: verdict_study [seeds=50 [DURATION_S=600]] [fault=CORNER:PART:REDUCTION]
//        verdict_study short [seeds=40]   (healthy records of 60, 120 and 300 s)
//        verdict_study nonlinear [cars=40] [offset|linear]
//          cars that are not the model (RealisticCar below; with `offset`, sensors
//          0.15 m inboard of and 0.1 m nearer the middle than the layout says), judged
//          against the vehicle file a healthy reference car's 40-minute calibration on
//          the same test writes (`calibrate --write-vehicle`): `cars` healthy cars and
//          `cars` with a 25 % damper loss, at each corner in turn; with `linear`, the
//          spectral fit never adds the suspension forces (eq. 12.7 of docs/verdict.md).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "internal/parallel.h"
#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/error.h"
#include "suspcal/health/health.h"
#include "suspcal/identification/identification.h"
#include "suspcal/simulation/road.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/simulation/simulation.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

struct Case {
  std::string vehicle;
  std::string road;  // "white" (standing) or "iso8608:C" (15 m/s)
  std::vector<Fault> faults;
  double duration_s = 600;
  SuspensionNonlinearity nonlinearity;
  bool offset_sensors = false;
  std::optional<Vehicle> reference;  // judged against (the shipped file when empty)

  std::string FaultText() const {
    return faults.empty() ? "healthy" : FaultToString(faults[0]);
  }
};

// The study's car that is not the model: dampers at 0.6 / 1.4 of their coefficient in
// bound / rebound, digressive beyond 0.2 m/s (slope 0.5); springs 20 % stiffer at 5 cm;
// bump stops of 5 k beyond 5 cm of compression.
SuspensionNonlinearity RealisticCar() {
  SuspensionNonlinearity n;
  n.bound_factor = 0.6;
  n.rebound_factor = 1.4;
  n.knee_velocity_m_s = 0.2;
  n.knee_slope = 0.5;
  n.progression = 0.2;
  n.bump_clearance_m = 0.05;
  n.bump_stop_factor = 5;
  return n;
}

// The layout's sensors moved 0.15 m inboard and 0.1 m towards the middle of the car.
SensorLayout OffsetLayout(SensorLayout layout) {
  for (Sensor& s : layout.sensors) {
    s.position.x -= std::copysign(0.1, s.position.x);
    s.position.y -= std::copysign(0.15, s.position.y);
  }
  return layout;
}

class Collector : public SampleSink {
 public:
  explicit Collector(int channels) : channels_(channels) {}
  void Consume(double, const Eigen::Ref<const Eigen::VectorXd>& a) override {
    samples_.insert(samples_.end(), a.data(), a.data() + a.size());
  }
  Eigen::MatrixXd Matrix() const {
    return Eigen::Map<const Eigen::MatrixXd>(samples_.data(), channels_,
                                             samples_.size() / channels_);
  }

 private:
  int channels_;
  std::vector<double> samples_;
};

// calibrate's pipeline on a record of case `c` made with `seed`.
struct Calibrated {
  CalibrationSummary calibration;
  SimulationSummary simulated;
};
// The spectral fit's options of every run (`linear`: without the suspension forces).
SpectralCalibrationOptions spectral_options;

Calibrated CalibrateCase(const Case& c, std::uint64_t seed) {
  const Vehicle shipped = ReadVehicle(c.vehicle);
  const Vehicle& file = c.reference ? *c.reference : shipped;
  const SensorLayout layout = CornerLayout(shipped);
  SimulationOptions simulation;
  simulation.duration_s = c.duration_s;
  simulation.noise_snr_db = 30;
  simulation.seed = seed;
  simulation.faults = c.faults;
  simulation.nonlinearity = c.nonlinearity;
  simulation.road = ParseRoad(c.road, c.road == "white" ? 0.0 : 15.0);
  Collector record(layout.size());
  Calibrated out;
  out.simulated = Simulate(shipped, c.offset_sensors ? OffsetLayout(layout) : layout,
                           simulation, &record);
  const Eigen::MatrixXd y = record.Matrix();
  const RecordingInfo info = SimulatedRecordInfo(layout, simulation, y, "simulated");
  IdentificationOptions identification = CalibrationIdentificationOptions();
  if (simulation.road.speed_m_s > 0)
    identification.input_delay_s = InputDelay(simulation.road, file.wheelbase());
  const IdentificationResult id = IdentifyData(y, info, identification);
  const SpectralCalibrationOptions& spectral = spectral_options;
  out.calibration = CalibrateModalThenSpectral(
      file, layout, id.modes, RecordSpectrum(y, simulation.sample_rate_hz, spectral),
      simulation.road, CalibrationOptions(), spectral);
  return out;
}

struct Outcome {
  std::string error;  // the pipeline threw
  Verdict verdict = Verdict::kNoVerdict;
  std::vector<std::string> reasons;
  bool wrong_flag = false;  // a part flagged that was not faulty
  bool found = false;       // the faulty part flagged, and no other
  double mismatch = 0, mismatch_limit = 0;
  double worst_band = 0;      // the largest band mismatch over its limit
  double worst_power_db = 0;  // the largest |power_db| over its limit
  // Some statistic beyond its bound's statistical part alone (the allowances at 0).
  bool statistical_rejection = false;
  // Per part (dampers FL..RR, then springs): the estimate over the simulated car's
  // equivalent linear value (docs/model.md eq. 10.2), minus 1.
  std::array<double, 2 * kNumCorners> equivalent_error{};
  std::array<double, 2 * kNumCorners> relative_sigma{};  // the estimates' sigma / value
};

bool Faulty(const Case& c, Corner corner, Part part) {
  return std::any_of(c.faults.begin(), c.faults.end(), [&](const Fault& f) {
    return f.corner == corner && f.part == part;
  });
}

void ReadAdequacy(const Adequacy& adequacy, Outcome* out) {
  const AdequacyOptions a;
  out->mismatch = adequacy.mismatch;
  out->mismatch_limit = adequacy.mismatch_limit;
  out->statistical_rejection = out->mismatch > out->mismatch_limit - a.mismatch_allowance;
  for (const BandAdequacy& b : adequacy.bands) {
    out->worst_band = std::max(out->worst_band, b.mismatch / b.mismatch_limit);
    out->statistical_rejection |= b.mismatch > b.mismatch_limit - a.band_allowance;
    for (double p : b.power_db) {
      out->worst_power_db = std::max(out->worst_power_db, std::abs(p) / b.power_limit_db);
      out->statistical_rejection |= std::abs(p) > b.power_limit_db - a.power_allowance_db;
    }
  }
}

Outcome RunOnce(const Case& c, std::uint64_t seed) {
  Outcome out;
  try {
    const Calibrated run = CalibrateCase(c, seed);
    const CalibrationSummary& s = run.calibration;
    const HealthAssessment h =
        AssessHealth(s, c.reference ? *c.reference : ReadVehicle(c.vehicle), HealthOptions());
    out.verdict = h.verdict;
    for (const AdequacyFinding& f : h.reasons) out.reasons.push_back(f.reason);
    bool faulty_flagged = false;
    for (Corner corner : kAllCorners) {
      const int i = Index(corner);
      for (Part part : {Part::kDamper, Part::kSpring}) {
        const bool damper = part == Part::kDamper;
        const PartHealth& p = damper ? h.corner(corner).damper : h.corner(corner).spring;
        if (p.flagged && !Faulty(c, corner, part)) out.wrong_flag = true;
        if (p.flagged && Faulty(c, corner, part)) faulty_flagged = true;
        const double equivalent = damper ? run.simulated.equivalent_damper_coefficient[i]
                                         : run.simulated.equivalent_spring_stiffness[i];
        const ParameterEstimate* e = s.Find(ParameterName(corner, part));
        out.equivalent_error[damper ? i : kNumCorners + i] = e->value / equivalent - 1;
        out.relative_sigma[damper ? i : kNumCorners + i] = e->std_dev / e->value;
      }
    }
    out.found = faulty_flagged && !out.wrong_flag;
    ReadAdequacy(s.adequacy, &out);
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

void PrintHeader() {
  fmt::print(
      "| vehicle | road | fault | length | runs | healthy | faults | no verdict | wrong "
      "part flagged | fault found alone | m median / 99 % / bound | worst band / bound "
      "(99 %) | worst power / bound (99 %) | beyond the statistical bounds alone | "
      "dampers / springs against the equivalent linear (mean) | error / σ RMS | "
      "no-verdict reasons |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
}

void Report(const Case& c, const std::string& fault, const std::vector<Outcome>& outcomes) {
  int healthy = 0, faults = 0, open = 0, errors = 0, wrong = 0, found = 0, statistical = 0;
  std::map<std::string, int> reasons;
  std::vector<double> mismatch, band, power;
  double limit = 0, damper_error = 0, spring_error = 0, z_squares = 0;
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
    for (int p = 0; p < kNumCorners; ++p) {
      damper_error += o.equivalent_error[p];
      spring_error += o.equivalent_error[kNumCorners + p];
    }
    for (int p = 0; p < 2 * kNumCorners; ++p) {
      const double z = o.equivalent_error[p] / o.relative_sigma[p];
      z_squares += z * z;
    }
  }
  const double n = static_cast<double>(kNumCorners * mismatch.size());
  std::string why;
  for (const auto& [reason, count] : reasons)
    why += fmt::format("{}{} {}", why.empty() ? "" : ", ", reason, count);
  if (errors) why += fmt::format("{}{} errors", why.empty() ? "" : ", ", errors);
  fmt::print(
      "| {} | {} | {} | {:.0f} s | {} | {} | {} | {} | {} | {} | {:.3f} / {:.3f} / {:.3f} "
      "| {:.2f} | {:.2f} | {} | {:+.1f} % / {:+.1f} % | {:.2f} | {} |\n",
      c.vehicle, c.road, fault, c.duration_s, outcomes.size(), healthy, faults, open, wrong,
      c.faults.empty() && fault == "healthy" ? "-" : fmt::format("{}", found),
      Quantile(mismatch, 0.5), Quantile(mismatch, 0.99), limit, Quantile(band, 0.99),
      Quantile(power, 0.99), statistical, 100 * damper_error / n, 100 * spring_error / n,
      std::sqrt(z_squares / (2 * n)), why.empty() ? "-" : why);
}

// The healthy or faulty cars of the shipped files, `seeds` of each case.
void HealthyStudy(int seeds, double duration_s, const std::vector<Fault>& faults) {
  PrintHeader();
  for (const char* vehicle : {"reference_sedan", "midsize_suv"}) {
    for (const char* road : {"white", "iso8608:C"}) {
      Case c;
      c.vehicle = vehicle;
      c.road = road;
      c.faults = faults;
      c.duration_s = duration_s;
      std::vector<Outcome> outcomes(seeds);
      internal::ParallelFor(seeds, [&](int k) { outcomes[k] = RunOnce(c, 1000 + k); });
      Report(c, c.FaultText(), outcomes);
    }
  }
}

// Healthy cars of the shipped files on records of 60, 120 and 300 s.
void ShortStudy(int seeds) {
  PrintHeader();
  for (double duration : {60.0, 120.0, 300.0}) {
    for (const char* vehicle : {"reference_sedan", "midsize_suv"}) {
      for (const char* road : {"white", "iso8608:C"}) {
        Case c;
        c.vehicle = vehicle;
        c.road = road;
        c.duration_s = duration;
        std::vector<Outcome> outcomes(seeds);
        internal::ParallelFor(seeds, [&](int k) { outcomes[k] = RunOnce(c, 1000 + k); });
        Report(c, "healthy", outcomes);
      }
    }
  }
}

// Cars that are not the model, against a reference car's calibration on the same test.
void NonlinearStudy(int cars, bool offset) {
  PrintHeader();
  for (const char* vehicle : {"reference_sedan", "midsize_suv"}) {
    for (const char* road : {"white", "iso8608:C"}) {
      Case reference;
      reference.vehicle = vehicle;
      reference.road = road;
      reference.duration_s = 2400;
      reference.nonlinearity = RealisticCar();
      reference.offset_sensors = offset;
      const Vehicle file = CalibrateCase(reference, 999).calibration.fitted;
      Case healthy = reference;
      healthy.duration_s = 600;
      healthy.reference = file;
      std::vector<Outcome> outcomes(cars);
      internal::ParallelFor(cars, [&](int k) { outcomes[k] = RunOnce(healthy, 1000 + k); });
      Report(healthy, "healthy", outcomes);
      std::vector<Outcome> worn(cars);
      internal::ParallelFor(cars, [&](int k) {
        Case c = healthy;
        c.faults = {{kAllCorners[k % kNumCorners], Part::kDamper, 0.25}};
        worn[k] = RunOnce(c, 2000 + k);
      });
      Report(healthy, "damper -25 % (each corner in turn)", worn);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "short") {
    ShortStudy(argc > 2 ? std::atoi(argv[2]) : 40);
    return 0;
  }
  if (argc > 1 && std::string(argv[1]) == "nonlinear") {
    const int cars = argc > 2 ? std::atoi(argv[2]) : 40;
    const bool offset = argc > 3 && std::string(argv[3]) == "offset";
    if (argc > 3 && std::string(argv[3]) == "linear")
      spectral_options.suspension_forces = MassFit::kKnown;
    NonlinearStudy(cars, offset);
    return 0;
  }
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
  HealthyStudy(seeds, duration_s, faults);
  return 0;
}
