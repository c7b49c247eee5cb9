// The identification's files: the identified modes as JSON and the stabilisation
// diagram as CSV.
#ifndef SUSPCAL_IDENTIFICATION_IDENTIFICATION_IO_H_
#define SUSPCAL_IDENTIFICATION_IDENTIFICATION_IO_H_

#include <string>

#include "suspcal/identification/identification.h"

namespace suspcal {

// {"sampling_rate_hz", "channels", "block_rows", "bands", "modes": [{"label",
// "frequency_hz", "frequency_std", "damping_ratio", "damping_ratio_std", "shape_std",
// "shape",
// "mpc", "mpd", "poles_in_cluster", ...}]}, whole or not at all.
void WriteIdentification(const std::string& path, const IdentificationResult& result);

// Every pole of every band: band,order,frequency_hz,damping_ratio,mpc,mac_to_previous,
// physical,stable,mode (index into modes, -1 if none); whole or not at all.
void WriteStabilization(const std::string& path, const IdentificationResult& result);

}  // namespace suspcal

#endif  // SUSPCAL_IDENTIFICATION_IDENTIFICATION_IO_H_
