// The verdict: each reason for no verdict produced on purpose, the faults found, the
// table's marks (docs/verdict.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/health/health.h"
#include "suspcal/identification/identification.h"
#include "suspcal/recording/transients.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

struct Judged {
  CalibrationSummary calibration;
  HealthAssessment health;
};

// A record of `truth` (the reference sedan with `faults`), 30 dB, on `road` at `speed`.
Eigen::MatrixXd Record(const std::vector<Fault>& faults, double duration_s,
                       const std::string& road = "white", double speed = 0,
                       std::uint64_t seed = 4) {
  const Vehicle v = ReadVehicle("reference_sedan");
  SimulationOptions o;
  o.duration_s = duration_s;
  o.noise_snr_db = 30;
  o.seed = seed;
  o.faults = faults;
  o.road = ParseRoad(road, speed);
  return SimulatedRecord(v, CornerLayout(v), o);
}

// calibrate's pipeline on `y` with the vehicle file `file`, told the speed `speed`,
// leaving out the transients of `screen`.
Judged Judge(const Eigen::MatrixXd& y, const Vehicle& file, double speed = 0,
             MassFit masses = MassFit::kFreeAtSpeed,
             const TransientScreen& screen = TransientScreen()) {
  const SensorLayout layout = CornerLayout(file);
  RecordingInfo info = SimulatedRecordInfo(layout, SimulationOptions(), y);
  info.transients = screen;
  IdentificationOptions identification = CalibrationIdentificationOptions();
  RoadOptions road = ParseRoad(speed > 0 ? "iso8608:C" : "white", speed);
  if (speed > 0) identification.input_delay_s = InputDelay(road, file.wheelbase());
  const IdentificationResult id = IdentifyData(y, info, identification);
  SpectralCalibrationOptions spectral;
  spectral.masses = masses;
  Judged out;
  out.calibration =
      CalibrateModalThenSpectral(file, layout, id.modes,
                                 RecordSpectrum(y, 100, spectral, screen.excluded), road,
                                 CalibrationOptions(), spectral);
  out.health = AssessHealth(out.calibration, file, HealthOptions());
  return out;
}

bool HasReason(const HealthAssessment& h, const std::string& reason) {
  return std::any_of(h.reasons.begin(), h.reasons.end(),
                     [&](const AdequacyFinding& f) { return f.reason == reason; });
}

bool AdviceMentions(const HealthAssessment& h, const std::string& text) {
  return std::any_of(h.advice.begin(), h.advice.end(), [&](const std::string& a) {
    return a.find(text) != std::string::npos;
  });
}

const Vehicle& Sedan() {
  static const Vehicle v = ReadVehicle("reference_sedan");
  return v;
}

TEST(Verdict, AHealthyCarIsHealthyAndAWornDamperIsFoundAlone) {
  const Judged healthy = Judge(Record({}, 300), Sedan());
  EXPECT_EQ(healthy.health.verdict, Verdict::kHealthy) << healthy.health.VerdictReport();
  EXPECT_TRUE(healthy.health.reasons.empty());
  EXPECT_LT(healthy.calibration.adequacy.mismatch, 1.1);
  const Judged worn = Judge(Record({{Corner::kRL, Part::kDamper, 0.5}}, 300), Sedan());
  EXPECT_EQ(worn.health.verdict, Verdict::kFaults) << worn.health.VerdictReport();
  for (Corner c : kAllCorners) {
    EXPECT_EQ(worn.health.corner(c).damper.flagged, c == Corner::kRL);
    EXPECT_FALSE(worn.health.corner(c).spring.flagged);
  }
}

// The record was made at 15 m/s; fitted as if standing, the model misses it in every
// band. With the speed, the weak spring is found alone.
TEST(Verdict, ARoadRecordWithoutItsSpeedGetsNoVerdict) {
  const Eigen::MatrixXd y = Record({{Corner::kFR, Part::kSpring, 0.2}}, 300, "iso8608:C", 15, 3);
  const Judged standing = Judge(y, Sedan());
  EXPECT_EQ(standing.health.verdict, Verdict::kNoVerdict);
  EXPECT_TRUE(HasReason(standing.health, "model_mismatch"));
  EXPECT_TRUE(HasReason(standing.health, "band_misfit"));
  EXPECT_FALSE(standing.health.AnyFlagged());
  EXPECT_TRUE(AdviceMentions(standing.health, "--speed"));
  EXPECT_GT(standing.calibration.adequacy.mismatch, 3);
  const Judged wrong_speed = Judge(y, Sedan(), 12);
  EXPECT_EQ(wrong_speed.health.verdict, Verdict::kNoVerdict);
  EXPECT_TRUE(HasReason(wrong_speed.health, "model_mismatch"));
  const Judged driven = Judge(y, Sedan(), 15);
  EXPECT_FALSE(driven.calibration.suspension_forces);
  EXPECT_EQ(driven.health.verdict, Verdict::kFaults) << driven.health.VerdictReport();
  for (Corner c : kAllCorners) {
    EXPECT_EQ(driven.health.corner(c).spring.flagged, c == Corner::kFR);
    EXPECT_FALSE(driven.health.corner(c).damper.flagged);
  }
}

// A car with asymmetric digressive dampers at 15 m/s: the linear model misses it, the
// fit with the suspension forces explains it (docs/verdict.md eq. 12.7).
TEST(Verdict, TheSuspensionForcesExplainANonlinearCarAtSpeed) {
  const Vehicle v = Sedan();
  SimulationOptions o;
  o.duration_s = 300;
  o.noise_snr_db = 30;
  o.seed = 7;
  o.road = ParseRoad("iso8608:C", 15);
  o.nonlinearity.bound_factor = 0.6;
  o.nonlinearity.rebound_factor = 1.4;
  o.nonlinearity.knee_velocity_m_s = 0.2;
  o.nonlinearity.knee_slope = 0.5;
  const Judged nonlinear = Judge(SimulatedRecord(v, CornerLayout(v), o), v, 15);
  EXPECT_TRUE(nonlinear.calibration.suspension_forces);
  EXPECT_TRUE(nonlinear.calibration.adequacy.adequate())
      << nonlinear.health.VerdictReport();
  EXPECT_LT(nonlinear.calibration.adequacy.mismatch, 1.2);
}

// A vehicle file 30 % heavier than the car (sprung mass and inertias), its masses taken
// as known: the springs and dampers absorb the load, some parts come out well above the
// file's, and that is no verdict. Freeing the masses gives the healthy car back.
TEST(Verdict, AVehicleFileWithTheWrongMassGetsNoVerdict) {
  Vehicle heavy = Sedan();
  heavy.sprung_mass *= 1.3;
  heavy.pitch_inertia *= 1.3;
  heavy.roll_inertia *= 1.3;
  const Eigen::MatrixXd y = Record({}, 300);
  const Judged known = Judge(y, heavy, 0, MassFit::kKnown);
  EXPECT_EQ(known.health.verdict, Verdict::kNoVerdict) << known.health.VerdictReport();
  EXPECT_TRUE(HasReason(known.health, "above_reference"));
  EXPECT_TRUE(AdviceMentions(known.health, "--free-masses"));
  const Judged free = Judge(y, heavy, 0, MassFit::kFree);
  EXPECT_EQ(free.health.verdict, Verdict::kHealthy) << free.health.VerdictReport();
  EXPECT_NEAR(free.calibration.Find("sprung_mass")->value, Sedan().sprung_mass,
              0.05 * Sedan().sprung_mass);
}

// One minute standing: every part's sigma is too wide to tell a 15 % loss at 3 sigma;
// the reasons name the record length that would.
TEST(Verdict, AShortRecordNamesTheLengthItNeeds) {
  const Judged short_record = Judge(Record({}, 60), Sedan());
  EXPECT_EQ(short_record.health.verdict, Verdict::kNoVerdict);
  EXPECT_TRUE(HasReason(short_record.health, "unresolved"));
  EXPECT_TRUE(short_record.calibration.adequacy.adequate());
  bool length = false;
  for (const AdequacyFinding& f : short_record.health.reasons)
    length |= f.message.find("a record of about") != std::string::npos;
  EXPECT_TRUE(length) << short_record.health.VerdictReport();
  EXPECT_TRUE(AdviceMentions(short_record.health, "longer record"));
}

// The front channels swapped left for right: no rigid body moves so.
TEST(Verdict, ChannelsSwappedLeftForRightGetNoVerdict) {
  Eigen::MatrixXd y = Record({}, 300);
  y.row(0).swap(y.row(1));
  const Judged swapped = Judge(y, Sedan());
  EXPECT_EQ(swapped.health.verdict, Verdict::kNoVerdict);
  EXPECT_TRUE(HasReason(swapped.health, "model_mismatch"));
  EXPECT_FALSE(swapped.health.AnyFlagged());
  EXPECT_TRUE(AdviceMentions(swapped.health, "layout"));
}

// Three potholes in a white-road record (the bump road's response, three times over):
// the screen finds each and leaves it out, and the fit gives the clean record's answer
// within its sigma. Whole, the record is not explained by the model.
TEST(Verdict, PotholesAreLeftOutOfTheFit) {
  const Eigen::MatrixXd clean = Record({}, 300);
  SimulationOptions bump;
  bump.duration_s = 8;
  bump.road = ParseRoad("bump", std::nullopt);
  const Eigen::MatrixXd response = SimulatedRecord(Sedan(), CornerLayout(Sedan()), bump);
  Eigen::MatrixXd y = clean;
  const std::vector<int> starts = {5000, 15000, 23000};
  for (int start : starts) y.middleCols(start, response.cols()) += 3 * response;
  const std::vector<std::string> names = CornerLayout(Sedan()).names();
  EXPECT_TRUE(ScreenTransients(clean, 100, names, TransientOptions()).excluded.empty());
  const TransientScreen screen = ScreenTransients(y, 100, names, TransientOptions());
  ASSERT_EQ(screen.excluded.size(), starts.size()) << screen.Report();
  for (size_t k = 0; k < starts.size(); ++k) {
    EXPECT_LE(screen.excluded[k].first, starts[k] + 100);
    EXPECT_GE(screen.excluded[k].end, starts[k] + 400);
    EXPECT_LT(screen.excluded[k].end - screen.excluded[k].first, 1200);
  }
  const Judged reference = Judge(clean, Sedan());
  const Judged screened = Judge(y, Sedan(), 0, MassFit::kFreeAtSpeed, screen);
  EXPECT_TRUE(screened.calibration.adequacy.adequate());
  for (const ParameterEstimate& e : screened.calibration.parameters) {
    const ParameterEstimate* r = reference.calibration.Find(e.name);
    EXPECT_LT(std::abs(e.value - r->value), 1.5 * e.std_dev) << e.name;
  }
  EXPECT_FALSE(Judge(y, Sedan()).calibration.adequacy.adequate());
}

// A calibration built by hand: one part on its lower bound, one not determined, one too
// uncertain, the rest measured.
CalibrationSummary HandMade() {
  CalibrationSummary s;
  s.fitted = Sedan();
  for (Part part : {Part::kSpring, Part::kDamper}) {
    for (Corner c : kAllCorners) {
      ParameterEstimate e;
      e.name = ParameterName(c, part);
      e.nominal = part == Part::kSpring ? Sedan().corner(c).spring_stiffness
                                        : Sedan().corner(c).damper_coefficient;
      e.value = e.nominal;
      e.std_dev = 0.01 * e.nominal;
      e.log_std = 0.01;
      s.parameters.push_back(e);
    }
  }
  s.correlation = Eigen::MatrixXd::Identity(8, 8);
  ParameterEstimate& bound = s.parameters[4];  // FL damper
  bound.value = 0.2 * bound.nominal;
  bound.at_bound = bound.at_lower_bound = true;
  s.parameters[0].determined = false;  // FL spring
  s.parameters[0].std_dev = 2 * s.parameters[0].nominal;
  s.parameters[1].std_dev = 0.08 * s.parameters[1].nominal;  // FR spring
  return s;
}

TEST(Verdict, TheTableMarksEveryValueThatIsNotMeasured) {
  const CalibrationSummary s = HandMade();
  const HealthAssessment h = AssessHealth(s, Sedan(), HealthOptions());
  // The worn damper on its bound is found; the undetermined and unresolved springs are
  // named, and say nothing of the car.
  EXPECT_EQ(h.verdict, Verdict::kFaults);
  EXPECT_TRUE(h.corner(Corner::kFL).damper.flagged);
  EXPECT_TRUE(HasReason(h, "undetermined"));
  EXPECT_TRUE(HasReason(h, "unresolved"));
  const std::string table = h.Report(s);
  const auto row = [&](const char* corner) {
    const size_t at = table.find(std::string("  ") + corner + " ");
    return table.substr(at, table.find('\n', at) - at);
  };
  EXPECT_NE(row("FL").find("not determined"), std::string::npos) << table;
  EXPECT_NE(row("FL").find("<= 258"), std::string::npos) << table;
  EXPECT_NE(row("FL").find("(lower bound)  FLAGGED"), std::string::npos) << table;
  // No sigma beside a value the data did not determine.
  EXPECT_EQ(row("FL").find("19960 ±"), std::string::npos) << table;
  EXPECT_NE(row("FR").find("(unresolved)"), std::string::npos) << table;
  EXPECT_NE(h.VerdictReport().find("Not judged"), std::string::npos);
}

// A fit that fails its adequacy test flags nothing and prints no sigma.
TEST(Verdict, AFitTheDataContradictCarriesNoFlagAndNoSigma) {
  CalibrationSummary s = HandMade();
  s.adequacy.findings.push_back({"model_mismatch", "the model misses"});
  const HealthAssessment h = AssessHealth(s, Sedan(), HealthOptions());
  EXPECT_EQ(h.verdict, Verdict::kNoVerdict);
  EXPECT_FALSE(h.AnyFlagged());
  const std::string table = h.Report(s);
  EXPECT_EQ(table.find("FLAGGED"), std::string::npos) << table;
  EXPECT_EQ(table.find("±"), std::string::npos) << table;
  EXPECT_NE(table.find("(no verdict)"), std::string::npos) << table;
}

// A second minimum the data do not tell from the best one, flagging another part.
TEST(Verdict, AnAmbiguityThatMovesTheFlagsGivesNoVerdict) {
  CalibrationSummary s = HandMade();
  s.parameters[0].determined = true;
  s.parameters[0].std_dev = 0.01 * s.parameters[0].nominal;
  s.parameters[1].std_dev = 0.01 * s.parameters[1].nominal;
  Ambiguity a;
  a.cost = 1;
  for (const ParameterEstimate& e : s.parameters) a.values.push_back(e.value);
  a.values[5] *= 0.5;  // FR damper
  s.ambiguities.push_back(a);
  const HealthAssessment h = AssessHealth(s, Sedan(), HealthOptions());
  EXPECT_EQ(h.verdict, Verdict::kNoVerdict);
  EXPECT_TRUE(HasReason(h, "ambiguous"));
  EXPECT_FALSE(h.AnyFlagged());
  // An ambiguity that flags the same parts changes nothing.
  s.ambiguities[0].values[5] = s.parameters[5].value;
  EXPECT_EQ(AssessHealth(s, Sedan(), HealthOptions()).verdict, Verdict::kFaults);
}

}  // namespace
}  // namespace suspcal
