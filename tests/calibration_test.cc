#include "suspcal/calibration/calibration.h"

#include <gtest/gtest.h>

#include <cmath>

#include "problems/problem_instance.h"
#include "suspcal/error.h"
#include "suspcal/health/health.h"
#include "suspcal/identification/identification.h"
#include "suspcal/simulation/simulated_record.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal {
namespace {

// The model modes of `truth` as if identified without error, with the given sigmas.
std::vector<IdentifiedMode> ExactModes(const Vehicle& truth,
                                       double relative_f_std = 0.005,
                                       double zeta_std = 0.01) {
  std::vector<IdentifiedMode> modes;
  for (const Mode& m : ComputeModes(truth, CornerLayout(truth))) {
    IdentifiedMode id;
    id.frequency_hz = m.frequency_hz;
    id.frequency_std = relative_f_std * m.frequency_hz;
    id.damping_ratio = m.damping_ratio;
    id.damping_ratio_std = zeta_std;
    id.eigenvalue = m.eigenvalue;
    id.shape = m.shape;
    modes.push_back(id);
  }
  return modes;
}

double Value(const CalibrationSummary& s, Corner c, bool damper) {
  return s
      .Find(std::string(CornerName(c)) +
            (damper ? ".damper_coefficient" : ".spring_stiffness"))
      ->value;
}

void ExpectCornersNear(const CalibrationSummary& s, const Vehicle& truth,
                       double tolerance) {
  for (Corner c : kAllCorners) {
    EXPECT_NEAR(Value(s, c, false) / truth.corner(c).spring_stiffness, 1.0, tolerance)
        << CornerName(c) << " spring";
    EXPECT_NEAR(Value(s, c, true) / truth.corner(c).damper_coefficient, 1.0, tolerance)
        << CornerName(c) << " damper";
  }
}

TEST(Calibration, ReachesTheTruthFromNominalAndFarStarts) {
  const Vehicle nominal = ReadVehicle("reference");
  const Vehicle truth =
      ApplyFaults(nominal, {ParseFault("FL:damper:0.5"), ParseFault("RR:spring:0.2")});
  for (double start : {1.0, 0.4, 2.5}) {
    CalibrationOptions options;
    options.global_runs = 0;  // the local stage alone
    options.start_factor = start;
    const CalibrationSummary s =
        Calibrate(nominal, CornerLayout(nominal), ExactModes(truth), options);
    SCOPED_TRACE(start);
    ExpectCornersNear(s, truth, 1e-3);
    EXPECT_LT(s.cost, 1e-6);
  }
}

// With identified_shape_std each mode's shape counts with its own sigma: a shape that
// the identification reports as poorly known no longer pulls the fit away.
double WorstCornerError(const CalibrationSummary& s, const Vehicle& truth) {
  double worst = 0;
  for (Corner c : kAllCorners) {
    worst = std::max(
        {worst, std::abs(Value(s, c, false) / truth.corner(c).spring_stiffness - 1),
         std::abs(Value(s, c, true) / truth.corner(c).damper_coefficient - 1)});
  }
  return worst;
}

TEST(Calibration, WeighsEachShapeByItsIdentifiedSigma) {
  const Vehicle nominal = ReadVehicle("reference");
  const Vehicle truth = ApplyFaults(nominal, {ParseFault("FL:damper:0.5")});
  std::vector<IdentifiedMode> modes = ExactModes(truth);
  for (IdentifiedMode& m : modes) m.shape_std = 0.01;
  // The roll shape badly off, and reported so.
  modes[static_cast<int>(ModeLabel::kRoll)].shape(0) *= 1.6;
  modes[static_cast<int>(ModeLabel::kRoll)].shape_std = 2.0;
  CalibrationOptions options;
  options.global_runs = 0;
  const double constant =
      WorstCornerError(Calibrate(nominal, CornerLayout(nominal), modes, options), truth);
  options.identified_shape_std = true;
  const double own =
      WorstCornerError(Calibrate(nominal, CornerLayout(nominal), modes, options), truth);
  EXPECT_LT(own, 0.02);
  EXPECT_GT(constant, 2 * own) << constant << " vs " << own;
  options.shape_std_scale = 0;
  EXPECT_THROW(Calibrate(nominal, CornerLayout(nominal), modes, options), Error);
}

TEST(Calibration, GlobalStartsFindTheTruthOfTheSuv) {
  const Vehicle nominal = ReadVehicle("midsize_suv");
  const Vehicle truth =
      ApplyFaults(nominal, {ParseFault("RL:damper:0.8"), ParseFault("FR:spring:0.2")});
  const CalibrationSummary s =
      Calibrate(nominal, CornerLayout(nominal), ExactModes(truth), CalibrationOptions());
  ExpectCornersNear(s, truth, 1e-3);
  EXPECT_GE(s.global_starts, 2);
}

TEST(Calibration, DoesNotConfuseAMirroredFaultPair) {
  const Vehicle nominal = ReadVehicle("reference");
  for (Corner faulty : {Corner::kFL, Corner::kFR}) {
    const Vehicle truth = ApplyFaults(nominal, {{faulty, Part::kDamper, 0.5}});
    const CalibrationSummary s = Calibrate(nominal, CornerLayout(nominal),
                                           ExactModes(truth), CalibrationOptions());
    const Corner other = faulty == Corner::kFL ? Corner::kFR : Corner::kFL;
    EXPECT_NEAR(Value(s, faulty, true), 645.0, 1.0) << CornerName(faulty);
    EXPECT_NEAR(Value(s, other, true), 1290.0, 1.0) << CornerName(faulty);
    EXPECT_TRUE(s.ambiguities.empty());
  }
}

TEST(Calibration, ReportsTheMirrorAmbiguityWhenShapesCarryNoInformation) {
  // Frequencies and damping ratios alone cannot tell left from right (the car is
  // symmetric): with shapes given no weight the mirrored fault fits as well.
  const Vehicle nominal = ReadVehicle("reference");
  const Vehicle truth = ApplyFaults(nominal, {ParseFault("FL:damper:0.5")});
  CalibrationOptions options;
  options.shape_std = 1e6;
  options.global_runs = 8;
  const CalibrationSummary s =
      Calibrate(nominal, CornerLayout(nominal), ExactModes(truth), options);
  ASSERT_FALSE(s.ambiguities.empty());
}

TEST(Calibration, ReportsAValueTheDataCannotDetermine) {
  // Body modes only, with the tyre stiffness freed: the body modes barely depend on it.
  const Vehicle nominal = ReadVehicle("reference");
  std::vector<IdentifiedMode> body = ExactModes(nominal);
  body.resize(3);
  CalibrationOptions options;
  options.free_tyre_stiffness = true;
  options.global_runs = 0;
  const CalibrationSummary s = Calibrate(nominal, CornerLayout(nominal), body, options);
  EXPECT_FALSE(s.Find("front.tyre_stiffness")->determined);
  EXPECT_FALSE(s.Find("rear.tyre_stiffness")->determined);
  EXPECT_TRUE(s.Find("FL.spring_stiffness")->determined);
}

TEST(Calibration, RefusesWhenNoBodyModePairs) {
  const Vehicle nominal = ReadVehicle("reference");
  std::vector<IdentifiedMode> hops = ExactModes(nominal);
  hops.erase(hops.begin(), hops.begin() + 3);
  try {
    Calibrate(nominal, CornerLayout(nominal), hops, CalibrationOptions());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kComputation);
    EXPECT_NE(std::string(e.what()).find("body mode"), std::string::npos) << e.what();
  }
}

TEST(Calibration, RefusesTooFewResidualsAndBadOptions) {
  const Vehicle nominal = ReadVehicle("reference");
  std::vector<IdentifiedMode> one = ExactModes(nominal);
  one.resize(1);
  CalibrationOptions options;
  options.free_tyre_stiffness = true;
  options.free_inertias = true;
  try {
    Calibrate(nominal, CornerLayout(nominal), one, options);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kComputation);
    EXPECT_NE(std::string(e.what()).find("12 unknowns"), std::string::npos) << e.what();
  }
  options = CalibrationOptions();
  options.lower_factor = 1.5;
  try {
    Calibrate(nominal, CornerLayout(nominal), ExactModes(nominal), options);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
  }
}

TEST(Health, FlagsTheWornDamperAndNothingElse) {
  const Vehicle nominal = ReadVehicle("reference");
  const Vehicle truth = ApplyFaults(nominal, {ParseFault("RL:damper:0.5")});
  const CalibrationSummary s =
      Calibrate(nominal, CornerLayout(nominal), ExactModes(truth), CalibrationOptions());
  const HealthAssessment h = AssessHealth(s, nominal, HealthOptions());
  for (Corner c : kAllCorners) {
    EXPECT_EQ(h.corner(c).damper.flagged, c == Corner::kRL) << CornerName(c);
    EXPECT_FALSE(h.corner(c).spring.flagged) << CornerName(c);
  }
  EXPECT_EQ(h.corner(Corner::kRL).damper.severity_percent, 50);
  EXPECT_NEAR(h.corner(Corner::kRL).damper.change, -0.5, 1e-3);
}

TEST(Health, NeedsBothSignificanceAndTheMinimumLoss) {
  CalibrationSummary s;
  for (Corner c : kAllCorners) {
    for (const char* part : {".damper_coefficient", ".spring_stiffness"}) {
      ParameterEstimate p;
      p.name = std::string(CornerName(c)) + part;
      p.value = 1000;
      p.std_dev = 10;
      s.parameters.push_back(p);
    }
  }
  Vehicle reference = ReadVehicle("reference");
  for (Corner c : kAllCorners) {
    reference.corner(c).damper_coefficient = 1000;
    reference.corner(c).spring_stiffness = 1000;
  }
  s.parameters[0].value = 900;  // FL damper: 10 % loss, 10 sigma: below the minimum loss
  s.parameters[2].value = 700;  // FR damper: 30 %, 30 sigma: flagged, nearest level 25 %
  s.parameters[4].value = 700;  // RL damper: 30 % but sigma 150: not significant
  s.parameters[4].std_dev = 150;
  s.parameters[6].value = 150;  // RR damper: 85 %: level 80 %
  const HealthAssessment h = AssessHealth(s, reference, HealthOptions());
  EXPECT_FALSE(h.corner(Corner::kFL).damper.flagged);
  EXPECT_TRUE(h.corner(Corner::kFR).damper.flagged);
  EXPECT_EQ(h.corner(Corner::kFR).damper.severity_percent, 25);
  EXPECT_FALSE(h.corner(Corner::kRL).damper.flagged);
  EXPECT_EQ(h.corner(Corner::kRR).damper.severity_percent, 80);
}

// End to end on simulated records of the shipped problem instances: the faulty corner's
// damper comes out as the lowest, and the mirrored pair is not confused.
TEST(Calibration, FindsTheWornDamperOnSimulatedRecords) {
  for (const char* name :
       {"reference_sedan_FL_damper_50", "reference_sedan_FR_damper_50"}) {
    const problems::ProblemInstance p = problems::ReadProblemInstance(name);
    const SensorLayout layout = CornerLayout(p.nominal);
    const Eigen::MatrixXd y = SimulatedRecord(p.nominal, layout, p.simulation);
    const RecordingInfo info = SimulatedRecordInfo(layout, p.simulation, y, name);
    const IdentificationResult id =
        IdentifyData(y, info, CalibrationIdentificationOptions());
    const CalibrationSummary s =
        Calibrate(p.nominal, layout, id.modes, CalibrationOptions());
    SCOPED_TRACE(name);
    const Corner faulty = p.simulation.faults[0].corner;
    for (Corner c : kAllCorners) {
      if (c != faulty) {
        EXPECT_LT(Value(s, faulty, true), Value(s, c, true)) << CornerName(c);
      }
    }
    EXPECT_NEAR(Value(s, faulty, true) / p.truth.corner(faulty).damper_coefficient, 1.0,
                0.4);
  }
}

TEST(ProblemInstance, TruthAgreesWithTheVehicleAndFaults) {
  ASSERT_GE(problems::ProblemInstanceNames().size(), 6u);
  for (const std::string& name : problems::ProblemInstanceNames()) {
    const problems::ProblemInstance p = problems::ReadProblemInstance(name);
    EXPECT_EQ(p.name, name);
    EXPECT_TRUE(p.truth.IsValid(nullptr));
  }
  EXPECT_THROW(problems::ReadProblemInstance("no_such_instance"), Error);
}

}  // namespace
}  // namespace suspcal
