#include "suspcal/identification/identification.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "suspcal/error.h"
#include "suspcal/identification/identification_io.h"
#include "suspcal/recording/recording.h"
#include "suspcal/simulation/road.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

// A 10-minute, 100 Hz, 30 dB recording of the reference sedan with its FL damper 50 %
// worn, written once for the whole suite.
class SimulatedRecording : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    path_ = ::testing::TempDir() + "/suspcal_identification_test.csv";
    SimulationOptions options;
    options.noise_snr_db = 30;
    options.seed = 11;
    options.faults = {ParseFault("FL:damper:0.5")};
    const Vehicle v = ReadVehicle("reference");
    SimulateToFile(v, CornerLayout(v), options, path_, "");
    truth_ = ComputeModes(ApplyFaults(v, options.faults), CornerLayout(v));
  }
  static const Mode& Truth(ModeLabel label) { return truth_[static_cast<int>(label)]; }
  // The record identified as `identify --vehicle reference` does (SSI and the
  // refinements, the model's modes a second start), labelled.
  static const IdentificationResult& Identified() {
    static const IdentificationResult r = [] {
      const Vehicle v = ReadVehicle("reference");
      IdentificationOptions options;
      options.model = IdentificationOptions::Model{v, CornerLayout(v)};
      IdentificationResult result = IdentifyRecording(path_, options);
      LabelModes(v, CornerLayout(v), &result);
      return result;
    }();
    return r;
  }

  static std::string path_;
  static std::vector<Mode> truth_;
};
std::string SimulatedRecording::path_;
std::vector<Mode> SimulatedRecording::truth_;

int Find(const IdentificationResult& r, const std::string& label) {
  for (size_t k = 0; k < r.labels.size(); ++k) {
    if (r.labels[k] == label) return static_cast<int>(k);
  }
  return -1;
}

TEST_F(SimulatedRecording, FindsTheBodyModes) {
  const IdentificationResult& r = Identified();
  EXPECT_TRUE(r.refinement.refined) << r.refinement.message;
  EXPECT_EQ(r.refinement.modes, 3);
  // About three times the mean absolute errors over seeds (docs/identification.md).
  // The wheel hops: RefinesTheWheelHopsInTheirOwnBand.
  const struct {
    ModeLabel label;
    double f_tolerance, zeta_tolerance;  // relative
  } expected[] = {{ModeLabel::kBounce, 0.03, 0.25},
                  {ModeLabel::kPitch, 0.08, 0.25},
                  {ModeLabel::kRoll, 0.06, 0.25}};
  for (const auto& e : expected) {
    SCOPED_TRACE(ModeLabelName(e.label));
    const int k = Find(r, ModeLabelName(e.label));
    ASSERT_GE(k, 0) << r.Report();
    const IdentifiedMode& m = r.modes[k];
    EXPECT_NEAR(m.frequency_hz, Truth(e.label).frequency_hz,
                e.f_tolerance * Truth(e.label).frequency_hz);
    EXPECT_NEAR(m.damping_ratio, Truth(e.label).damping_ratio,
                e.zeta_tolerance * Truth(e.label).damping_ratio);
    EXPECT_GT(m.frequency_std, 0);
    EXPECT_GT(m.damping_ratio_std, 0);
    EXPECT_GT(m.shape_std, 0);
    EXPECT_LT(m.shape_std, 0.5);
  }
  for (const IdentifiedMode& m : r.modes) EXPECT_GE(m.damping_ratio, 0.02);
  ASSERT_EQ(r.bands.size(), 1u);
  EXPECT_EQ(r.bands[0].decimation, 2);
  EXPECT_EQ(r.bands[0].ssi.block_rows, 50);
}

// The hop band's own refinement (docs/identification.md §6c). The body's sensors see
// the rigid body's three motions only, and on such records the four hops come out as
// three modes; the worn FL damper localises a hop on its wheel, which is found and
// labelled.
TEST_F(SimulatedRecording, RefinesTheWheelHopsInTheirOwnBand) {
  const IdentificationResult& r = Identified();
  const ModalRefinementSummary& hops = r.hop_refinement;
  ASSERT_TRUE(hops.refined) << hops.message;
  EXPECT_EQ(hops.band_low_hz, 5);
  EXPECT_EQ(hops.band_high_hz, 20);
  EXPECT_GE(hops.modes, 3);
  int in_band = 0;
  for (const IdentifiedMode& m : r.modes) {
    if (m.frequency_hz < 5) continue;
    ++in_band;
    EXPECT_GT(m.frequency_std, 0);
    EXPECT_GT(m.damping_ratio_std, 0);
  }
  EXPECT_EQ(in_band, hops.modes);
  // About three times the mean absolute errors over seeds (§6c: 1.7 % and 20 %); its
  // damping below the healthy hops' (0.25).
  const int k = Find(r, "hop_FL");
  ASSERT_GE(k, 0) << r.Report();
  const Mode& t = Truth(ModeLabel::kHopFL);
  EXPECT_NEAR(r.modes[k].frequency_hz, t.frequency_hz, 0.05 * t.frequency_hz);
  EXPECT_NEAR(r.modes[k].damping_ratio, t.damping_ratio, 0.6 * t.damping_ratio);
  EXPECT_LT(r.modes[k].damping_ratio, Truth(ModeLabel::kHopFR).damping_ratio);
}

TEST_F(SimulatedRecording, TwoBandAnalysisDecimatesEachBand) {
  IdentificationOptions options;
  options.split_hz = 5;
  options.refine = false;
  const IdentificationResult r = IdentifyRecording(path_, options);
  ASSERT_EQ(r.bands.size(), 2u);
  EXPECT_EQ(r.bands[0].decimation, 8);
  EXPECT_EQ(r.bands[0].ssi.block_rows, 13);
  EXPECT_EQ(r.bands[1].decimation, 2);
  ASSERT_FALSE(r.modes.empty());
  EXPECT_NEAR(r.modes[0].frequency_hz, Truth(ModeLabel::kBounce).frequency_hz, 0.03);
}

TEST_F(SimulatedRecording, StreamingGivesTheSameModesAsInMemory) {
  // SSI alone: the refinement's Welch estimate is chunked like the spectral fit's,
  // tested in spectral_calibration_test.
  IdentificationOptions options;
  options.refine = false;
  const IdentificationResult streamed = IdentifyRecording(path_, options);
  RecordingInfo info;
  const Eigen::MatrixXd data = ReadRecording(path_, {}, &info);
  const IdentificationResult in_memory = IdentifyData(data, info, options);
  ASSERT_EQ(streamed.modes.size(), in_memory.modes.size());
  for (size_t k = 0; k < streamed.modes.size(); ++k) {
    EXPECT_NEAR(streamed.modes[k].frequency_hz, in_memory.modes[k].frequency_hz, 1e-9);
    EXPECT_NEAR(streamed.modes[k].damping_ratio, in_memory.modes[k].damping_ratio, 1e-9);
  }
}

TEST_F(SimulatedRecording, WritesModesJsonAndStabilizationCsv) {
  const IdentificationResult& r = Identified();
  const std::string json = ::testing::TempDir() + "/suspcal_id.json";
  const std::string csv = ::testing::TempDir() + "/suspcal_stab.csv";
  WriteIdentification(json, r);
  WriteStabilization(csv, r);
  std::ifstream in(json);
  const nlohmann::json doc = nlohmann::json::parse(in);
  EXPECT_NEAR(doc["sampling_rate_hz"].get<double>(), 100, 1e-6);
  EXPECT_EQ(doc["channels"].size(), 4u);
  ASSERT_EQ(doc["modes"].size(), r.modes.size());
  for (const char* key : {"label", "frequency_hz", "frequency_std", "damping_ratio",
                          "damping_ratio_std", "shape", "mpc", "poles_in_cluster"}) {
    EXPECT_TRUE(doc["modes"][0].contains(key)) << key;
  }
  EXPECT_EQ(doc["modes"][0]["shape"]["FL"].size(), 2u);
  ASSERT_TRUE(doc.contains("refinement"));
  EXPECT_TRUE(doc["refinement"]["refined"].get<bool>());
  EXPECT_EQ(doc["refinement"]["modes"].get<int>(), 3);
  std::ifstream stab(csv);
  std::string header;
  std::getline(stab, header);
  EXPECT_EQ(
      header,
      "band,order,frequency_hz,damping_ratio,mpc,mac_to_previous,physical,stable,mode");
  int rows = 0;
  for (std::string line; std::getline(stab, line);) ++rows;
  EXPECT_GT(rows, 100);
}

// On an ISO 8608 road at speed the rear wheels repeat the front input after wheelbase /
// speed; told that delay, the SSI starts past it (eq. 3.7) and finds the body modes
// without the delay's bias (pitch +6 %, roll +1.6 % over seeds without it,
// docs/results/identification.md §7).
TEST(Identification, SkipsTheRoadInputDelay) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  SimulationOptions simulation;
  simulation.noise_snr_db = 30;
  simulation.seed = 3;
  simulation.road = ParseRoad("iso8608:C", 15.0);
  const Eigen::MatrixXd y = SimulatedRecord(v, layout, simulation);
  const RecordingInfo info = SimulatedRecordInfo(layout, simulation, y, "iso");
  IdentificationOptions options;
  options.refine = false;  // SSI's lags are what is tested
  options.input_delay_s = InputDelay(simulation.road, v.wheelbase());
  IdentificationResult r = IdentifyData(y, info, options);
  LabelModes(v, layout, &r);
  // 0.1876 s at 50 Hz = 9.4 samples: lags from 11.
  EXPECT_EQ(r.bands[0].ssi.first_lag, 11);
  const std::vector<Mode> truth = ComputeModes(v, layout);
  for (ModeLabel label : {ModeLabel::kBounce, ModeLabel::kPitch, ModeLabel::kRoll}) {
    SCOPED_TRACE(ModeLabelName(label));
    const int k = Find(r, ModeLabelName(label));
    ASSERT_GE(k, 0) << r.Report();
    const Mode& t = truth[static_cast<int>(label)];
    // About three times the mean absolute errors over 20 seeds.
    EXPECT_NEAR(r.modes[k].frequency_hz, t.frequency_hz, 0.07 * t.frequency_hz);
    EXPECT_NEAR(r.modes[k].damping_ratio, t.damping_ratio, 0.45 * t.damping_ratio);
  }
  // SSI-data on another seed's record, without the delay: there the shape jackknife's
  // Gram without a group of blocks does not factor, which must not fail the
  // identification; the modes then have no shape sigma.
  simulation.seed = 1;
  const Eigen::MatrixXd y1 = SimulatedRecord(v, layout, simulation);
  IdentificationResult d;
  ASSERT_NO_THROW(d = IdentifyData(y1, info, CalibrationIdentificationOptions()));
  LabelModes(v, layout, &d);
  const int bounce = Find(d, "bounce");
  ASSERT_GE(bounce, 0) << d.Report();
  EXPECT_TRUE(std::isnan(d.modes[bounce].shape_std));
  options.input_delay_s = -0.1;
  EXPECT_THROW(IdentifyData(y, info, options), Error);
}

// Ten minutes of the SUV standing on a white road at 30 dB (seed `seed`), identified
// with `options` and labelled. These tests are of the body band: the hop band's
// refinement is left out (it would double their time).
struct SuvRecord {
  IdentificationResult r;
  std::vector<Mode> truth;
  int body_modes = 0;  // labelled bounce, pitch or roll
};
SuvRecord IdentifySuv(unsigned seed, IdentificationOptions options) {
  options.refine_hops = false;
  const Vehicle v = ReadVehicle("midsize_suv");
  const SensorLayout layout = CornerLayout(v);
  SimulationOptions simulation;
  simulation.noise_snr_db = 30;
  simulation.seed = seed;
  const Eigen::MatrixXd y = SimulatedRecord(v, layout, simulation);
  SuvRecord out;
  out.r = IdentifyData(y, SimulatedRecordInfo(layout, simulation, y, "suv"), options);
  LabelModes(v, layout, &out.r);
  out.truth = ComputeModes(v, layout);
  out.body_modes = (Find(out.r, "bounce") >= 0) + (Find(out.r, "pitch") >= 0) +
                   (Find(out.r, "roll") >= 0);
  return out;
}

// Each body mode labelled and within four of its sigmas of the truth.
void ExpectBodyModesWithinTheirSigmas(const SuvRecord& suv) {
  for (ModeLabel label : {ModeLabel::kBounce, ModeLabel::kPitch, ModeLabel::kRoll}) {
    SCOPED_TRACE(ModeLabelName(label));
    const int k = Find(suv.r, ModeLabelName(label));
    ASSERT_GE(k, 0) << suv.r.Report();
    const IdentifiedMode& m = suv.r.modes[k];
    const Mode& t = suv.truth[static_cast<int>(label)];
    ASSERT_GT(m.frequency_std, 0);
    ASSERT_GT(m.damping_ratio_std, 0);
    EXPECT_NEAR(m.frequency_hz, t.frequency_hz, 4 * m.frequency_std);
    EXPECT_NEAR(m.damping_ratio, t.damping_ratio, 4 * m.damping_ratio_std);
  }
}

// On this SUV record SSI's selection finds no body mode: the SUV's bounce and pitch
// overlap, and their poles mostly have MPC 0.2-0.4. The relaxed selection (eq. 5.5)
// finds candidates, from which the refinement starts and finds all three, with no
// vehicle model.
TEST(Identification, TheRefinementStartsFromSsisWeakModes) {
  IdentificationOptions ssi_only;
  ssi_only.refine = false;
  const SuvRecord ssi = IdentifySuv(5, ssi_only);
  ASSERT_EQ(ssi.body_modes, 0) << "the premise: SSI's selection misses them\n"
                               << ssi.r.Report();
  // Without the refinement nobody needs the relaxed selection.
  EXPECT_TRUE(ssi.r.bands[0].ssi.candidates.empty());
  const SuvRecord refined = IdentifySuv(5, {});
  const std::vector<IdentifiedMode>& candidates = refined.r.bands[0].ssi.candidates;
  EXPECT_TRUE(std::any_of(candidates.begin(), candidates.end(), [](const auto& m) {
    return m.frequency_hz > 1 && m.frequency_hz < 2;
  }));
  ASSERT_TRUE(refined.r.refinement.refined) << refined.r.refinement.message;
  EXPECT_FALSE(refined.r.refinement.model_start);
  EXPECT_GE(refined.r.refinement.candidates, 1);
  ExpectBodyModesWithinTheirSigmas(refined);
  // With no relaxed selection there is nothing to start from.
  IdentificationOptions strict;
  strict.ssi.candidate_min_mpc = strict.ssi.min_mpc;
  const SuvRecord none = IdentifySuv(5, strict);
  EXPECT_TRUE(none.r.bands[0].ssi.candidates.empty());
  EXPECT_FALSE(none.r.refinement.refined);
}

// On this one SSI's selection finds pitch alone and the fit from it fails; with the
// vehicle the refinement starts again from the model's modes (eq. 6.18) and finds all
// three.
TEST(Identification, TheVehicleModelStartsTheRefinementWhereSsiFallsShort) {
  const SuvRecord without = IdentifySuv(4, {});
  ASSERT_LT(without.body_modes, 3) << "the premise: SSI's start falls short\n"
                                   << without.r.Report();
  IdentificationOptions options;
  const Vehicle v = ReadVehicle("midsize_suv");
  options.model = IdentificationOptions::Model{v, CornerLayout(v)};
  const SuvRecord with = IdentifySuv(4, options);
  ASSERT_TRUE(with.r.refinement.refined) << with.r.refinement.message;
  EXPECT_TRUE(with.r.refinement.model_start);
  EXPECT_EQ(with.r.refinement.modes, 3);
  ExpectBodyModesWithinTheirSigmas(with);
}

// The reference sedan seen by four body and four wheel-hub accelerometers, 10 minutes
// at 30 dB on `road` (`speed` m/s, 0 standing), identified with `options` and labelled.
IdentificationResult WheelSensorRecord(IdentificationOptions options,
                                       const std::string& road = "white",
                                       double speed = 0) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerAndWheelLayout(v);
  SimulationOptions simulation;
  simulation.duration_s = 600;
  simulation.noise_snr_db = 30;
  if (speed > 0) {
    simulation.road = ParseRoad(road, speed);
    options.input_delay_s = v.wheelbase() / speed;
  }
  const Eigen::MatrixXd y = SimulatedRecord(v, layout, simulation);
  IdentificationResult result =
      IdentifyData(y, SimulatedRecordInfo(layout, simulation, y), options);
  LabelModes(v, layout, &result);
  return result;
}

// The mode of `result` labelled `label`, or null.
const IdentifiedMode* Labelled(const IdentificationResult& result, ModeLabel label) {
  const auto found =
      std::find(result.labels.begin(), result.labels.end(), ModeLabelName(label));
  return found == result.labels.end() ? nullptr
                                      : &result.modes[found - result.labels.begin()];
}

// Four wheel accelerometers beside the body's, ten times as loud: SSI weights the
// channels to unit RMS, and the three body modes come out, each near the model's, with
// the shapes at the channels again (the body's largest, the wheels' small).
TEST(Identification, WheelSensorsBesideTheBodysKeepTheBodyModes) {
  IdentificationOptions options;
  options.refine = false;
  const IdentificationResult result = WheelSensorRecord(options);
  const Vehicle v = ReadVehicle("reference");
  const std::vector<Mode> truth = ComputeModes(v, CornerAndWheelLayout(v));
  for (ModeLabel label : {ModeLabel::kBounce, ModeLabel::kPitch, ModeLabel::kRoll}) {
    SCOPED_TRACE(ModeLabelName(label));
    const IdentifiedMode* mode = Labelled(result, label);
    ASSERT_NE(mode, nullptr) << result.Report();
    EXPECT_NEAR(mode->frequency_hz / truth[static_cast<int>(label)].frequency_hz, 1, 0.05);
    EXPECT_LT(mode->shape.tail(kNumCorners).cwiseAbs().maxCoeff(), 0.5);
  }
}

// Four body and four wheel-hub accelerometers, standing: the default pipeline fits
// the body band on the body's channels and the hop band on the hubs' (eq. 6.22), both
// converge, and each body mode and all four hops (the front axle's nearly repeated pair,
// 11.040 and 11.045 Hz, as two modes) are labelled, within four sigmas of the truth.
TEST(Identification, WheelSensorsSeparateTheFourHops) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerAndWheelLayout(v);
  IdentificationOptions options;
  options.model = IdentificationOptions::Model{v, layout};
  const IdentificationResult result = WheelSensorRecord(options);
  for (const ModalRefinementSummary* band : {&result.refinement, &result.hop_refinement}) {
    EXPECT_TRUE(band->refined && band->converged) << result.Report();
    EXPECT_EQ(band->channels, 4);
  }
  for (const Mode& t : ComputeModes(v, layout)) {
    SCOPED_TRACE(ModeLabelName(t.label));
    const IdentifiedMode* mode = Labelled(result, t.label);
    ASSERT_NE(mode, nullptr) << result.Report();
    EXPECT_NEAR(mode->frequency_hz, t.frequency_hz, 4 * mode->frequency_std);
    EXPECT_NEAR(mode->damping_ratio, t.damping_ratio, 4 * mode->damping_ratio_std);
    EXPECT_LT(mode->frequency_std, 0.05 * t.frequency_hz);
  }
}

// The same sensors on an ISO 8608 C road at 15 m/s: each band still fits four channels
// (with the delay terms, eq. 6.19), and all four hops are labelled within four sigmas.
TEST(Identification, WheelSensorsSeparateTheFourHopsAtSpeed) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerAndWheelLayout(v);
  IdentificationOptions options;
  options.model = IdentificationOptions::Model{v, layout};
  const IdentificationResult result = WheelSensorRecord(options, "iso8608:C", 15.0);
  for (const ModalRefinementSummary* band : {&result.refinement, &result.hop_refinement}) {
    EXPECT_TRUE(band->refined) << result.Report();
    EXPECT_EQ(band->channels, 4);
  }
  const std::vector<Mode> truth = ComputeModes(v, layout);
  for (Corner c : kAllCorners) {
    const Mode& t = truth[static_cast<int>(HopLabel(c))];
    SCOPED_TRACE(ModeLabelName(t.label));
    const IdentifiedMode* mode = Labelled(result, t.label);
    ASSERT_NE(mode, nullptr) << result.Report();
    EXPECT_NEAR(mode->frequency_hz, t.frequency_hz, 4 * mode->frequency_std);
    EXPECT_NEAR(mode->damping_ratio, t.damping_ratio, 4 * mode->damping_ratio_std);
  }
}

// A logger's rate does not change the answer: the sedan standing, 10 minutes at 30 dB,
// recorded at 100, 200 and 400 Hz. Each body mode is labelled at every rate, and its
// frequency and damping at 200 and 400 Hz lie within three of the difference's sigmas
// of the 100 Hz values (the body band: the hop band would double the test's time).
TEST(Identification, HigherRatesGiveTheBodyModesOf100Hz) {
  const Vehicle v = ReadVehicle("reference");
  const SensorLayout layout = CornerLayout(v);
  IdentificationOptions options;
  options.refine_hops = false;
  std::vector<IdentificationResult> results;
  for (double fs : {100.0, 200.0, 400.0}) {
    SimulationOptions simulation;
    simulation.noise_snr_db = 30;
    simulation.seed = 3;
    simulation.sample_rate_hz = fs;
    const Eigen::MatrixXd y = SimulatedRecord(v, layout, simulation);
    results.push_back(
        IdentifyData(y, SimulatedRecordInfo(layout, simulation, y, "sedan"), options));
    LabelModes(v, layout, &results.back());
  }
  for (ModeLabel label : {ModeLabel::kBounce, ModeLabel::kPitch, ModeLabel::kRoll}) {
    SCOPED_TRACE(ModeLabelName(label));
    const int base = Find(results[0], ModeLabelName(label));
    ASSERT_GE(base, 0) << results[0].Report();
    const IdentifiedMode& m100 = results[0].modes[base];
    for (size_t r = 1; r < results.size(); ++r) {
      const int k = Find(results[r], ModeLabelName(label));
      ASSERT_GE(k, 0) << results[r].Report();
      const IdentifiedMode& m = results[r].modes[k];
      EXPECT_NEAR(m.frequency_hz, m100.frequency_hz,
                  3 * std::hypot(m.frequency_std, m100.frequency_std));
      EXPECT_NEAR(m.damping_ratio, m100.damping_ratio,
                  3 * std::hypot(m.damping_ratio_std, m100.damping_ratio_std));
    }
  }
}

TEST(Identification, RecordTooShortForTheBlockRowsIsBadInput) {
  const std::string path = ::testing::TempDir() + "/suspcal_short.csv";
  SimulationOptions options;
  options.duration_s = 20;  // 50 block rows at 50 Hz need 40 x 50 samples = 40 s
  const Vehicle v = ReadVehicle("reference");
  SimulateToFile(v, CornerLayout(v), options, path, "");
  try {
    IdentifyRecording(path, {});
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(Identification, RefusesBandsBeyondNyquistAndBadSplits) {
  const std::string path = ::testing::TempDir() + "/suspcal_band.csv";
  SimulationOptions options;
  options.duration_s = 60;
  options.sample_rate_hz = 30;
  const Vehicle v = ReadVehicle("reference");
  SimulateToFile(v, CornerLayout(v), options, path, "");
  EXPECT_THROW(IdentifyRecording(path, {}), Error);  // 20 Hz > 15 Hz Nyquist
  IdentificationOptions bad;
  bad.split_hz = 30;  // outside the band
  EXPECT_THROW(IdentifyRecording(path, bad), Error);
}

}  // namespace
}  // namespace suspcal
