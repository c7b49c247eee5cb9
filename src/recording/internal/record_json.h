// A recording's facts as JSON, for the outputs of identify and calibrate.
#ifndef SUSPCAL_RECORDING_INTERNAL_RECORD_JSON_H_
#define SUSPCAL_RECORDING_INTERNAL_RECORD_JSON_H_

#include <nlohmann/json.hpp>

#include "suspcal/recording/recording.h"

namespace suspcal::internal {

// Length, rate, channels with their units and offsets, the clock with its gaps, the
// ignored columns and the transients left out.
nlohmann::ordered_json RecordJson(const RecordingInfo& info);

}  // namespace suspcal::internal

#endif  // SUSPCAL_RECORDING_INTERNAL_RECORD_JSON_H_
