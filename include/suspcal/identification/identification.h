// Output-only modal identification of a recording: reading, conditioning per analysis
// band, streamed correlations, SSI, and labels from a vehicle model.
// docs/identification.md.
#ifndef SUSPCAL_IDENTIFICATION_IDENTIFICATION_H_
#define SUSPCAL_IDENTIFICATION_IDENTIFICATION_H_

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "suspcal/identification/modal_refinement.h"
#include "suspcal/identification/ssi.h"
#include "suspcal/recording/recording.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// The hop band's refinement settings: 5-20 Hz on 5.12 s segments (0.2 Hz bins), two
// modes of distinct shapes allowed to share a pole.
ModalRefinementOptions HopRefinementOptions();

struct IdentificationOptions {
  RecordingOptions recording;
  // SSI settings shared by the bands; block_rows and the band limits are set per band.
  SsiOptions ssi;
  // The analysis band, Hz (ride modes of cars: 0.5-20).
  double band_low_hz = 0.5;
  double band_high_hz = 20;
  // Optionally analyse the band in two parts split here, Hz, each with its own
  // decimation and block rows (body modes below, wheel hops above). Faster, but the
  // hop modes' low-frequency response then biases the body modes by about 1 %
  // (docs/results/identification.md §7). 0 = one band (default).
  double split_hz = 0;
  // Block rows i; 0 = per band max(ceil(fs_b / (2 f_low_b)), 12), the rule
  // i >= fs / (2 f0) (f0 the lowest frequency of interest) with a floor for the short
  // hop correlations.
  int block_rows = 0;
  // Decimation factor; 0 = per band the largest keeping fs_b >= 2.5 f_high_b.
  int decimation = 0;
  // Blocks for the uncertainty (cov(vec H) from block correlations); 0 = none. Fewer
  // are used when a block would hold fewer than 20 i samples; under 10, none.
  int uncertainty_blocks = 50;
  // The delay between front and rear wheel inputs, s (wheelbase / speed on a road; 0
  // standing, or when the wheels are excited independently). Per band the SSI then
  // starts at lag floor(delay fs_b) + 2 (eq. 3.7), past the correlations the delay adds.
  double input_delay_s = 0;
  // Refine the modes below refinement.band_high_hz (the body modes) by maximum
  // likelihood on the record's cross-spectral matrices (docs/identification.md §6b):
  // it finds modes SSI missed, removes spurious ones and reaches the Cramér-Rao bound;
  // it takes seconds.
  bool refine = true;
  ModalRefinementOptions refinement;
  // With `refine`, also refine the modes of hop_refinement's band (the wheel hops),
  // clipped to the analysis band above refinement.band_high_hz, in a fit of their own on
  // shorter segments: the hops' half-power bandwidth is 5-10 Hz
  // (docs/identification.md §6c).
  bool refine_hops = true;
  ModalRefinementOptions hop_refinement = HopRefinementOptions();
  // A record with wheel-hub accelerometers beside other channels: the body
  // band's likelihood fits the other channels and the hop band's the hubs' alone, the
  // rest of each shape following by least squares (ModalRefinementOptions::channels,
  // docs/identification.md §6c): under the body modes a hub mostly follows the road,
  // above them the body mostly feels its dampers, and neither has modes in the band.
  bool fit_by_sensor_kind = true;
  // With wheel-hub accelerometers the hop band reaches up to here, Hz, past the analysis
  // band but at most 0.3 fs (below a logger's anti-alias filter): heavily damped hops
  // (ζ 0.45-0.5, half-power bandwidths near 11 Hz) have much of their upper skirt above
  // 20 Hz, and the hubs see it (docs/identification.md §6c).
  double wheel_hop_band_high_hz = 30;
  // The vehicle measured and its sensors' positions (identify --vehicle): its predicted
  // modes inside the refined band are the refinement's second start (eq. 6.18). The
  // likelihood chooses between that fit and the one from SSI's modes, so the start
  // decides only where the optimiser begins.
  struct Model {
    Vehicle vehicle;
    SensorLayout layout;
  };
  std::optional<Model> model;

  bool IsValid(std::string* error) const;
};

// The identification settings of `calibrate`: the defaults with SSI-data, which gave the
// calibration smaller errors and better detection than SSI-cov over the same 680 runs
// (docs/calibration.md §5), and without the shapes' jackknife, which the calibration
// uses only when asked (set ssi.shape_jackknife_groups for it).
IdentificationOptions CalibrationIdentificationOptions();

// One analysis band.
struct BandResult {
  double low_hz = 0, high_hz = 0;
  int decimation = 1;
  SsiResult ssi;
};

struct IdentificationResult {
  RecordingInfo recording;
  std::vector<BandResult> bands;
  // The modes of all bands by frequency, and their labels ("" without a vehicle, or
  // for a mode no model mode pairs with).
  std::vector<IdentifiedMode> modes;
  std::vector<std::string> labels;
  // With IdentificationOptions::refine; `refined` false otherwise.
  ModalRefinementSummary refinement;
  // With IdentificationOptions::refine_hops.
  ModalRefinementSummary hop_refinement;
  // The rear wheels' delay the identification assumed, s (0 standing), and when it was
  // found from the record its sigma, else 0.
  double input_delay_s = 0;
  double input_delay_std_s = 0;

  // A readable table of the modes.
  std::string Report() const;
};

// Identifies the modes of the recording at `path`, streaming it twice (scan, then
// correlations) in bounded memory. Throws Error (bad input) for bad files or options
// or a record too short for the analysis.
IdentificationResult IdentifyRecording(const std::string& path,
                                       const IdentificationOptions& options);

// The same for a record already in memory (channels x samples, detrended).
IdentificationResult IdentifyData(const Eigen::Ref<const Eigen::MatrixXd>& data,
                                  const RecordingInfo& info,
                                  const IdentificationOptions& options);

// Labels the modes by pairing them one-to-one with the vehicle model's modes at the
// layout (cost |f - f_model| / f_model + 1 - MAC, eq. 7.1); a pair costing more than
// `max_cost`, or whose frequencies differ by more than `max_frequency_offset`
// (relative), stays unlabelled. The layout must name the recording's channels.
void LabelModes(const Vehicle& vehicle, const SensorLayout& layout,
                IdentificationResult* result, double max_cost = 0.6,
                double max_frequency_offset = 0.15);

}  // namespace suspcal

#endif  // SUSPCAL_IDENTIFICATION_IDENTIFICATION_H_
