#include "recording/internal/record_json.h"

namespace suspcal::internal {
namespace {

nlohmann::ordered_json ClockJson(const ClockReport& clock) {
  if (!clock.has_time) return nullptr;
  nlohmann::ordered_json gaps = nlohmann::ordered_json::array();
  for (const ClockGap& g : clock.gaps) {
    gaps.push_back({{"line", g.line},
                    {"from_s", g.from_s},
                    {"to_s", g.to_s},
                    {"first_sample", g.samples.first},
                    {"end_sample", g.samples.end}});
  }
  return {{"time_unit", clock.time_unit},
          {"stamps", clock.stamps},
          {"median_step_s", clock.median_step_s},
          {"step_spread_s", clock.step_spread_s},
          {"min_step_s", clock.min_step_s},
          {"max_step_s", clock.max_step_s},
          {"resampled", clock.resampled},
          {"bridged_limit_s", clock.bridged_limit_s},
          {"gaps", gaps}};
}

}  // namespace

nlohmann::ordered_json RecordJson(const RecordingInfo& info) {
  nlohmann::ordered_json transients = nlohmann::ordered_json::array();
  const TransientScreen& t = info.transients;
  for (size_t k = 0; k < t.excluded.size(); ++k) {
    transients.push_back({{"start_s", t.excluded[k].first / info.sample_rate_hz},
                          {"end_s", t.excluded[k].end / info.sample_rate_hz},
                          {"channel", t.channels[k]},
                          {"level_ratio", t.level_ratios[k]}});
  }
  nlohmann::ordered_json channels = nlohmann::ordered_json::array();
  for (size_t c = 0; c < info.channels.size(); ++c) {
    const Eigen::Index i = static_cast<Eigen::Index>(c);
    const ChannelSpec& spec = info.specs[c];
    channels.push_back({{"name", spec.name},
                        {"unit", spec.unit},
                        {"scale", spec.scale},
                        {"sign", spec.sign},
                        {"offset", info.mean(i)},
                        {"rms", info.rms(i)}});
  }
  return {{"samples", info.samples},
          {"used_samples", info.used_samples()},
          {"sample_rate_hz", info.sample_rate_hz},
          {"duration_s", info.samples / info.sample_rate_hz},
          {"channels", channels},
          {"clock", ClockJson(info.clock)},
          {"speed", info.speed.present()
                        ? nlohmann::ordered_json{{"column", info.speed.name},
                                                 {"median_m_s", info.speed.median_m_s},
                                                 {"min_m_s", info.speed.min_m_s},
                                                 {"max_m_s", info.speed.max_m_s},
                                                 {"standing", info.speed.standing},
                                                 {"steady", info.speed.steady}}
                        : nlohmann::ordered_json()},
          {"ignored_columns", info.ignored_columns},
          {"transients", transients},
          {"non_stationary", t.non_stationary}};
}

}  // namespace suspcal::internal
