// Accuracy of `calibrate` over seeds: simulated recordings of the shipped vehicles,
// healthy, each corner's damper at -25/-50/-80 % and each spring at -20 %, on a white
// road standing and an ISO 8608 class C road at 15 m/s; 10 min at 100 Hz, 30 dB. Errors
// of each corner's k and c against the truth, reported sigma against the scatter,
// detection and false flags. Prints Markdown tables.
// Usage: calibration_accuracy [seeds=10 [VEHICLE [ROAD]]] [SETTING=VALUE...]
//        (optionally one vehicle, road; settings method=cov|data, shape_std=X, hops=0|1,
//        max_order=N, delay=road|0: whether the identification is told the road's input
//        delay; spectral=1|0: calibrate's default spectral refinement, or the modal fit
//        alone; of the spectral fit rear_inputs=1|0, masses=at_speed|known|free,
//        aliasing=1|0, segment=S, covariance=sandwich|information)
//        calibration_accuracy length [seeds=10]   (FL damper -50 %, 60-1200 s)
//        calibration_accuracy bound [seeds=10]    (healthy: std against the Cramér-Rao
//        bound)
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "internal/parallel.h"
#include "internal/statistics.h"
#include "suspcal/calibration/calibration.h"
#include "suspcal/calibration/information_bound.h"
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

  std::string FaultText() const {
    return faults.empty() ? "healthy" : FaultToString(faults[0]);
  }
};

// calibrate's settings, the defaults unless changed on the command line.
struct Settings {
  IdentificationOptions identification = CalibrationIdentificationOptions();
  CalibrationOptions calibration;
  // Tell the identification the road's front-to-rear delay (calibrate --speed); off by
  // default, like calibrate.
  bool skip_delay = false;
  // Refine the modal fit by the record's spectrum, as calibrate does by default
  // (--fit spectral); spectral=0: the modal fit alone (--fit modal).
  bool spectral = true;
  SpectralCalibrationOptions spectral_options;
};
// Runs whose modal fit could not be made, so that the spectral fit started from the
// nominal values.
std::atomic<int> modal_fallbacks{0};

Settings settings = [] {
  Settings s;
  // The shapes' sigmas are printed beside their scatter, and shape_std_scale= uses them.
  s.identification.ssi.shape_jackknife_groups = SsiOptions().shape_jackknife_groups;
  return s;
}();

struct Outcome {
  bool fitted = false;
  std::string error;
  // Per corner: relative errors of k and c, and their reported relative sigmas.
  std::array<double, kNumCorners> k_error{}, c_error{}, k_sigma{}, c_sigma{};
  std::array<bool, kNumCorners> k_flag{}, c_flag{};
  // The fit's covariance scale, max(1, chi² over its expected value).
  double covariance_scale = NAN;
  // Per body mode (bounce, pitch, roll): the per-component scatter of the identified
  // unit-norm shape outside the true mode's shape, NaN when not identified.
  std::array<double, 3> shape_scatter{NAN, NAN, NAN};
  // The identification's own jackknife sigma of those shapes.
  std::array<double, 3> shape_sigma{NAN, NAN, NAN};
};

double ShapeScatter(const Eigen::VectorXcd& identified, const Eigen::VectorXcd& truth) {
  const Eigen::VectorXcd q = identified.normalized();
  const Eigen::VectorXcd t = truth.normalized();
  const Eigen::VectorXcd r = q - t * t.dot(q);
  return std::sqrt(r.squaredNorm() / (2.0 * (q.size() - 1)));
}

Outcome RunOnce(const Case& c, std::uint64_t seed) {
  const Vehicle nominal = ReadVehicle(c.vehicle);
  const Vehicle truth = ApplyFaults(nominal, c.faults);
  const SensorLayout layout = CornerLayout(nominal);
  SimulationOptions options;
  options.duration_s = c.duration_s;
  options.noise_snr_db = 30;
  options.seed = seed;
  options.faults = c.faults;
  options.road = ParseRoad(c.road, c.road == "white" ? 0.0 : 15.0);
  const Eigen::MatrixXd y = SimulatedRecord(nominal, layout, options);
  const RecordingInfo info = SimulatedRecordInfo(layout, options, y, "simulated");
  Outcome out;
  try {
    IdentificationOptions identification = settings.identification;
    if (settings.skip_delay)
      identification.input_delay_s = InputDelay(options.road, nominal.wheelbase());
    IdentificationResult id = IdentifyData(y, info, identification);
    LabelModes(nominal, layout, &id);
    const std::vector<Mode> true_modes = ComputeModes(truth, layout);
    for (size_t k = 0; k < id.modes.size(); ++k) {
      ModeLabel label;
      if (ParseModeLabel(id.labels[k], &label) && IsBodyMode(label)) {
        out.shape_sigma[static_cast<int>(label)] = id.modes[k].shape_std;
        out.shape_scatter[static_cast<int>(label)] =
            ShapeScatter(id.modes[k].shape, true_modes[static_cast<int>(label)].shape);
      }
    }
    CalibrationSummary s;
    if (settings.spectral) {
      std::string note;
      s = CalibrateModalThenSpectral(
          nominal, layout, id.modes,
          RecordSpectrum(y, options.sample_rate_hz, settings.spectral_options),
          options.road, settings.calibration, settings.spectral_options, &note);
      if (!note.empty()) ++modal_fallbacks;
    } else {
      s = Calibrate(nominal, layout, id.modes, settings.calibration);
    }
    const HealthAssessment h = AssessHealth(s, nominal, HealthOptions());
    for (Corner corner : kAllCorners) {
      const int i = Index(corner);
      const ParameterEstimate* k = s.Find(ParameterName(corner, Part::kSpring));
      const ParameterEstimate* d = s.Find(ParameterName(corner, Part::kDamper));
      out.k_error[i] = k->value / truth.corner(corner).spring_stiffness - 1;
      out.c_error[i] = d->value / truth.corner(corner).damper_coefficient - 1;
      out.k_sigma[i] = k->std_dev / truth.corner(corner).spring_stiffness;
      out.c_sigma[i] = d->std_dev / truth.corner(corner).damper_coefficient;
      out.k_flag[i] = h.corner(corner).spring.flagged;
      out.c_flag[i] = h.corner(corner).damper.flagged;
    }
    out.covariance_scale = s.covariance_scale;
    out.fitted = true;
  } catch (const Error& e) {
    out.error = e.what();
  }
  return out;
}

struct Moments {
  std::vector<double> values;
  double MeanAbs() const {
    double s = 0;
    for (double v : values) s += std::abs(v);
    return values.empty() ? NAN : s / values.size();
  }
  double Mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? NAN : s / values.size();
  }
  double Std() const {
    if (values.size() < 2) return NAN;
    const double m = Mean();
    double s = 0;
    for (double v : values) s += (v - m) * (v - m);
    return std::sqrt(s / (values.size() - 1));
  }
  double Median() const { return internal::HighMedian(values); }
};

std::vector<Case> StudyCases(const std::string& only_vehicle,
                             const std::string& only_road) {
  std::vector<Case> cases;
  for (const char* vehicle : {"reference_sedan", "midsize_suv"}) {
    for (const char* road : {"white", "iso8608:C"}) {
      if (!only_vehicle.empty() && only_vehicle != vehicle) continue;
      if (!only_road.empty() && only_road != road) continue;
      cases.push_back({vehicle, road, {}});
      for (Corner c : kAllCorners) {
        for (double loss : {0.25, 0.5, 0.8}) {
          cases.push_back({vehicle, road, {{c, Part::kDamper, loss}}});
        }
      }
      for (Corner c : kAllCorners)
        cases.push_back({vehicle, road, {{c, Part::kSpring, 0.2}}});
    }
  }
  return cases;
}

std::vector<Outcome> RunAll(const std::vector<Case>& cases, int seeds) {
  std::vector<Outcome> outcomes(cases.size() * seeds);
  internal::ParallelFor(static_cast<int>(outcomes.size()), [&](int k) {
    outcomes[k] = RunOnce(cases[k / seeds], 1 + k % seeds);
  });
  return outcomes;
}

// Per vehicle and road: each corner's k and c errors pooled over the cases.
void PrintErrorTable(const std::vector<Case>& cases, const std::vector<Outcome>& outcomes,
                     int seeds) {
  std::printf("#### Per-corner errors over all cases (%d seeds each)\n\n", seeds);
  std::printf(
      "| vehicle / road | corner | fits | k mean abs error %% | k std %% | median "
      "sigma_k "
      "%% "
      "| c mean abs error %% | c std %% | median sigma_c %% "
      "|\n|---|---|---|---|---|---|---|---|---|\n");
  for (size_t first = 0; first < cases.size();) {
    size_t last = first;
    while (last < cases.size() && cases[last].vehicle == cases[first].vehicle &&
           cases[last].road == cases[first].road) {
      ++last;
    }
    for (Corner corner : kAllCorners) {
      const int i = Index(corner);
      Moments k, c, ks, cs;
      int fits = 0, runs = 0;
      for (size_t n = first * seeds; n < last * seeds; ++n) {
        ++runs;
        if (!outcomes[n].fitted) continue;
        ++fits;
        k.values.push_back(outcomes[n].k_error[i]);
        c.values.push_back(outcomes[n].c_error[i]);
        ks.values.push_back(outcomes[n].k_sigma[i]);
        cs.values.push_back(outcomes[n].c_sigma[i]);
      }
      std::printf("| %s / %s | %s | %d/%d | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n",
                  cases[first].vehicle.c_str(), cases[first].road.c_str(),
                  CornerName(corner), fits, runs, 100 * k.MeanAbs(), 100 * k.Std(),
                  100 * ks.Median(), 100 * c.MeanAbs(), 100 * c.Std(), 100 * cs.Median());
    }
    first = last;
  }
  std::printf(
      "\n(sigma columns: the median over runs of the reported sigma, relative to the "
      "true value; std columns: over all runs of the vehicle and road, so they include "
      "the differences of bias between cases)\n\n");
}

void PrintDetectionTable(const std::vector<Case>& cases,
                         const std::vector<Outcome>& outcomes, int seeds) {
  std::printf("#### Detection (%d seeds per case)\n\n", seeds);
  std::printf(
      "| vehicle / road | fault | fits | right part flagged | false flags (runs with "
      "another part flagged) | correct (right flag, no other) "
      "|\n|---|---|---|---|---|---|\n");
  for (size_t ci = 0; ci < cases.size(); ++ci) {
    const Case& c = cases[ci];
    int fits = 0, right = 0, false_flags = 0, correct = 0;
    for (int s = 0; s < seeds; ++s) {
      const Outcome& o = outcomes[ci * seeds + s];
      if (!o.fitted) continue;
      ++fits;
      bool hit = false, other = false;
      for (Corner corner : kAllCorners) {
        const int i = Index(corner);
        for (Part part : {Part::kDamper, Part::kSpring}) {
          const bool flagged = part == Part::kDamper ? o.c_flag[i] : o.k_flag[i];
          const bool faulty = !c.faults.empty() && c.faults[0].corner == corner &&
                              c.faults[0].part == part;
          if (flagged && faulty) hit = true;
          if (flagged && !faulty) other = true;
        }
      }
      right += hit;
      false_flags += other;
      correct += (c.faults.empty() || hit) && !other;
    }
    std::printf("| %s / %s | %s | %d/%d | %s | %d/%d | %d/%d |\n", c.vehicle.c_str(),
                c.road.c_str(), c.FaultText().c_str(), fits, seeds,
                c.faults.empty() ? "" : fmt::format("{}/{}", right, seeds).c_str(),
                false_flags, seeds, correct, seeds);
  }
  std::printf("\n");
}

void PrintShapeScatter(const std::vector<Case>& cases,
                       const std::vector<Outcome>& outcomes, int seeds) {
  std::printf(
      "#### Scatter of identified body-mode shapes (per component of the unit-norm "
      "shape, outside the true shape) and the identification's jackknife sigma of them "
      "(eq. 6.11 of docs/identification.md)\n\n| vehicle / road | bounce | pitch | roll "
      "| bounce sigma | pitch sigma | roll sigma |\n|---|---|---|---|---|---|---|\n");
  for (size_t first = 0; first < cases.size();) {
    size_t last = first;
    while (last < cases.size() && cases[last].vehicle == cases[first].vehicle &&
           cases[last].road == cases[first].road) {
      ++last;
    }
    std::array<Moments, 3> m, sigma;
    for (size_t n = first * seeds; n < last * seeds; ++n) {
      for (int b = 0; b < 3; ++b) {
        if (std::isfinite(outcomes[n].shape_scatter[b])) {
          m[b].values.push_back(outcomes[n].shape_scatter[b]);
        }
        if (std::isfinite(outcomes[n].shape_sigma[b])) {
          sigma[b].values.push_back(outcomes[n].shape_sigma[b]);
        }
      }
    }
    std::printf("| %s / %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f |\n",
                cases[first].vehicle.c_str(), cases[first].road.c_str(), m[0].Median(),
                m[1].Median(), m[2].Median(), sigma[0].Median(), sigma[1].Median(),
                sigma[2].Median());
    first = last;
  }
  std::printf("\n(medians over runs)\n\n");
}

void PrintLengthStudy(int seeds) {
  std::vector<Case> cases;
  for (double duration : {60.0, 120.0, 300.0, 600.0, 1200.0}) {
    cases.push_back(
        {"reference_sedan", "white", {{Corner::kFL, Part::kDamper, 0.5}}, duration});
  }
  const std::vector<Outcome> outcomes = RunAll(cases, seeds);
  std::printf(
      "#### Record length (reference sedan, white road, FL damper -50 %%, %d seeds)\n\n",
      seeds);
  std::printf(
      "| duration [s] | fits | FL c mean abs error %% | FL c std %% | median sigma_c %% "
      "| FL k mean abs error %% | FL k std %% | FL damper flagged |\n"
      "|---|---|---|---|---|---|---|---|\n");
  for (size_t ci = 0; ci < cases.size(); ++ci) {
    Moments c, cs, k;
    int fits = 0, flagged = 0;
    for (int s = 0; s < seeds; ++s) {
      const Outcome& o = outcomes[ci * seeds + s];
      if (!o.fitted) continue;
      ++fits;
      c.values.push_back(o.c_error[0]);
      cs.values.push_back(o.c_sigma[0]);
      k.values.push_back(o.k_error[0]);
      flagged += o.c_flag[0];
    }
    std::printf("| %.0f | %d/%d | %.1f | %.1f | %.1f | %.1f | %.1f | %d/%d |\n",
                cases[ci].duration_s, fits, seeds, 100 * c.MeanAbs(), 100 * c.Std(),
                100 * cs.Median(), 100 * k.MeanAbs(), 100 * k.Std(), flagged, seeds);
  }
  std::printf("\n");
}

// Healthy vehicles on independent records (seeds 1..N of one case): the empirical std of
// each estimate against its reported sigma and the Cramér-Rao bound of
// docs/spectral_fit.md §1 (at speed the bound counts two road inputs, the fit four).
void PrintBoundStudy(int seeds) {
  std::vector<Case> cases;
  for (const char* vehicle : {"reference_sedan", "midsize_suv"}) {
    for (const char* road : {"white", "iso8608:C"}) cases.push_back({vehicle, road, {}});
  }
  const std::vector<Outcome> outcomes = RunAll(cases, seeds);
  std::printf("#### Scatter against the bound (healthy, %d independent records each)\n\n",
              seeds);
  std::printf(
      "| vehicle / road | part | fits | covariance scale (median, max) | FL | FR | RL | "
      "RR "
      "|\n|---|---|---|---|---|---|---|---|\n");
  for (size_t ci = 0; ci < cases.size(); ++ci) {
    const Vehicle v = ReadVehicle(cases[ci].vehicle);
    InformationBoundOptions bound_options;
    const InformationBound bound = ComputeInformationBound(
        v, CornerLayout(v),
        ParseRoad(cases[ci].road, cases[ci].road == "white" ? 0.0 : 15.0), bound_options);
    Moments scale;
    for (int s = 0; s < seeds; ++s) {
      const Outcome& o = outcomes[ci * seeds + s];
      if (o.fitted) scale.values.push_back(o.covariance_scale);
    }
    const std::string scales =
        scale.values.empty()
            ? "-"
            : fmt::format("{:.2f}, {:.2f}", scale.Median(),
                          *std::max_element(scale.values.begin(), scale.values.end()));
    for (Part part : {Part::kSpring, Part::kDamper}) {
      std::string row;
      int fits = 0;
      for (int c = 0; c < kNumCorners; ++c) {
        Moments error, sigma;
        fits = 0;
        for (int s = 0; s < seeds; ++s) {
          const Outcome& o = outcomes[ci * seeds + s];
          if (!o.fitted) continue;
          ++fits;
          error.values.push_back(part == Part::kSpring ? o.k_error[c] : o.c_error[c]);
          sigma.values.push_back(part == Part::kSpring ? o.k_sigma[c] : o.c_sigma[c]);
        }
        const double b =
            part == Part::kSpring ? bound.spring_std[c] : bound.damper_std[c];
        row += fmt::format(" {:.2f} / {:.2f} / {:.2f} ({:.2f}, {:.2f}) |",
                           100 * error.Std(), 100 * sigma.Median(), 100 * b,
                           sigma.Median() / error.Std(), error.Std() / b);
      }
      std::printf("| %s / %s | %s | %d/%d | %s |%s\n", cases[ci].vehicle.c_str(),
                  cases[ci].road.c_str(), PartName(part), fits, seeds, scales.c_str(),
                  row.c_str());
    }
  }
  std::printf(
      "\n(%%: std / sigma / bound, in brackets sigma over std and std over the bound)\n");
}

}  // namespace

// Applies a key=value setting; false for an unknown one.
bool ApplySetting(const std::string& text) {
  const std::string key = text.substr(0, text.find('='));
  const std::string value = text.substr(text.find('=') + 1);
  if (key == "method") return ParseSsiMethod(value, &settings.identification.ssi.method);
  if (key == "shape_std") {
    settings.calibration.shape_std = std::atof(value.c_str());
    return settings.calibration.shape_std > 0;
  }
  if (key == "delay") {  // "road" or "0" (default): skip the road's input delay or not
    settings.skip_delay = value == "road";
    return value == "road" || value == "0";
  }
  if (key == "shape_std_scale") {  // use the identified shape sigmas times this
    settings.calibration.identified_shape_std = true;
    settings.calibration.shape_std_scale = std::atof(value.c_str());
    return settings.calibration.shape_std_scale > 0;
  }
  if (key == "max_order") {  // the SSI's largest model order (0 = its default)
    settings.identification.ssi.max_order = std::atoi(value.c_str());
    return settings.identification.ssi.max_order >= 0;
  }
  if (key == "spectral") {  // 0: the modal fit alone
    settings.spectral = value == "1";
    return value == "1" || value == "0";
  }
  if (key == "rear_inputs") {  // 0: at speed the rear wheels follow the front ones only
    settings.spectral_options.rear_inputs = value == "1";
    return value == "1" || value == "0";
  }
  if (key == "aliasing") {  // 0: as for a record low-pass filtered before sampling
    settings.spectral_options.aliasing = value == "1";
    return value == "1" || value == "0";
  }
  if (key == "masses") {  // which masses the spectral fit frees (default: at speed)
    MassFit& masses = settings.spectral_options.masses;
    masses = value == "known"  ? MassFit::kKnown
             : value == "free" ? MassFit::kFree
                               : MassFit::kFreeAtSpeed;
    return value == "known" || value == "free" || value == "at_speed";
  }
  if (key == "segment") {  // the Welch segment, s
    settings.spectral_options.segment_s = std::atof(value.c_str());
    return settings.spectral_options.segment_s > 0;
  }
  if (key == "covariance") {  // sandwich (default) or information
    settings.spectral_options.covariance = value == "information"
                                               ? SpectralCovariance::kInformation
                                               : SpectralCovariance::kSandwich;
    return value == "information" || value == "sandwich";
  }
  if (key == "hops") {
    settings.calibration.use_hop_modes = value == "1";
    return true;
  }
  return false;
}

int main(int argc, char** argv) {
  std::vector<std::string> args;
  for (int k = 1; k < argc; ++k) {
    const std::string arg = argv[k];
    if (arg.find('=') == std::string::npos) {
      args.push_back(arg);
    } else if (!ApplySetting(arg)) {
      std::fprintf(stderr, "unknown setting %s\n", arg.c_str());
      return 2;
    }
  }
  const bool length = !args.empty() && args[0] == "length";
  const bool bound = !args.empty() && args[0] == "bound";
  const size_t first = length || bound ? 1 : 0;
  const int seeds =
      std::max(2, std::atoi(args.size() > first ? args[first].c_str() : "10"));
  if (length) {
    PrintLengthStudy(seeds);
    return 0;
  }
  if (bound) {
    PrintBoundStudy(seeds);
    return 0;
  }
  const std::vector<Case> cases =
      StudyCases(args.size() > 1 ? args[1] : "", args.size() > 2 ? args[2] : "");
  const std::vector<Outcome> outcomes = RunAll(cases, seeds);
  PrintErrorTable(cases, outcomes, seeds);
  PrintDetectionTable(cases, outcomes, seeds);
  PrintShapeScatter(cases, outcomes, seeds);
  int failures = 0;
  std::string reasons;
  for (const Outcome& o : outcomes) {
    failures += !o.fitted;
    if (!o.fitted && reasons.find(o.error) == std::string::npos)
      reasons += "  " + o.error + "\n";
  }
  std::printf("Fits that could not be made: %d of %zu runs\n%s", failures,
              outcomes.size(), reasons.c_str());
  if (settings.spectral) {
    std::printf(
        "Runs whose modal fit could not be made, fitted by the spectrum from the "
        "nominal values: %d\n",
        modal_fallbacks.load());
  }
  return 0;
}
