#include "suspcal/identification/identification_io.h"

#include <fmt/format.h>

#include <cmath>
#include <utility>

#include "internal/json_io.h"
#include "recording/internal/record_json.h"

namespace suspcal {
namespace {

// x, or null when it is not finite.
nlohmann::ordered_json FiniteOrNull(double x) {
  return std::isfinite(x) ? nlohmann::ordered_json(x) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json RefinementJson(const ModalRefinementSummary& r) {
  return {{"refined", r.refined},
          {"message", r.message},
          {"band_low_hz", r.band_low_hz},
          {"band_high_hz", r.band_high_hz},
          {"start", r.model_start ? "model" : "ssi"},
          {"projected", r.projected},
          {"two_tracks", r.two_tracks},
          {"modes", r.modes},
          {"spurious_removed", r.dropped},
          {"weak_ssi_modes_added", r.candidates},
          {"added", r.added},
          {"bins", r.bins},
          {"channels", r.channels},
          {"parameters", r.parameters},
          {"iterations", r.iterations},
          {"converged", r.converged},
          {"chi2_per_residual", r.chi2_per_residual},
          {"deviance", r.refined ? FiniteOrNull(r.deviance) : nullptr}};
}

}  // namespace

void WriteIdentification(const std::string& path, const IdentificationResult& result) {
  nlohmann::ordered_json doc;
  doc["recording"] = result.recording.path;
  doc["sampling_rate_hz"] = result.recording.sample_rate_hz;
  doc["channels"] = result.recording.channels;
  doc["samples"] = result.recording.samples;
  doc["record"] = internal::RecordJson(result.recording);
  doc["block_rows"] = result.bands.front().ssi.block_rows;
  doc["method"] = SsiMethodName(result.bands.front().ssi.method);
  doc["input_delay_s"] = result.input_delay_s;
  if (result.input_delay_std_s > 0) doc["input_delay_std_s"] = result.input_delay_std_s;
  doc["bands"] = nlohmann::ordered_json::array();
  for (const BandResult& b : result.bands) {
    doc["bands"].push_back({{"low_hz", b.low_hz},
                            {"high_hz", b.high_hz},
                            {"decimation", b.decimation},
                            {"sampling_rate_hz", b.ssi.sample_rate_hz},
                            {"block_rows", b.ssi.block_rows},
                            {"first_lag", b.ssi.first_lag},
                            {"min_order", b.ssi.min_order},
                            {"max_order", b.ssi.max_order},
                            {"uncertainty_blocks", b.ssi.uncertainty_blocks}});
  }
  for (const auto& [key, r] : {std::pair{"refinement", &result.refinement},
                               std::pair{"hop_refinement", &result.hop_refinement}}) {
    if (r->refined || !r->message.empty()) doc[key] = RefinementJson(*r);
  }
  doc["modes"] = nlohmann::ordered_json::array();
  for (size_t k = 0; k < result.modes.size(); ++k) {
    const IdentifiedMode& m = result.modes[k];
    nlohmann::ordered_json entry;
    entry["label"] = result.labels[k].empty() ? nlohmann::ordered_json(nullptr)
                                              : nlohmann::ordered_json(result.labels[k]);
    entry["frequency_hz"] = m.frequency_hz;
    entry["frequency_std"] = FiniteOrNull(m.frequency_std);
    entry["damping_ratio"] = m.damping_ratio;
    entry["damping_ratio_std"] = FiniteOrNull(m.damping_ratio_std);
    entry["shape_std"] = FiniteOrNull(m.shape_std);
    for (size_t s = 0; s < result.recording.channels.size(); ++s) {
      entry["shape"][result.recording.channels[s]] = internal::ComplexToJson(m.shape(s));
    }
    entry["mpc"] = m.mpc;
    entry["mpd_deg"] = m.mpd;
    entry["poles_in_cluster"] = m.poles_in_cluster;
    entry["model_order"] = m.order;
    entry["frequency_spread"] = m.frequency_spread;
    entry["damping_spread"] = m.damping_spread;
    doc["modes"].push_back(entry);
  }
  internal::WriteJsonAtomically(path, doc, 2);
}

void WriteStabilization(const std::string& path, const IdentificationResult& result) {
  // Diagram mode indices are per band; the merged list is the bands' modes in turn.
  std::string text =
      "band,order,frequency_hz,damping_ratio,mpc,mac_to_previous,physical,stable,mode\n";
  int offset = 0;
  for (size_t b = 0; b < result.bands.size(); ++b) {
    const SsiResult& ssi = result.bands[b].ssi;
    for (const StabilizationPole& p : ssi.poles) {
      const int mode = p.cluster >= 0 ? offset + p.cluster : -1;
      text += fmt::format("{},{},{:.6g},{:.6g},{:.4f},{:.4f},{},{},{}\n", b, p.order,
                          p.frequency_hz, p.damping_ratio, p.mpc, p.mac_to_previous,
                          p.physical ? 1 : 0, p.stable ? 1 : 0, mode);
    }
    offset += static_cast<int>(ssi.modes.size());
  }
  internal::WriteTextFileAtomically(path, text);
}

}  // namespace suspcal
