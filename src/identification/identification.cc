#include "suspcal/identification/identification.h"

#include <fmt/format.h>

#include <Eigen/QR>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <optional>

#include "internal/atomic_file.h"
#include "internal/json_io.h"
#include "suspcal/error.h"
#include "suspcal/recording/correlation.h"
#include "suspcal/recording/preprocessing.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/mode_pairing.h"

namespace suspcal {
namespace {

constexpr int kMinBlockRows = 12;
constexpr int kSamplesPerBlockRow = 40;  // a band needs at least 40 i samples
constexpr int kBlockSamplesPerRow = 20;  // an uncertainty block at least 20 i
constexpr int kMinUncertaintyBlocks = 10;
constexpr int kFilterOrder = 8;
// The share of the sampling rate up to which a hop band with wheel accelerometers may
// reach: a logger's anti-alias filter starts near 0.4 fs.
constexpr double kWheelHopBandNyquistShare = 0.3;

struct BandPlan {
  double low = 0, high = 0;
  int factor = 1;
  double cutoff = 0;  // Hz, 0 = no filter
  double rate = 0;    // Hz after decimation
  std::int64_t samples = 0;
  int block_rows = 0;
  int first_lag = 1;
  int blocks = 1;

  int MaxLag() const { return 2 * block_rows + first_lag - 2; }
};

// The first lag past an input delay (eq. 3.7): a delay of d samples adds to lags up to
// ceil(d); lag floor(d) + 2 is clear of it.
int FirstLag(double delay_s, double rate) {
  return delay_s > 0 ? static_cast<int>(std::floor(delay_s * rate)) + 2 : 1;
}

std::vector<BandPlan> PlanBands(const IdentificationOptions& options,
                                const RecordingInfo& info) {
  std::vector<std::pair<double, double>> limits = {
      {options.band_low_hz, options.band_high_hz}};
  if (options.split_hz > 0) {
    limits = {{options.band_low_hz, options.split_hz},
              {options.split_hz, options.band_high_hz}};
  }
  const double fs = info.sample_rate_hz;
  std::vector<BandPlan> plans;
  for (const auto& [low, high] : limits) {
    BandPlan p;
    p.low = low;
    p.high = high;
    if (high >= 0.5 * fs) {
      ThrowBadInput(
          fmt::format("{}: band {:g}-{:g} Hz reaches the Nyquist frequency {:g} Hz "
                      "of the recording ({:g} Hz sampling)",
                      info.path, low, high, 0.5 * fs, fs));
    }
    p.factor = options.decimation > 0 ? options.decimation : DecimationFactor(fs, high);
    p.rate = fs / p.factor;
    if (high >= 0.45 * p.rate) {
      ThrowBadInput(
          fmt::format("decimation by {} leaves {:g} Hz, too low for a band up to "
                      "{:g} Hz",
                      p.factor, p.rate, high));
    }
    p.cutoff = p.factor > 1 ? AntiAliasCutoff(fs, high, p.factor) : 0.0;
    p.samples = (info.samples - 1) / p.factor + 1;
    p.block_rows =
        options.block_rows > 0
            ? options.block_rows
            : std::max(kMinBlockRows, static_cast<int>(std::ceil(p.rate / (2 * low))));
    p.first_lag = FirstLag(options.input_delay_s, p.rate);
    const std::int64_t needed =
        static_cast<std::int64_t>(kSamplesPerBlockRow) * p.block_rows + p.first_lag;
    if (p.samples < needed) {
      ThrowBadInput(
          fmt::format("{}: too short for the analysis: {} samples ({:.1f} s) at "
                      "{:g} Hz for {} block rows in the {:g}-{:g} Hz band need at "
                      "least {} ({:.1f} s)",
                      info.path, p.samples, p.samples / p.rate, p.rate, p.block_rows, low,
                      high, needed, needed / p.rate));
    }
    const std::int64_t fit =
        p.samples / std::max<std::int64_t>(
                        static_cast<std::int64_t>(kBlockSamplesPerRow) * p.block_rows,
                        2 * (p.MaxLag() + 1));
    p.blocks = static_cast<int>(std::min<std::int64_t>(options.uncertainty_blocks, fit));
    if (p.blocks < kMinUncertaintyBlocks) p.blocks = 1;
    plans.push_back(p);
  }
  return plans;
}

// Feeds one band: filter, decimate, accumulate.
struct BandPipeline {
  BandPipeline(const BandPlan& plan, int channels, double fs)
      : decimator(channels, fs, plan.cutoff, kFilterOrder, plan.factor),
        correlations(channels, plan.MaxLag(), plan.samples, plan.blocks) {}

  void Add(const Eigen::Ref<const Eigen::MatrixXd>& chunk) {
    decimator.Process(chunk, &decimated);
    correlations.Add(decimated);
  }

  Decimator decimator;
  CorrelationAccumulator correlations;
  Eigen::MatrixXd decimated;
};

// SSI's weights of a band's channels: 1 / RMS when their RMS differ by more than
// kLevelRatio (a wheel's accelerometer beside the body's, a gyro beside an
// accelerometer), so that the loudest do not fill the decomposition alone; else 1, the
// channels as they are (docs/identification.md §3).
constexpr double kLevelRatio = 4;

Eigen::VectorXd ChannelWeights(const Correlations& correlations) {
  const Eigen::VectorXd rms = correlations.Lag(0).diagonal().cwiseMax(0).cwiseSqrt();
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(rms.size());
  if (!(rms.minCoeff() > 0) || rms.maxCoeff() <= kLevelRatio * rms.minCoeff()) return ones;
  return rms.cwiseInverse();
}

// The shapes of modes identified on channels weighted by `weight`, at the channels
// again (largest entry 1 + 0i).
void Unweight(const Eigen::VectorXd& weight, std::vector<IdentifiedMode>* modes) {
  for (IdentifiedMode& mode : *modes) {
    Eigen::VectorXcd shape = mode.shape.cwiseQuotient(weight.cast<std::complex<double>>());
    Eigen::Index largest = 0;
    shape.cwiseAbs().maxCoeff(&largest);
    mode.shape = shape / shape(largest);
  }
}

void CheckOptions(const IdentificationOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("identification options: " + error);
}

// The model's modes at the recording's channels as refinement starts (not overdamped).
std::vector<IdentifiedMode> PredictedModes(const IdentificationOptions::Model& model,
                                           const RecordingInfo& info) {
  std::vector<IdentifiedMode> predicted;
  for (const Mode& m :
       ComputeModes(model.vehicle, LayoutInChannelOrder(model.layout, info))) {
    if (!(m.damping_ratio < 1)) continue;
    IdentifiedMode start;
    start.frequency_hz = m.frequency_hz;
    start.damping_ratio = m.damping_ratio;
    start.eigenvalue = m.eigenvalue;
    start.shape = m.shape;
    predicted.push_back(start);
  }
  return predicted;
}

double RefinedBandLow(const ModalRefinementOptions& refinement,
                      const IdentificationOptions& options) {
  return refinement.band_low_hz > 0 ? refinement.band_low_hz : options.band_low_hz;
}

// Whether the record has a channel of `quantity`.
bool HasChannel(const RecordingInfo& info, Quantity quantity) {
  return std::any_of(info.specs.begin(), info.specs.end(),
                     [&](const ChannelSpec& spec) { return spec.quantity == quantity; });
}

// The channels of `info` that are wheel accelerometers (`wheels`) or not.
std::vector<int> ChannelsOfKind(const RecordingInfo& info, bool wheels) {
  std::vector<int> out;
  for (size_t c = 0; c < info.specs.size(); ++c) {
    if ((info.specs[c].quantity == Quantity::kWheelAcceleration) == wheels)
      out.push_back(static_cast<int>(c));
  }
  return out;
}

// The channels a band's likelihood fits (IdentificationOptions::fit_by_sensor_kind):
// empty (all) unless the record has both wheel and other channels.
std::vector<int> FittedChannels(const IdentificationOptions& options,
                                const RecordingInfo& info, bool hop_band) {
  const ModalRefinementOptions& band = hop_band ? options.hop_refinement : options.refinement;
  if (!options.fit_by_sensor_kind || band.two_track_inputs ||
      !HasChannel(info, Quantity::kWheelAcceleration) ||
      ChannelsOfKind(info, false).empty()) {
    return {};
  }
  return ChannelsOfKind(info, hop_band);
}

// The hop band's refinement, clipped to the analysis band above the refined body band
// (with wheel accelerometers, up to their end); none when not asked or when nothing is
// left of it.
std::optional<ModalRefinementOptions> HopBand(const IdentificationOptions& options,
                                              const RecordingInfo& info) {
  if (!options.refine || !options.refine_hops) return std::nullopt;
  ModalRefinementOptions hops = options.hop_refinement;
  hops.band_low_hz = std::max(hops.band_low_hz, options.refinement.band_high_hz);
  hops.band_high_hz =
      HasChannel(info, Quantity::kWheelAcceleration)
          ? std::min(options.wheel_hop_band_high_hz, kWheelHopBandNyquistShare * info.sample_rate_hz)
          : std::min(hops.band_high_hz, options.band_high_hz);
  hops.input_delay_s = options.input_delay_s;
  hops.channels = FittedChannels(options, info, true);
  if (!(hops.band_high_hz > hops.band_low_hz)) return std::nullopt;
  return hops;
}

IdentificationResult Identify(
    const RecordingInfo& info, const IdentificationOptions& options,
    const std::function<void(
        const std::function<void(const Eigen::Ref<const Eigen::MatrixXd>&)>&)>& stream) {
  const std::vector<BandPlan> plans = PlanBands(options, info);
  const int channels = static_cast<int>(info.channels.size());
  std::vector<BandPipeline> pipelines;
  pipelines.reserve(plans.size());
  for (const BandPlan& plan : plans)
    pipelines.emplace_back(plan, channels, info.sample_rate_hz);
  std::optional<CrossSpectrumEstimator> spectrum, hop_spectrum;
  if (options.refine) {
    spectrum.emplace(RefinementSpectrumEstimator(
        channels, info.sample_rate_hz, RefinedBandLow(options.refinement, options),
        options.refinement));
  }
  const std::optional<ModalRefinementOptions> hops = HopBand(options, info);
  if (hops) {
    hop_spectrum.emplace(RefinementSpectrumEstimator(channels, info.sample_rate_hz,
                                                     hops->band_low_hz, *hops));
  }
  for (auto* estimator : {&spectrum, &hop_spectrum}) {
    if (*estimator) (*estimator)->Exclude(info.excluded());
  }
  stream([&](const Eigen::Ref<const Eigen::MatrixXd>& chunk) {
    for (BandPipeline& p : pipelines) p.Add(chunk);
    if (spectrum) spectrum->Consume(chunk);
    if (hop_spectrum) hop_spectrum->Consume(chunk);
  });
  IdentificationResult result;
  result.recording = info;
  result.input_delay_s = options.input_delay_s;
  for (size_t b = 0; b < plans.size(); ++b) {
    SsiOptions ssi = options.ssi;
    ssi.block_rows = plans[b].block_rows;
    ssi.first_lag = plans[b].first_lag;
    ssi.band_low_hz = plans[b].low;
    ssi.band_high_hz = plans[b].high;
    ssi.uncertainty = ssi.uncertainty && plans[b].blocks >= kMinUncertaintyBlocks;
    // Only the refinement uses the relaxed selection's modes.
    if (!options.refine) ssi.candidate_min_mpc = ssi.min_mpc;
    if (ssi.max_order > 0)
      ssi.max_order = std::min(ssi.max_order, (plans[b].block_rows - 1) * channels);
    BandResult band;
    band.low_hz = plans[b].low;
    band.high_hz = plans[b].high;
    band.decimation = plans[b].factor;
    const Correlations correlations = pipelines[b].correlations.Finish(plans[b].rate);
    const Eigen::VectorXd weight = ChannelWeights(correlations);
    band.ssi = IdentifyModes(correlations.Weighted(weight), ssi);
    Unweight(weight, &band.ssi.modes);
    Unweight(weight, &band.ssi.candidates);
    result.modes.insert(result.modes.end(), band.ssi.modes.begin(), band.ssi.modes.end());
    result.bands.push_back(std::move(band));
  }
  // Each band's modes lie inside it and come by frequency, and the bands follow each
  // other: the concatenation is ordered by frequency.
  assert(std::is_sorted(result.modes.begin(), result.modes.end(),
                        [](const IdentifiedMode& a, const IdentifiedMode& b) {
                          return a.frequency_hz < b.frequency_hz;
                        }));
  if (spectrum) {
    RefinementStarts starts;
    for (const BandResult& band : result.bands) {
      starts.candidates.insert(starts.candidates.end(), band.ssi.candidates.begin(),
                               band.ssi.candidates.end());
    }
    if (options.model) starts.predicted = PredictedModes(*options.model, info);
    ModalRefinementOptions refinement = options.refinement;
    refinement.band_low_hz = RefinedBandLow(refinement, options);
    refinement.input_delay_s = options.input_delay_s;
    refinement.channels = FittedChannels(options, info, false);
    result.refinement =
        RefineModes(spectrum->Result(), refinement, &result.modes, starts);
    if (hop_spectrum) {
      result.hop_refinement =
          RefineModes(hop_spectrum->Result(), *hops, &result.modes, starts);
    }
  }
  result.labels.assign(result.modes.size(), "");
  return result;
}

// What the refinement line says of a fit that stopped at its iteration limit, and how
// to go on: variable projection reaches the likelihood's maximum where the direct fit
// stops (docs/identification.md §6b, "The limit at speed").
std::string NotConvergedText(bool projected) {
  return fmt::format(
      "; NOT CONVERGED: the fit stopped at its iteration limit, so the modes and sigmas "
      "are where it stopped ({})",
      projected ? "--refine-iterations raises the limit"
                : "--refine-projected reaches the likelihood's maximum");
}

// One line on a refinement, or "" when none ran.
std::string RefinementText(const ModalRefinementSummary& summary, int channels) {
  if (!summary.refined) {
    return summary.message.empty()
               ? ""
               : fmt::format("  not refined {:g}-{:g} Hz: {}\n", summary.band_low_hz,
                             summary.band_high_hz, summary.message);
  }
  return fmt::format(
      "  refined {:g}-{:g} Hz by maximum likelihood{}{} from {}: {} modes ({} spurious "
      "removed, {} weak SSI modes and {} others added), chi2 per residual {:.2f}{}\n",
      summary.band_low_hz, summary.band_high_hz,
      summary.projected    ? " (variable projection)"
      : summary.two_tracks ? " (two tracks' inputs)"
                           : "",
      summary.channels < channels
          ? fmt::format(" on {} of the {} channels (the others' shapes by least squares)",
                        summary.channels, channels)
          : "",
      summary.model_start ? "the vehicle model's modes" : "SSI's modes", summary.modes,
      summary.dropped, summary.candidates, summary.added, summary.chi2_per_residual,
      summary.converged ? "" : NotConvergedText(summary.projected));
}

std::string ShapeText(const Eigen::VectorXcd& shape) {
  std::string text;
  for (Eigen::Index s = 0; s < shape.size(); ++s) {
    text += fmt::format(" {:5.2f}/{:4.0f}", std::abs(shape(s)),
                        std::arg(shape(s)) * 57.29577951308232);
  }
  return text;
}

}  // namespace

ModalRefinementOptions HopRefinementOptions() {
  ModalRefinementOptions options;
  options.segment_s = 5.12;
  options.band_low_hz = 5;
  options.band_high_hz = 20;
  options.repeated_poles = true;
  return options;
}

IdentificationOptions CalibrationIdentificationOptions() {
  IdentificationOptions options;
  options.ssi.method = SsiMethod::kData;
  // The calibration uses the shapes' sigmas only when asked
  // (CalibrationOptions::identified_shape_std), and their jackknife doubles the time.
  options.ssi.shape_jackknife_groups = 0;
  // The modal fit's timings and studies (docs/calibration.md) are of SSI's modes.
  options.refine = false;
  return options;
}

bool IdentificationOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (!IsValidBand(band_low_hz, band_high_hz, error)) return false;
  if (split_hz != 0 && !(split_hz > band_low_hz && split_hz < band_high_hz)) {
    return fail(
        fmt::format("split {:g} Hz must lie inside the band {:g}:{:g} Hz (or be 0)",
                    split_hz, band_low_hz, band_high_hz));
  }
  if (refine && !refinement.IsValid(error)) return false;
  if (!(wheel_hop_band_high_hz > 0 && std::isfinite(wheel_hop_band_high_hz))) {
    return fail(fmt::format("the wheel accelerometers' hop band must end above 0 Hz, got {:g}",
                            wheel_hop_band_high_hz));
  }
  if (refine && !(refinement.band_high_hz > band_low_hz &&
                  refinement.band_high_hz <= band_high_hz)) {
    return fail(
        fmt::format("the refined band's end {:g} Hz must lie in the band {:g}:{:g} Hz",
                    refinement.band_high_hz, band_low_hz, band_high_hz));
  }
  if (refine && refine_hops && !hop_refinement.IsValid(error)) return false;
  if (!(input_delay_s >= 0 && input_delay_s < 10)) {
    return fail(
        fmt::format("input delay must be 0 <= delay < 10 s, got {:g}", input_delay_s));
  }
  if (refine && input_delay_s == 0 &&
      (refinement.two_track_inputs || hop_refinement.two_track_inputs)) {
    return fail("the two tracks' inputs of the refinement need an input delay (a speed)");
  }
  if (block_rows < 0 || (block_rows > 0 && block_rows < 2) || decimation < 0 ||
      uncertainty_blocks < 0) {
    return fail(
        "block rows (>= 2 or 0 = auto), decimation (>= 1 or 0 = auto) and "
        "uncertainty blocks (>= 0) out of range");
  }
  return true;
}

IdentificationResult IdentifyRecording(const std::string& path,
                                       const IdentificationOptions& options) {
  CheckOptions(options);  // before the long read
  const RecordingInfo info = ScanRecording(path, options.recording);
  return Identify(info, options, [&](const auto& consume) {
    StreamRecording(info, kStreamChunkSamples, consume);
  });
}

IdentificationResult IdentifyData(const Eigen::Ref<const Eigen::MatrixXd>& data,
                                  const RecordingInfo& info,
                                  const IdentificationOptions& options) {
  CheckOptions(options);
  const std::vector<SampleRange> excluded = info.excluded();
  if (!excluded.empty()) {
    // As StreamRecording does: the gaps and transients set to zero.
    Eigen::MatrixXd gated = data;
    for (const SampleRange& r : excluded)
      gated.middleCols(r.first, r.end - r.first).setZero();
    return Identify(info, options, [&](const auto& consume) {
      StreamMatrix(gated, kStreamChunkSamples, consume);
    });
  }
  return Identify(info, options, [&](const auto& consume) {
    StreamMatrix(data, kStreamChunkSamples, consume);
  });
}

void LabelModes(const Vehicle& vehicle, const SensorLayout& layout,
                IdentificationResult* result, double max_cost,
                double max_frequency_offset) {
  std::vector<ObservedMode> observed;
  for (const IdentifiedMode& m : result->modes)
    observed.push_back({m.frequency_hz, m.shape});
  result->labels = PairModes(vehicle, LayoutInChannelOrder(layout, result->recording),
                             observed, max_cost, max_frequency_offset);
}

std::string IdentificationResult::Report() const {
  std::string out = fmt::format(
      "Identified modes of {} ({} channels, {} samples at {:g} Hz)\n", recording.path,
      recording.channels.size(), recording.samples, recording.sample_rate_hz);
  std::string header =
      fmt::format("  {:<8} {:>8} {:>7} {:>7} {:>7} {:>5} {:>5}  shape |a|/deg:", "mode",
                  "f [Hz]", "sigma_f", "zeta", "sigma_z", "MPC", "poles");
  for (const std::string& c : recording.channels) header += fmt::format(" {:>10}", c);
  out += header + "\n";
  for (size_t k = 0; k < modes.size(); ++k) {
    const IdentifiedMode& m = modes[k];
    out += fmt::format("  {:<8} {:>8.3f} {:>7.3f} {:>7.3f} {:>7.3f} {:>5.2f} {:>5} {}\n",
                       labels[k].empty() ? "-" : labels[k], m.frequency_hz,
                       m.frequency_std, m.damping_ratio, m.damping_ratio_std, m.mpc,
                       m.poles_in_cluster, ShapeText(m.shape));
  }
  for (const BandResult& b : bands) {
    out += fmt::format(
        "  band {:g}-{:g} Hz: decimated by {} to {:g} Hz, {} block rows from lag {}, "
        "orders {}-{}, {} modes, uncertainty from {} blocks\n",
        b.low_hz, b.high_hz, b.decimation, b.ssi.sample_rate_hz, b.ssi.block_rows,
        b.ssi.first_lag, b.ssi.min_order, b.ssi.max_order, b.ssi.modes.size(),
        b.ssi.uncertainty_blocks);
  }
  const int channels = static_cast<int>(recording.channels.size());
  out += RefinementText(refinement, channels);
  out += RefinementText(hop_refinement, channels);
  return out;
}

}  // namespace suspcal
