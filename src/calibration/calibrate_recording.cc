#include "suspcal/calibration/calibrate_recording.h"

#include <fmt/format.h>

#include <cmath>

#include "suspcal/calibration/speed_stretches.h"
#include "suspcal/error.h"
#include "suspcal/recording/recording.h"
#include "suspcal/simulation/road.h"

namespace suspcal {
namespace {

// The record's cross-spectrum, streamed from the file `info` scanned.
CrossSpectrum FileSpectrum(const RecordingInfo& info,
                           const SpectralCalibrationOptions& spectral) {
  CrossSpectrumEstimator estimator = SpectrumEstimatorFor(
      static_cast<int>(info.channels.size()), info.sample_rate_hz, spectral);
  estimator.Exclude(info.excluded());
  StreamRecording(
      info, kStreamChunkSamples,
      [&](const Eigen::Ref<const Eigen::MatrixXd>& chunk) { estimator.Consume(chunk); });
  if (estimator.segments() < 2) {
    ThrowBadInput(fmt::format(
        "{}: {} samples{} are too few for the spectral fit, which needs two "
        "half-overlapping segments of {} s; use a longer recording, a shorter "
        "--segment or --fit modal",
        info.path, info.samples,
        info.excluded().empty()
            ? ""
            : fmt::format(" (less {} left out as gaps and transients)",
                          info.samples - info.used_samples()),
        spectral.segment_s));
  }
  return estimator.Result();
}

// How the wheels are driven: independently standing, by two tracks at speed.
RoadOptions RoadOf(const RecordingCalibrationOptions& options, const Vehicle& vehicle) {
  RoadOptions road;
  road.speed_m_s = options.speed_m_s.value_or(0);
  if (road.speed_m_s == 0 && options.identification.input_delay_s > 0) {
    road.speed_m_s = vehicle.wheelbase() / options.identification.input_delay_s;
  }
  return road;
}

// The spectral fit's options: its own, with the identification's band and the modal
// fit's bounds.
SpectralCalibrationOptions SpectralOptionsOf(const RecordingCalibrationOptions& options) {
  SpectralCalibrationOptions spectral = options.spectral;
  spectral.band_low_hz = options.identification.band_low_hz;
  spectral.band_high_hz = options.identification.band_high_hz;
  spectral.lower_factor = options.calibration.lower_factor;
  spectral.upper_factor = options.calibration.upper_factor;
  spectral.free_tyres = options.calibration.free_tyre_stiffness;
  return spectral;
}

// The cross-spectrum of each group's stretches, in one pass over the file; a group with
// fewer than two Welch segments gets none (segments() < 2).
std::vector<CrossSpectrumEstimator> GroupSpectra(const RecordingInfo& info,
                                                 const std::vector<SpeedGroup>& groups,
                                                 const SpectralCalibrationOptions& spectral) {
  std::vector<CrossSpectrumEstimator> estimators;
  for (const SpeedGroup& g : groups) {
    estimators.push_back(SpectrumEstimatorFor(static_cast<int>(info.channels.size()),
                                              info.sample_rate_hz, spectral));
    estimators.back().Exclude(g.Outside(info.samples, info.excluded()));
  }
  StreamRecording(info, kStreamChunkSamples,
                  [&](const Eigen::Ref<const Eigen::MatrixXd>& chunk) {
                    for (CrossSpectrumEstimator& e : estimators) e.Consume(chunk);
                  });
  return estimators;
}

// A record whose speed column varies beyond the tolerance: the stretches at each speed
// fitted with their own delay from the modal fit's start, and the fits combined
// (CombineSpeedFits). The identification skips the lags of the longest moving pool's
// delay.
void CalibrateAtEachSpeed(const std::string& path, const RecordingInfo& scanned,
                          const Vehicle& vehicle, const SensorLayout& ordered,
                          RecordingCalibrationOptions options, RecordingCalibration* out) {
  const RecordingOptions& recording = options.identification.recording;
  std::vector<SpeedGroup> groups =
      GroupBySpeed(scanned.speed, recording.speed_tolerance, scanned.sample_rate_hz);
  std::vector<CrossSpectrumEstimator> spectra = GroupSpectra(scanned, groups, options.spectral);
  std::vector<SpeedGroup> kept;
  std::vector<CrossSpectrum> kept_spectra;
  std::string left_out;
  for (size_t g = 0; g < groups.size(); ++g) {
    if (spectra[g].segments() >= 2) {
      kept.push_back(groups[g]);
      kept_spectra.push_back(spectra[g].Result());
    } else {
      left_out += fmt::format("{}{:.3g} m/s ({:.0f} s)", left_out.empty() ? "" : ", ",
                              groups[g].speed_m_s, groups[g].duration_s);
    }
  }
  if (kept.empty()) {
    ThrowBadInput(fmt::format(
        "{}: the speed column {} varies from {:.3g} to {:.3g} m/s, and no stretch of "
        "steady speed (within {:g} %) holds two Welch segments of {} s; give --speed for "
        "one speed, or use a record with longer steady stretches",
        path, scanned.speed.name, scanned.speed.min_m_s, scanned.speed.max_m_s,
        100 * recording.speed_tolerance, options.spectral.segment_s));
  }
  if (!left_out.empty()) {
    out->note = "Stretches too short for two Welch segments left out: " + left_out + ".";
  }
  double longest = 0;
  for (const SpeedGroup& g : kept) {
    if (g.speed_m_s > 0 && g.duration_s > longest) {
      longest = g.duration_s;
      out->speed_m_s = g.speed_m_s;
    }
  }
  options.identification.input_delay_s =
      out->speed_m_s > 0 ? vehicle.wheelbase() / out->speed_m_s : 0;
  out->identified = IdentifyRecording(path, options.identification);
  // Every fit frees the same values: the masses in all when they are freed at speed.
  SpectralCalibrationOptions spectral = options.spectral;
  if (spectral.masses == MassFit::kFreeAtSpeed && out->speed_m_s > 0)
    spectral.masses = MassFit::kFree;
  CalibrationOptions modal = options.calibration;
  modal.free_tyre_stiffness = false;
  std::optional<CalibrationSummary> start;
  try {
    start = Calibrate(vehicle, ordered, out->identified.modes, modal);
  } catch (const Error& e) {
    if (e.kind() != ErrorKind::kComputation) throw;
    out->note += fmt::format("{}The modal fit could not be made ({}); the spectral fits "
                             "start from the nominal values.",
                             out->note.empty() ? "" : " ", e.what());
  }
  std::vector<CalibrationSummary> fits;
  for (size_t g = 0; g < kept.size(); ++g) {
    RoadOptions road;
    road.speed_m_s = kept[g].speed_m_s;
    spectral.free_delay = road.speed_m_s > 0;
    fits.push_back(start ? RefineBySpectrum(*start, vehicle, kept_spectra[g], road, spectral)
                         : CalibrateFromSpectrum(vehicle, ordered, kept_spectra[g], road,
                                                 vehicle, spectral));
  }
  out->summary = CombineSpeedFits(vehicle, kept, fits, spectral);
}

}  // namespace

const char* CalibrationFitName(CalibrationFit fit) {
  return fit == CalibrationFit::kSpectral ? "spectral" : "modal";
}

bool ParseCalibrationFit(const std::string& name, CalibrationFit* fit) {
  for (CalibrationFit f : {CalibrationFit::kSpectral, CalibrationFit::kModal}) {
    if (name == CalibrationFitName(f)) {
      *fit = f;
      return true;
    }
  }
  return false;
}

bool RecordingCalibrationOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& reason) {
    if (error != nullptr) *error = reason;
    return false;
  };
  if (!calibration.IsValid(error) || !SpectralOptionsOf(*this).IsValid(error) ||
      !road_delay.IsValid(error)) {
    return false;
  }
  if (fit == CalibrationFit::kModal && spectral.masses == MassFit::kFree) {
    return fail("--free-masses needs --fit spectral");
  }
  if (fit == CalibrationFit::kSpectral && calibration.free_inertias) {
    return fail(
        "--free-inertias needs --fit modal: the spectral fit frees the inertias with "
        "--free-masses");
  }
  return true;
}

RecordRoad FindRecordRoad(const RecordingInfo& scanned, const RecordingOptions& recording,
                          const Vehicle& vehicle, const SensorLayout& layout,
                          std::optional<double> given,
                          const SpectralCalibrationOptions& spectral,
                          RoadDelayOptions search) {
  RecordRoad road;
  road.speed_m_s = RecordSpeed(scanned, recording, given ? &*given : nullptr);
  if (given || scanned.speed.present()) return road;
  road.spectrum = FileSpectrum(scanned, spectral);
  search.band_low_hz = spectral.band_low_hz;
  search.band_high_hz = spectral.band_high_hz;
  road.search = FindRoadDelay(vehicle, LayoutInChannelOrder(layout, scanned),
                              *road.spectrum, search);
  road.speed_m_s = road.search->SpeedFor(vehicle.wheelbase());
  return road;
}

RecordingCalibration CalibrateRecording(const std::string& path, const Vehicle& vehicle,
                                        const SensorLayout& layout,
                                        RecordingCalibrationOptions options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput(error);
  if (options.speed_m_s && !(*options.speed_m_s >= 0 && std::isfinite(*options.speed_m_s))) {
    ThrowBadInput(
        fmt::format("speed must be a finite speed >= 0 m/s, got {}", *options.speed_m_s));
  }
  options.spectral = SpectralOptionsOf(options);
  options.identification.recording.channels = ChannelSpecs(layout);
  const RecordingInfo scanned = ScanRecording(path, options.identification.recording);
  const SensorLayout ordered = LayoutInChannelOrder(layout, scanned);
  std::optional<CrossSpectrum> spectrum;
  RecordingCalibration out;
  if (scanned.speed.present() && !scanned.speed.steady && !options.speed_m_s &&
      options.identification.input_delay_s == 0) {
    if (options.fit == CalibrationFit::kModal) {
      ThrowBadInput(fmt::format(
          "{}: the speed column {} varies from {:.3g} to {:.3g} m/s: the modal fit takes "
          "one speed, the spectral fit (the default) fits each stretch at its own",
          path, scanned.speed.name, scanned.speed.min_m_s, scanned.speed.max_m_s));
    }
    CalibrateAtEachSpeed(path, scanned, vehicle, ordered, options, &out);
    return out;
  }
  if (options.identification.input_delay_s == 0) {
    RoadDelayOptions search = options.road_delay;
    search.refine = false;  // the spectral fit frees the delay
    RecordRoad road =
        FindRecordRoad(scanned, options.identification.recording, vehicle, ordered,
                       options.speed_m_s, options.spectral, search);
    options.speed_m_s = road.speed_m_s;
    out.road_delay = road.search;
    spectrum = std::move(road.spectrum);
    if (*options.speed_m_s > 0) {
      options.identification.input_delay_s = vehicle.wheelbase() / *options.speed_m_s;
    }
  }
  if (options.calibration.identified_shape_std) {
    options.identification.ssi.shape_jackknife_groups =
        SsiOptions().shape_jackknife_groups;
  }
  out.speed_m_s = RoadOf(options, vehicle).speed_m_s;
  // At speed the fit refines the delay, whatever gave it: a speed read off a
  // speedometer, a speed column's median or a search's.
  options.spectral.free_delay = out.speed_m_s > 0;
  out.identified = IdentifyRecording(path, options.identification);
  if (options.fit == CalibrationFit::kModal) {
    out.summary = Calibrate(vehicle, ordered, out.identified.modes, options.calibration);
    return out;
  }
  if (!spectrum) spectrum = FileSpectrum(scanned, options.spectral);
  // The modal fit starts the spectral one, which frees the tyres when asked.
  CalibrationOptions modal = options.calibration;
  modal.free_tyre_stiffness = false;
  out.summary = CalibrateModalThenSpectral(vehicle, ordered, out.identified.modes,
                                           *spectrum, RoadOf(options, vehicle), modal,
                                           options.spectral, &out.note);
  return out;
}

}  // namespace suspcal
