// Accuracy of `identify --vehicle` over seeds: simulated recordings of the shipped
// vehicles, healthy and with the FL damper worn, on a white road standing and an ISO 8608
// class C road at 15 m/s (with --speed 15); errors against the model's true modes.
// Prints Markdown tables.
// Usage: identification_accuracy [seeds=20]
//        identification_accuracy long   (bias check: 6000 s, 100 dB, seeds 1-3)
//        identification_accuracy delay [seeds=20]   (ISO road: input delay skipped?)
//        identification_accuracy length [seeds=20]  (the record-length table alone)
//        identification_accuracy refine [seeds=20]  (SSI against its maximum-likelihood
//                                                    refinement and the bounds)
//        identification_accuracy hops [seeds=10]    (the wheel hops: SSI's, and refined
//                                                    in their own band)
//        identification_accuracy sigma [seeds=20] [direct|projected|two-tracks]
//                                      [record length, s = 600]
//                                                   (the body modes' sigma at speed
//                                                    against their errors; with
//                                                    `projected`, of the refinement by
//                                                    variable projection, with
//                                                    `two-tracks` of the delay terms
//                                                    tied to two road tracks)
//        identification_accuracy expected   (the refinement's limit: fitted to the
//                                            expected spectrum of the simulated
//                                            process, from the true modes and from a
//                                            start off them; with `spread`, of
//                                            cars with the fleet's spread)
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "internal/statistics.h"
#include "simulation/internal/vehicle_spectrum.h"
#include "suspcal/fleet/fleet.h"
#include "suspcal/identification/identification.h"
#include "suspcal/identification/modal_refinement.h"
#include "suspcal/simulation/road.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/simulation/simulation.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

constexpr double kTwoPi = 6.283185307179586;

struct Sample {
  double f, zeta, f_true, zeta_true, sigma_f, sigma_zeta;
};

// One run, as `identify --vehicle` makes it (the nominal vehicle its model, whatever
// the faults simulated, and whatever car when `simulated` is given): the identified,
// labelled modes keyed by label, and in `from_model` whether the refinement kept its fit
// started from the model's modes (of the hop band's when `hop_band`, else the body
// band's).
std::map<std::string, Sample> RunOnce(const Vehicle& vehicle,
                                      const SimulationOptions& options,
                                      IdentificationOptions identification = {},
                                      bool* from_model = nullptr, bool hop_band = false,
                                      const Vehicle* simulated = nullptr,
                                      bool* converged = nullptr) {
  const SensorLayout layout = CornerLayout(vehicle);
  const Vehicle& car = simulated != nullptr ? *simulated : vehicle;
  const Eigen::MatrixXd y = SimulatedRecord(car, layout, options);
  const RecordingInfo info = SimulatedRecordInfo(layout, options, y, "simulated");
  identification.model = IdentificationOptions::Model{vehicle, layout};
  IdentificationResult r = IdentifyData(y, info, identification);
  const ModalRefinementSummary& refinement = hop_band ? r.hop_refinement : r.refinement;
  if (from_model != nullptr) *from_model = refinement.model_start;
  if (converged != nullptr) *converged = refinement.refined && refinement.converged;
  LabelModes(vehicle, layout, &r);
  const std::vector<Mode> truth = ComputeModes(ApplyFaults(car, options.faults), layout);
  std::map<std::string, Sample> found;
  for (size_t k = 0; k < r.modes.size(); ++k) {
    ModeLabel label;
    if (!ParseModeLabel(r.labels[k], &label)) continue;
    const Mode& t = truth[static_cast<int>(label)];
    found[r.labels[k]] = {r.modes[k].frequency_hz,  r.modes[k].damping_ratio,
                          t.frequency_hz,           t.damping_ratio,
                          r.modes[k].frequency_std, r.modes[k].damping_ratio_std};
  }
  return found;
}

// The header of the tables Stats::Print makes rows of.
void PrintHeader(const std::string& case_column, const std::string& model_column) {
  std::printf(
      "| %s | mode | found | mean abs f error %% | mean abs zeta error %% | empirical "
      "std "
      "f [Hz] | mean predicted sigma f | empirical std zeta | mean predicted sigma zeta "
      "| "
      "%s |\n|---|---|---|---|---|---|---|---|---|---|\n",
      case_column.c_str(), model_column.c_str());
}

struct Stats {
  int runs = 0;
  std::vector<Sample> samples;
  int model_starts = 0;  // of the runs
  void Print(const std::string& prefix, const std::string& label) const {
    const size_t n = samples.size();
    double df = 0, dz = 0, mean_z = 0, mean_f = 0, sig_z = 0, sig_f = 0;
    for (const Sample& s : samples) {
      df += std::abs(s.f / s.f_true - 1) / n;
      dz += std::abs(s.zeta / s.zeta_true - 1) / n;
      mean_z += s.zeta / n;
      mean_f += s.f / n;
      sig_z += (std::isfinite(s.sigma_zeta) ? s.sigma_zeta : 0) / n;
      sig_f += (std::isfinite(s.sigma_f) ? s.sigma_f : 0) / n;
    }
    double std_z = 0, std_f = 0;
    for (const Sample& s : samples) {
      std_z += (s.zeta - mean_z) * (s.zeta - mean_z) / std::max<size_t>(1, n - 1);
      std_f += (s.f - mean_f) * (s.f - mean_f) / std::max<size_t>(1, n - 1);
    }
    std_z = std::sqrt(std_z);
    std_f = std::sqrt(std_f);
    if (n == 0) {
      std::printf("| %s | %s | 0/%d | | | | | | | %d |\n", prefix.c_str(), label.c_str(),
                  runs, model_starts);
      return;
    }
    std::printf("| %s | %s | %zu/%d | %.2f | %.1f | %.4f | %.4f | %.4f | %.4f | %d |\n",
                prefix.c_str(), label.c_str(), n, runs, 100 * df, 100 * dz, std_f, sig_f,
                std_z, sig_z, model_starts);
  }
};

// Seeds 1..seeds of `options` at 30 dB: each label's samples over the runs, the model's
// starts counted in the hop band's refinement when `hop_band`.
std::map<std::string, Stats> RunSeeds(const Vehicle& vehicle, SimulationOptions options,
                                      const IdentificationOptions& identification,
                                      int seeds, const std::vector<std::string>& labels,
                                      bool hop_band = false) {
  std::map<std::string, Stats> stats;
  options.noise_snr_db = 30;
  for (int seed = 1; seed <= seeds; ++seed) {
    options.seed = seed;
    bool from_model = false;
    const auto found = RunOnce(vehicle, options, identification, &from_model, hop_band);
    for (const std::string& label : labels) {
      stats[label].model_starts += from_model ? 1 : 0;
      ++stats[label].runs;
      const auto it = found.find(label);
      if (it != found.end()) stats[label].samples.push_back(it->second);
    }
  }
  return stats;
}

}  // namespace

// Signed mean errors on long, nearly noise-free records: what remains is bias. One band
// (the default) and two bands split at 5 Hz.
int LongRecordBias() {
  const Vehicle vehicle = ReadVehicle("reference");
  std::printf(
      "| analysis | mode | found of 3 | mean signed f error %% | mean signed zeta "
      "error %% |\n|---|---|---|---|---|\n");
  for (double split : {0.0, 5.0}) {
    IdentificationOptions identification;
    identification.refine = false;  // SSI's bias, one band against two
    identification.split_hz = split;
    std::map<std::string, Stats> stats;
    for (int seed = 1; seed <= 3; ++seed) {
      SimulationOptions options;
      options.duration_s = 6000;
      options.noise_snr_db = 100;
      options.seed = seed;
      for (const auto& [label, sample] : RunOnce(vehicle, options, identification)) {
        stats[label].samples.push_back(sample);
      }
    }
    for (const auto& [label, s] : stats) {
      double df = 0, dz = 0;
      for (const Sample& x : s.samples) {
        df += (x.f / x.f_true - 1) / s.samples.size();
        dz += (x.zeta / x.zeta_true - 1) / s.samples.size();
      }
      std::printf("| %s | %s | %zu | %.2f | %.1f |\n",
                  split > 0 ? "split at 5 Hz" : "one band", label.c_str(),
                  s.samples.size(), 100 * df, 100 * dz);
    }
  }
  return 0;
}

// ISO 8608 class C at 15 m/s, healthy: the body modes with and without the rear
// wheels' input delay skipped (first lag past it, eq. 3.7), both SSI methods.
int DelayStudy(int seeds) {
  std::printf(
      "| vehicle | method | delay skipped | mode | found | mean signed f error %% | "
      "mean abs f error %% | mean signed zeta error %% | mean abs zeta error %% "
      "|\n|---|---|---|---|---|---|---|---|---|\n");
  for (const char* name : {"reference", "midsize_suv"}) {
    const Vehicle vehicle = ReadVehicle(name);
    for (SsiMethod method : {SsiMethod::kCovariance, SsiMethod::kData}) {
      for (bool skip : {false, true}) {
        SimulationOptions options;
        options.road = ParseRoad("iso8608:C", std::nullopt);
        IdentificationOptions identification;
        identification.refine = false;  // SSI's lags are what is studied
        identification.ssi.method = method;
        if (skip)
          identification.input_delay_s = InputDelay(options.road, vehicle.wheelbase());
        std::map<std::string, Stats> stats = RunSeeds(vehicle, options, identification,
                                                      seeds, {"bounce", "pitch", "roll"});
        for (const char* label : {"bounce", "pitch", "roll"}) {
          const Stats& st = stats[label];
          double sf = 0, af = 0, sz = 0, az = 0;
          const double n = std::max<size_t>(1, st.samples.size());
          for (const Sample& x : st.samples) {
            sf += (x.f / x.f_true - 1) / n;
            af += std::abs(x.f / x.f_true - 1) / n;
            sz += (x.zeta / x.zeta_true - 1) / n;
            az += std::abs(x.zeta / x.zeta_true - 1) / n;
          }
          std::printf("| %s | %s | %s | %s | %zu/%d | %+.2f | %.2f | %+.1f | %.1f |\n",
                      name, SsiMethodName(method), skip ? "yes" : "no", label,
                      st.samples.size(), st.runs, 100 * sf, 100 * af, 100 * sz, 100 * az);
        }
      }
    }
  }
  return 0;
}

// The Cramér-Rao bound of the body modes of `vehicle` (healthy, standing, white road,
// 30 dB) for records of `duration` s: the refinement's Whittle information (eq. 6.15)
// on a record 20 times longer, started from the true modes, whose sigmas scale as
// 1/sqrt(T). Bounce, pitch, roll in that order.
std::vector<IdentifiedMode> InformationBound(const Vehicle& vehicle, double duration) {
  const SensorLayout layout = CornerLayout(vehicle);
  SimulationOptions options;
  options.noise_snr_db = 30;
  options.seed = 999;
  options.duration_s = 20 * duration;
  const Eigen::MatrixXd y = SimulatedRecord(vehicle, layout, options);
  const ModalRefinementOptions refinement;
  CrossSpectrumEstimator estimator =
      RefinementSpectrumEstimator(layout.size(), options.sample_rate_hz,
                                  IdentificationOptions().band_low_hz, refinement);
  estimator.Consume(y);
  std::vector<IdentifiedMode> modes;
  for (const Mode& m : ComputeModes(vehicle, layout)) {
    if (m.label > ModeLabel::kRoll) continue;
    IdentifiedMode start;
    start.frequency_hz = m.frequency_hz;
    start.damping_ratio = m.damping_ratio;
    start.shape = m.shape;
    modes.push_back(start);
  }
  const std::vector<IdentifiedMode> truth = modes;
  const ModalRefinementSummary summary =
      RefineModes(estimator.Result(), refinement, &modes);
  if (!summary.refined || summary.modes != 3) {
    std::fprintf(stderr, "bound: %s, %d modes (%d dropped, %d added)\n",
                 summary.message.c_str(), summary.modes, summary.dropped, summary.added);
  }
  // The refined modes nearest the true ones, in their order.
  std::vector<IdentifiedMode> bound;
  for (const IdentifiedMode& t : truth) {
    IdentifiedMode m =
        *std::min_element(modes.begin(), modes.end(),
                          [&](const IdentifiedMode& a, const IdentifiedMode& b) {
                            return std::abs(a.frequency_hz - t.frequency_hz) <
                                   std::abs(b.frequency_hz - t.frequency_hz);
                          });
    m.frequency_std *= std::sqrt(20.0);
    m.damping_ratio_std *= std::sqrt(20.0);
    bound.push_back(m);
  }
  return bound;
}

// The body modes of healthy vehicles standing on a white road: SSI-cov (the default)
// against its maximum-likelihood refinement as `identify --vehicle` runs it
// (docs/identification.md §6b). Beside them
// the single-mode Cramér-Rao figure (docs/results/identification.md §7) and the
// refinement's mean predicted sigma, Whittle's information of the multi-mode model: the
// bound for a model-free estimate of these modes from these four channels.
int RefinementStudy(int seeds) {
  std::printf(
      "| vehicle | mode | estimate | found | mean abs f error %% | mean abs zeta error "
      "%% | "
      "std f / f %% | mean sigma f / f %% | single-mode bound f %% | std zeta / zeta %% "
      "| "
      "mean sigma zeta / zeta %% | single-mode bound zeta %% |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const char* name : {"reference", "midsize_suv"}) {
    const Vehicle vehicle = ReadVehicle(name);
    const SensorLayout layout = CornerLayout(vehicle);
    const std::vector<Mode> truth = ComputeModes(vehicle, layout);
    std::map<std::string, Stats> ssi, ml;
    for (int seed = 1; seed <= seeds; ++seed) {
      SimulationOptions options;
      options.noise_snr_db = 30;
      options.seed = seed;
      const Eigen::MatrixXd y = SimulatedRecord(vehicle, layout, options);
      const RecordingInfo info = SimulatedRecordInfo(layout, options, y);
      IdentificationOptions ssi_only;
      ssi_only.refine = false;
      IdentificationResult r = IdentifyData(y, info, ssi_only);
      // As `identify --vehicle`: the refinement from SSI's modes and the model's.
      IdentificationOptions with_model;
      with_model.model = IdentificationOptions::Model{vehicle, layout};
      IdentificationResult refined = IdentifyData(y, info, with_model);
      if (!refined.refinement.refined) refined.modes.clear();
      for (auto [result, stats] : {std::pair{&r, &ssi}, std::pair{&refined, &ml}}) {
        LabelModes(vehicle, layout, result);
        for (const char* label : {"bounce", "pitch", "roll"}) {
          Stats& st = (*stats)[label];
          ++st.runs;
          for (size_t k = 0; k < result->modes.size(); ++k) {
            if (result->labels[k] != label) continue;
            ModeLabel l;
            ParseModeLabel(label, &l);
            const Mode& t = truth[static_cast<int>(l)];
            const IdentifiedMode& m = result->modes[k];
            st.samples.push_back({m.frequency_hz, m.damping_ratio, t.frequency_hz,
                                  t.damping_ratio, m.frequency_std, m.damping_ratio_std});
          }
        }
      }
    }
    const std::vector<IdentifiedMode> bound = InformationBound(vehicle, 600);
    for (const char* label : {"bounce", "pitch", "roll"}) {
      ModeLabel l;
      ParseModeLabel(label, &l);
      const double f = truth[static_cast<int>(l)].frequency_hz;
      const double z = truth[static_cast<int>(l)].damping_ratio;
      const double bound_f = std::sqrt(z / (kTwoPi * f * 600));
      const double bound_z = std::sqrt((1 + z * z) / (kTwoPi * f * z * 600));
      for (auto [estimate, stats] : {std::pair{"SSI-cov", &ssi}, std::pair{"ML", &ml}}) {
        const std::vector<Sample>& x = (*stats)[label].samples;
        const double n = x.size();
        if (n < 2) continue;
        double af = 0, az = 0, mf = 0, mz = 0, sf = 0, sz = 0, vf = 0, vz = 0;
        for (const Sample& s : x) {
          af += std::abs(s.f / f - 1) / n;
          az += std::abs(s.zeta / z - 1) / n;
          mf += s.f / n;
          mz += s.zeta / n;
          sf += s.sigma_f / n;
          sz += s.sigma_zeta / n;
        }
        for (const Sample& s : x) {
          vf += (s.f - mf) * (s.f - mf) / (n - 1);
          vz += (s.zeta - mz) * (s.zeta - mz) / (n - 1);
        }
        std::printf(
            "| %s | %s | %s | %zu/%d | %.2f | %.1f | %.2f | %.2f | %.2f | %.1f | %.1f | "
            "%.1f |\n",
            name, label, estimate, x.size(), (*stats)[label].runs, 100 * af, 100 * az,
            100 * std::sqrt(vf) / f, 100 * sf / f, 100 * bound_f, 100 * std::sqrt(vz) / z,
            100 * sz / z, 100 * bound_z);
      }
      const IdentifiedMode& b = bound[static_cast<int>(l)];
      std::printf("| %s | %s | multi-mode bound | | | | | %.2f | | | %.1f | |\n", name,
                  label, 100 * b.frequency_std / f, 100 * b.damping_ratio_std / z);
    }
  }
  return 0;
}

int LengthStudy(int seeds);

// The reported sigma of the body modes at speed against their errors: both vehicles,
// healthy, ISO 8608 class C at 15 m/s, as `identify --vehicle NAME --speed 15
// --no-refine-hops` runs; the car simulated is the nominal vehicle, whose modes also
// start the refinement (eq. 6.18), or one of a fleet with the default manufacturing
// spread (SampleVehicle), which the nominal model does not start at. The error is
// against the simulated car's own modes. Besides the mean sigma, its median (robust to
// a run whose information is nearly singular) and the RMS of error / sigma, which is
// 1 when each run's sigma is right, and the mean error (its bias). `variant`
// "projected": the refinement solves its linear unknowns at every step (`identify
// --refine-projected`, eq. 6.20); "two-tracks": its delay terms are those of two road
// tracks (`identify --refine-two-tracks`, eq. 6.21); "": the default fit.
int SigmaStudy(int seeds, const std::string& variant, double duration) {
  const bool projected = variant == "projected", two_tracks = variant == "two-tracks";
  if (!variant.empty() && variant != "direct" && !projected && !two_tracks) {
    std::fprintf(stderr,
                 "sigma: unknown variant '%s' (direct, projected or two-tracks)\n",
                 variant.c_str());
    return 2;
  }
  if (!(duration >= 60)) {
    std::fprintf(stderr, "sigma: the record length must be >= 60 s\n");
    return 2;
  }
  std::printf(
      "### Sigma at speed (ISO 8608 C, 15 m/s, healthy, seeds 1-%d, %g min, 30 dB%s)\n\n"
      "| vehicle | car | mode | found | quantity | RMS error | mean error | mean sigma "
      "| median sigma | mean sigma / RMS error | RMS of error / sigma |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n",
      seeds, duration / 60,
      projected    ? "; variable projection"
      : two_tracks ? "; two tracks' inputs"
                   : "");
  const char* labels[] = {"bounce", "pitch", "roll"};
  int converged_fits = 0, fits = 0;
  for (const char* name : {"reference", "midsize_suv"}) {
    const Vehicle vehicle = ReadVehicle(name);
    for (bool spread : {false, true}) {
      SimulationOptions options;
      options.road = ParseRoad("iso8608:C", 15.0);
      options.noise_snr_db = 30;
      options.duration_s = duration;
      IdentificationOptions identification;
      identification.input_delay_s = InputDelay(options.road, vehicle.wheelbase());
      identification.refine_hops = false;
      identification.refinement.project_linear_unknowns = projected;
      identification.refinement.two_track_inputs = two_tracks;
      std::map<std::string, std::vector<Sample>> samples;
      for (int seed = 1; seed <= seeds; ++seed) {
        options.seed = seed;
        const Vehicle car =
            spread ? SampleVehicle(vehicle, ManufacturingSpread(), 1, seed) : vehicle;
        bool converged = false;
        const auto found =
            RunOnce(vehicle, options, identification, nullptr, false, &car, &converged);
        converged_fits += converged ? 1 : 0;
        ++fits;
        for (const char* label : labels) {
          const auto it = found.find(label);
          if (it != found.end()) samples[label].push_back(it->second);
        }
      }
      for (const char* label : labels) {
        for (bool damping : {false, true}) {
          std::vector<double> error, sigma;
          for (const Sample& v : samples[label]) {
            const double s = damping ? v.sigma_zeta : v.sigma_f;
            if (!std::isfinite(s) || !(s > 0)) continue;
            error.push_back(damping ? v.zeta - v.zeta_true : v.f - v.f_true);
            sigma.push_back(s);
          }
          const size_t n = error.size();
          if (n < 3) continue;
          double mse = 0, bias = 0, mean_sigma = 0, z2 = 0;
          for (size_t k = 0; k < n; ++k) {
            mse += error[k] * error[k] / n;
            bias += error[k] / n;
            mean_sigma += sigma[k] / n;
            z2 += std::pow(error[k] / sigma[k], 2) / n;
          }
          std::printf(
              "| %s | %s | %s | %zu/%d | %s | %.4f | %+.4f | %.4f | %.4f | %.2f | %.2f "
              "|\n",
              name, spread ? "fleet spread" : "nominal", label, samples[label].size(),
              seeds, damping ? "zeta" : "f [Hz]", std::sqrt(mse), bias, mean_sigma,
              internal::Median(sigma), mean_sigma / std::sqrt(mse), std::sqrt(z2));
        }
      }
    }
  }
  std::printf("\nRefinements converged: %d of %d records.\n", converged_fits, fits);
  return 0;
}

// The wheel hops standing, healthy and with the FL damper 50 % worn: as SSI gives them
// (the hop band not refined), and refined from 5 Hz (the default) and from 7 Hz.
int HopStudy(int seeds) {
  const std::vector<std::string> labels = {"hop_FL", "hop_FR", "hop_RL", "hop_RR"};
  std::printf("### The wheel hops over %d seeds per case (10 min, 100 Hz, 30 dB)\n\n",
              seeds);
  PrintHeader("vehicle / FL damper / hop band",
              "runs whose hop fit started from the model");
  for (const char* name : {"reference", "midsize_suv"}) {
    const Vehicle vehicle = ReadVehicle(name);
    for (double reduction : {0.0, 0.5}) {
      SimulationOptions options;
      if (reduction > 0) options.faults = {{Corner::kFL, Part::kDamper, reduction}};
      for (double hop_low : {0.0, 5.0, 7.0}) {
        IdentificationOptions identification;
        identification.refine_hops = hop_low > 0;
        identification.hop_refinement.band_low_hz = hop_low;
        std::map<std::string, Stats> stats =
            RunSeeds(vehicle, options, identification, seeds, labels, true);
        const std::string band =
            hop_low > 0 ? fmt::format("{:g}-20 Hz", hop_low) : "SSI's";
        const std::string prefix =
            fmt::format("{} / -{:.0f} % / {}", name, 100 * reduction, band);
        for (const std::string& label : labels) stats[label].Print(prefix, label);
      }
    }
  }
  return 0;
}

// The expected Welch spectrum, over the refined band, of `vehicle`'s simulated record
// on `road` (`duration` s at `fs` Hz, 30 dB of noise): the kernel average of the
// folded spectrum (docs/spectral_fit.md eqs. 11.3, 11.10) plus the noise density. With
// `uncut` the road's low-frequency cut-off is taken out of it.
CrossSpectrum ExpectedSpectrum(const Vehicle& vehicle, const SensorLayout& layout,
                               const RoadOptions& road, double fs, double duration,
                               const ModalRefinementOptions& options, bool uncut) {
  const int l = layout.size();
  const Eigen::VectorXd noise =
      internal::SignalVariance(vehicle, layout, road, fs / 2) * 1e-3 / fs;  // two-sided
  const internal::VehicleSpectrum signal = internal::MakeVehicleSpectrum(
      vehicle, layout, road,
      Eigen::VectorXd::Constant(internal::RoadInputs(road, {}),
                                internal::InputDensity(road)),
      Eigen::VectorXd::Zero(l), {});
  const double wc = RoadCutoff(road);
  CrossSpectrumEstimator estimator = RefinementSpectrumEstimator(l, fs, 0.5, options);
  estimator.Consume(Eigen::MatrixXd::Zero(l, static_cast<Eigen::Index>(duration * fs)));
  CrossSpectrum expected = estimator.Result();
  const int half = static_cast<int>(expected.kernel.size()) / 2;
  for (size_t k = 0; k < expected.frequencies.size(); ++k) {
    Eigen::MatrixXcd sum = noise.cast<std::complex<double>>().asDiagonal();
    for (int j = -half; j <= half; ++j) {
      const double f = expected.frequencies[k] + j * expected.bin_width() / 2;
      for (double fold : {0.0, -fs, fs}) {
        Eigen::MatrixXcd s;
        signal.model(f + fold, &s, nullptr);
        const double w = kTwoPi * (f + fold);
        sum +=
            expected.kernel[j + half] * (uncut ? (w * w + wc * wc) / (w * w) : 1.0) * s;
      }
    }
    expected.matrices[k] = sum;
  }
  return expected;
}

// The true modes (not overdamped) as refinement starts; with `offset`, their
// frequencies 5 % and damping ratios 30 % high.
std::vector<IdentifiedMode> TrueStarts(const std::vector<Mode>& truth, bool offset) {
  std::vector<IdentifiedMode> modes;
  for (const Mode& m : truth) {
    if (!(m.damping_ratio < 1)) continue;
    IdentifiedMode start;
    start.frequency_hz = m.frequency_hz * (offset ? 1.05 : 1.0);
    start.damping_ratio = std::min(0.9, m.damping_ratio * (offset ? 1.3 : 1.0));
    const double w = kTwoPi * start.frequency_hz, z = start.damping_ratio;
    start.eigenvalue = {-z * w, w * std::sqrt(1 - z * z)};
    start.shape = m.shape;
    start.frequency_std = start.damping_ratio_std = start.shape_std = std::nan("");
    modes.push_back(start);
  }
  return modes;
}

// Whether the simulator makes the expected spectrum: over the bins, the mean of
// tr(E⁻¹ Ŝ) / l and of the record's power in E's weakest direction over E's there
// (about 1 ± 0.02 each when Ŝ is a Welch estimate of E).
void CheckAgainstRecord(const Vehicle& vehicle, const SensorLayout& layout,
                        const RoadOptions& road, const CrossSpectrum& expected) {
  SimulationOptions simulation;
  simulation.road = road;
  simulation.sample_rate_hz = expected.sample_rate_hz;
  simulation.noise_snr_db = 30;
  simulation.seed = 1;
  const Eigen::MatrixXd y = SimulatedRecord(vehicle, layout, simulation);
  CrossSpectrumEstimator estimator = RefinementSpectrumEstimator(
      layout.size(), simulation.sample_rate_hz, 0.5, ModalRefinementOptions());
  estimator.Consume(y);
  const CrossSpectrum record = estimator.Result();
  double trace = 0, weakest = 0;
  const double bins = static_cast<double>(record.matrices.size());
  for (size_t k = 0; k < record.matrices.size(); ++k) {
    const Eigen::MatrixXcd& e = expected.matrices[k];
    trace += (e.llt().solve(record.matrices[k])).trace().real() / layout.size() / bins;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXcd> eig(e);
    const Eigen::VectorXcd v = eig.eigenvectors().col(0);
    weakest += (v.dot(record.matrices[k] * v)).real() / eig.eigenvalues()(0) / bins;
  }
  std::printf("| %s | %s | %.3f | %.3f |\n", vehicle.name.c_str(),
              road.speed_m_s > 0 ? "ISO C, 15 m/s" : "white, standing", trace, weakest);
}

struct LimitVariant {
  const char* fit = "";
  const char* spectrum = "";
  bool offset_start = false;  // f 5 % high, zeta 30 % high
  bool uncut = false;         // the road's cut-off taken out of the spectrum
  ModalRefinementOptions options;
};

LimitVariant MakeVariant(const char* fit, const char* spectrum, bool offset_start = false,
                         bool uncut = false) {
  LimitVariant v;
  v.fit = fit;
  v.spectrum = spectrum;
  v.offset_start = offset_start;
  v.uncut = uncut;
  return v;
}

std::vector<LimitVariant> LimitVariants(bool at_speed) {
  std::vector<LimitVariant> variants = {
      MakeVariant("direct", "as simulated"),
      MakeVariant("direct, started 5 % / 30 % off", "as simulated", true),
      MakeVariant("direct", "no road cut-off", false, true),
      MakeVariant("direct, 3 background terms", "as simulated")};
  variants.back().options.background_terms = 3;
  if (!at_speed) return variants;
  variants.push_back(
      MakeVariant("direct, started off, 1000 iterations", "as simulated", true));
  variants.back().options.max_iterations = 1000;
  variants.push_back(MakeVariant("projected, started off", "as simulated", true));
  variants.back().options.project_linear_unknowns = true;
  variants.push_back(MakeVariant("two tracks", "as simulated"));
  variants.back().options.two_track_inputs = true;
  return variants;
}

// Each true body mode's fitted error, from the refined mode nearest it in frequency.
void PrintLimitRows(const std::string& row, const std::vector<Mode>& truth,
                    const std::vector<IdentifiedMode>& modes, double band_high) {
  for (const Mode& t : truth) {
    if (t.frequency_hz > band_high) continue;
    const IdentifiedMode* nearest = &modes.front();
    for (const IdentifiedMode& m : modes) {
      if (std::abs(m.frequency_hz - t.frequency_hz) <
          std::abs(nearest->frequency_hz - t.frequency_hz))
        nearest = &m;
    }
    const double df = nearest->frequency_hz - t.frequency_hz;
    const double dz = nearest->damping_ratio - t.damping_ratio;
    std::printf("| %s | %s | %+.4f | %+.2f | %+.4f | %+.2f |\n", row.c_str(),
                ModeLabelName(t.label), df, df / nearest->frequency_std, dz,
                dz / nearest->damping_ratio_std);
  }
}

// Refines `modes` (also the fit's second start, as a model's) on `expected` and prints
// the table rows that begin with `row`: converged (iterations), then PrintLimitRows.
void FitLimit(const std::string& row, const CrossSpectrum& expected,
              const ModalRefinementOptions& options, std::vector<IdentifiedMode> modes,
              const std::vector<Mode>& truth) {
  RefinementStarts starts;
  starts.predicted = modes;
  const ModalRefinementSummary summary = RefineModes(expected, options, &modes, starts);
  if (!summary.refined) {
    std::printf("| %s | not refined: %s | | | | | |\n", row.c_str(),
                summary.message.c_str());
  } else {
    PrintLimitRows(fmt::format("{} | {} ({})", row, summary.converged ? "yes" : "no",
                               summary.iterations),
                   truth, modes, options.band_high_hz);
  }
  std::fflush(stdout);
}

// The refinement's limit as the record grows (docs/identification.md §6b, "The limit at
// speed"): the fit of the expected spectrum of the simulated process, started from the
// true modes or off them. What it leaves is the model's bias, or where the solver
// stops; the 10-minute record's sigma (the information at that length) gives its scale.
int ExpectedSpectrumStudy() {
  const double fs = 100, duration = 600;
  std::printf(
      "| vehicle | road | fit | spectrum | converged (iterations) | mode | f error, Hz | "
      "f error / sigma_f | zeta error | zeta error / sigma_zeta |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<std::function<void()>> checks;
  for (const char* name : {"reference", "midsize_suv"}) {
    const Vehicle vehicle = ReadVehicle(name);
    const SensorLayout layout = CornerLayout(vehicle);
    const std::vector<Mode> truth = ComputeModes(vehicle, layout);
    for (bool at_speed : {false, true}) {
      const RoadOptions road =
          at_speed ? ParseRoad("iso8608:C", 15.0) : ParseRoad("white", std::nullopt);
      checks.push_back([=] {
        ModalRefinementOptions options;
        options.input_delay_s = InputDelay(road, vehicle.wheelbase());
        CheckAgainstRecord(
            vehicle, layout, road,
            ExpectedSpectrum(vehicle, layout, road, fs, duration, options, false));
      });
      for (LimitVariant& v : LimitVariants(at_speed)) {
        v.options.input_delay_s = InputDelay(road, vehicle.wheelbase());
        const CrossSpectrum expected =
            ExpectedSpectrum(vehicle, layout, road, fs, duration, v.options, v.uncut);
        FitLimit(fmt::format("{} | {} | {} | {}", name,
                             at_speed ? "ISO C, 15 m/s" : "white, standing", v.fit,
                             v.spectrum),
                 expected, v.options, TrueStarts(truth, v.offset_start), truth);
      }
    }
  }
  std::printf(
      "\n| vehicle | road | seed 1's record: mean tr(E⁻¹ Ŝ) / l "
      "| its power in E's weakest direction / E's |\n|---|---|---|---|\n");
  for (const auto& check : checks) check();
  return 0;
}

// The same limit for cars drawn with the fleet's manufacturing spread (seeds 1-3 of the
// sigma study), at speed, started from the nominal model's modes as `identify
// --vehicle` starts them (eq. 6.18).
int SpreadLimitStudy() {
  const double fs = 100, duration = 600;
  std::printf(
      "| vehicle | car | fit | converged (iterations) | mode | f error, Hz | f error / "
      "sigma_f | zeta error | zeta error / sigma_zeta |\n"
      "|---|---|---|---|---|---|---|---|---|\n");
  const RoadOptions road = ParseRoad("iso8608:C", 15.0);
  for (const char* name : {"midsize_suv", "reference"}) {
    const Vehicle nominal = ReadVehicle(name);
    const SensorLayout layout = CornerLayout(nominal);
    for (int seed = 1; seed <= 3; ++seed) {
      const Vehicle car = SampleVehicle(nominal, ManufacturingSpread(), 1, seed);
      for (bool projected : {false, true}) {
        ModalRefinementOptions options;
        options.input_delay_s = InputDelay(road, nominal.wheelbase());
        options.project_linear_unknowns = projected;
        const CrossSpectrum expected =
            ExpectedSpectrum(car, layout, road, fs, duration, options, false);
        FitLimit(fmt::format("{} | spread, seed {} | {}", name, seed,
                             projected ? "projected" : "direct"),
                 expected, options, TrueStarts(ComputeModes(nominal, layout), false),
                 ComputeModes(car, layout));
      }
    }
  }
  return 0;
}

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "expected") {
    if (argc == 2) return ExpectedSpectrumStudy();
    if (std::string(argv[2]) == "spread") return SpreadLimitStudy();
    std::fprintf(stderr, "expected: unknown variant '%s' (spread)\n", argv[2]);
    return 2;
  }
  if (argc > 1 && std::string(argv[1]) == "length")
    return LengthStudy(argc > 2 ? std::atoi(argv[2]) : 20);
  if (argc > 1 && std::string(argv[1]) == "refine")
    return RefinementStudy(argc > 2 ? std::atoi(argv[2]) : 20);
  if (argc > 1 && std::string(argv[1]) == "long") return LongRecordBias();
  if (argc > 1 && std::string(argv[1]) == "sigma")
    return SigmaStudy(argc > 2 ? std::atoi(argv[2]) : 20, argc > 3 ? argv[3] : "",
                      argc > 4 ? std::atof(argv[4]) : 600);
  if (argc > 1 && std::string(argv[1]) == "hops")
    return HopStudy(argc > 2 ? std::atoi(argv[2]) : 10);
  if (argc > 1 && std::string(argv[1]) == "delay")
    return DelayStudy(argc > 2 ? std::atoi(argv[2]) : 20);
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 20;
  const char* labels[] = {"bounce", "pitch",  "roll",  "hop_FL",
                          "hop_FR", "hop_RL", "hop_RR"};
  std::printf("### Accuracy over %d seeds per case (10 min, 100 Hz, 30 dB)\n\n", seeds);
  PrintHeader("vehicle / road / FL damper", "runs refined from the model");
  for (const char* name : {"reference", "midsize_suv"}) {
    const Vehicle vehicle = ReadVehicle(name);
    for (const char* road : {"white", "iso8608:C"}) {
      for (double reduction : {0.0, 0.25, 0.5, 0.8}) {
        SimulationOptions options;
        options.road = ParseRoad(road, std::nullopt);
        if (reduction > 0) options.faults = {{Corner::kFL, Part::kDamper, reduction}};
        // At speed as `identify --speed 15` runs: the delay known (eqs. 3.7, 6.19).
        IdentificationOptions identification;
        identification.input_delay_s = InputDelay(options.road, vehicle.wheelbase());
        std::map<std::string, Stats> stats =
            RunSeeds(vehicle, options, identification, seeds,
                     {std::begin(labels), std::end(labels)});
        const std::string prefix =
            fmt::format("{} / {} / -{:.0f} %", name, road, 100 * reduction);
        for (const char* label : labels) stats[label].Print(prefix, label);
      }
    }
  }
  return LengthStudy(seeds);
}

// Record length: reference sedan, healthy, white road; Cramer-Rao CoV(zeta) of the
// bounce mode (docs/results/identification.md §7) beside the empirical spread.
int LengthStudy(int seeds) {
  std::printf("\n### Record length (reference sedan, healthy, white road, %d seeds)\n\n",
              seeds);
  std::printf(
      "| duration [s] | bounce found | bounce mean abs zeta error %% | bounce std "
      "zeta / zeta %% | single-mode bound CoV(zeta) %% | roll found | roll mean abs zeta "
      "error %% |\n|---|---|---|---|---|---|---|\n");
  const Vehicle reference = ReadVehicle("reference");
  const Mode bounce = ComputeModes(reference, CornerLayout(reference))[0];
  for (double duration : {60.0, 120.0, 300.0, 600.0, 1200.0}) {
    Stats b, r;
    for (int seed = 1; seed <= seeds; ++seed) {
      SimulationOptions options;
      options.noise_snr_db = 30;
      options.seed = 1000 + seed;
      options.duration_s = duration;
      const auto found = RunOnce(reference, options);
      ++b.runs;
      ++r.runs;
      if (found.count("bounce")) b.samples.push_back(found.at("bounce"));
      if (found.count("roll")) r.samples.push_back(found.at("roll"));
    }
    auto mean_abs = [](const Stats& s) {
      double e = 0;
      for (const Sample& x : s.samples) e += std::abs(x.zeta / x.zeta_true - 1);
      return s.samples.empty() ? NAN : 100 * e / s.samples.size();
    };
    double mean = 0, var = 0;
    for (const Sample& x : b.samples) mean += x.zeta / b.samples.size();
    for (const Sample& x : b.samples)
      var += (x.zeta - mean) * (x.zeta - mean) / (b.samples.size() - 1);
    const double z = bounce.damping_ratio, f = bounce.frequency_hz;
    const double cramer_rao = std::sqrt((1 + z * z) / (kTwoPi * f * z * duration));
    std::printf("| %.0f | %zu/%d | %.1f | %.1f | %.1f | %zu/%d | %.1f |\n", duration,
                b.samples.size(), b.runs, mean_abs(b), 100 * std::sqrt(var) / z,
                100 * cramer_rao, r.samples.size(), r.runs, mean_abs(r));
  }
  return 0;
}
