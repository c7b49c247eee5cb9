// The suspcal command line end to end: exit statuses, messages and outputs.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace {

struct Result {
  int status = -1;
  std::string out;
  std::string err;
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

// A directory of this test's own (of its suite's, outside a test): ctest runs the test
// programs in parallel.
std::string Dir() {
  const ::testing::UnitTest& unit = *::testing::UnitTest::GetInstance();
  const std::string dir =
      ::testing::TempDir() + "/suspcal_cli_" +
      (unit.current_test_info() != nullptr ? unit.current_test_info()->name()
                                           : unit.current_test_suite()->name());
  std::system(("mkdir -p " + dir).c_str());
  return dir;
}

Result RunCli(const std::string& args) {
  const std::string out = Dir() + "/cli_out.txt", err = Dir() + "/cli_err.txt";
  const std::string command =
      std::string(SUSPCAL_CLI) + " " + args + " >" + out + " 2>" + err;
  const int raw = std::system(command.c_str());
  Result r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = Slurp(out);
  r.err = Slurp(err);
  return r;
}

std::string WriteFile(const std::string& name, const std::string& text) {
  const std::string path = Dir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Cli, HelpListsCommandsAndOptionsWithUnitsAndDefaults) {
  Result r = RunCli("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("simulate"), std::string::npos);
  EXPECT_NE(r.out.find("modes"), std::string::npos);
  r = RunCli("simulate --help");
  EXPECT_EQ(r.status, 0);
  for (const char* text : {"--duration", "600", "--fs", "Hz", "--fault", "--noise-snr",
                           "dB", "--seed", "--truth", "iso8608"}) {
    EXPECT_NE(r.out.find(text), std::string::npos) << text;
  }
}

TEST(Cli, ModesPrintsTableAndWritesJson) {
  const std::string json = Dir() + "/modes.json";
  std::remove(json.c_str());
  const Result r = RunCli("modes --vehicle reference -o " + json);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("bounce"), std::string::npos);
  EXPECT_NE(r.out.find("hop_RR"), std::string::npos);
  const nlohmann::json doc = nlohmann::json::parse(Slurp(json));
  ASSERT_EQ(doc["modes"].size(), 7u);
  EXPECT_EQ(doc["modes"][0]["label"], "bounce");
  EXPECT_NEAR(doc["modes"][0]["frequency_hz"].get<double>(), 1.0, 0.02);
  EXPECT_EQ(doc["modes"][0]["shape"]["FL"].size(), 2u);
}

TEST(Cli, SimulateWritesRecordingAndTruth) {
  const std::string csv = Dir() + "/rec.csv", truth = Dir() + "/truth.json";
  std::remove(csv.c_str());
  std::remove(truth.c_str());
  const Result r = RunCli(
      "simulate --vehicle reference --duration 2 --fault FL:damper:0.5 "
      "--noise-snr 30 --seed 4 -o " +
      csv + " --truth " + truth);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("Wk-weighted"), std::string::npos);
  std::istringstream lines(Slurp(csv));
  std::string line;
  int comments = 0, rows = 0;
  std::string header;
  while (std::getline(lines, line)) {
    if (line.rfind("#", 0) == 0) {
      ++comments;
    } else if (header.empty()) {
      header = line;
    } else {
      ++rows;
    }
  }
  EXPECT_GT(comments, 0);
  EXPECT_EQ(header, "time,FL,FR,RL,RR");
  EXPECT_EQ(rows, 200);
  const nlohmann::json doc = nlohmann::json::parse(Slurp(truth));
  EXPECT_DOUBLE_EQ(doc["vehicle"]["corners"]["FL"]["damper_coefficient"].get<double>(),
                   645);
  EXPECT_DOUBLE_EQ(
      doc["nominal_vehicle"]["corners"]["FL"]["damper_coefficient"].get<double>(), 1290);
  EXPECT_EQ(doc["modes"].size(), 7u);
  EXPECT_EQ(doc["faults"][0]["part"], "damper");
}

TEST(Cli, InvalidVehicleFieldIsRefusedByNameAndNothingIsWritten) {
  std::string text = Slurp(std::string(SUSPCAL_DATA) + "/vehicles/reference_sedan.json");
  const std::string key = "\"sprung_mass\": 1460";
  text.replace(text.find(key), key.size(), "\"sprung_mass\": -5");
  const std::string vehicle = WriteFile("bad_vehicle.json", text);
  const std::string csv = Dir() + "/never.csv";
  std::remove(csv.c_str());
  Result r = RunCli("simulate --vehicle " + vehicle + " --duration 1 -o " + csv);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bad_vehicle.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("sprung_mass must be > 0, got -5"), std::string::npos) << r.err;
  EXPECT_FALSE(Exists(csv));
  r = RunCli("modes --vehicle " + vehicle + " -o " + Dir() + "/never.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_FALSE(Exists(Dir() + "/never.json"));
}

TEST(Cli, BadOptionsAreBadInput) {
  const std::string csv = Dir() + "/never2.csv";
  for (const char* args :
       {"simulate --fault FL:wheel:0.5 -o ", "simulate --road gravel -o ",
        "simulate --duration -3 -o ", "simulate --fs abc -o ",
        "simulate --road iso8608:C --speed 0 -o ", "simulate --vehicle nosuchcar -o "}) {
    SCOPED_TRACE(args);
    const Result r = RunCli(args + csv);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_FALSE(r.err.empty());
    EXPECT_FALSE(Exists(csv));
  }
  EXPECT_EQ(RunCli("simulate").status, 2);  // -o is required
  EXPECT_EQ(RunCli("").status, 2);          // a subcommand is required
}

TEST(Cli, UnwritableTruthLeavesNoRecording) {
  const std::string csv = Dir() + "/never3.csv";
  std::remove(csv.c_str());
  const Result r =
      RunCli("simulate --duration 1 -o " + csv + " --truth /nonexistent/t.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("/nonexistent/t.json"), std::string::npos);
  EXPECT_FALSE(Exists(csv));
}

}  // namespace

namespace {

TEST(Cli, IdentifyPrintsModesAndWritesJson) {
  const std::string csv = Dir() + "/rec.csv", json = Dir() + "/modes.json";
  ASSERT_EQ(RunCli("simulate --duration 120 --noise-snr 30 -o " + csv).status, 0);
  const Result r = RunCli("identify " + csv + " --vehicle reference -o " + json +
                          " --stabilization " + Dir() + "/stab.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("bounce"), std::string::npos) << r.out;
  const nlohmann::json doc = nlohmann::json::parse(Slurp(json));
  EXPECT_GE(doc["modes"].size(), 1u);
  EXPECT_EQ(doc["block_rows"], 50);
  EXPECT_EQ(doc["bands"][0]["first_lag"], 1);
  // Two minutes hold 10 Welch segments: too few for the refinement, which says so.
  EXPECT_FALSE(doc["refinement"]["refined"].get<bool>());
  EXPECT_NE(doc["refinement"]["message"].get<std::string>().find("segments"),
            std::string::npos);
  EXPECT_NE(r.out.find("not refined"), std::string::npos) << r.out;
  // The hop band's 5.12 s segments are enough: 46.
  EXPECT_TRUE(doc["hop_refinement"]["refined"].get<bool>()) << r.out;
  EXPECT_EQ(doc["hop_refinement"]["band_low_hz"], 5);
  EXPECT_NE(r.out.find("refined 5-20 Hz"), std::string::npos) << r.out;
  EXPECT_TRUE(Exists(Dir() + "/stab.csv"));
  // One iteration a round stops the hop band's fit short, and the line says how to go on.
  const Result short_fit =
      RunCli("identify " + csv + " --vehicle reference --refine-iterations 1 -o " + json);
  ASSERT_EQ(short_fit.status, 0) << short_fit.err;
  EXPECT_FALSE(
      nlohmann::json::parse(Slurp(json))["hop_refinement"]["converged"].get<bool>());
  EXPECT_NE(short_fit.out.find("NOT CONVERGED"), std::string::npos) << short_fit.out;
  EXPECT_NE(short_fit.out.find("--refine-projected"), std::string::npos) << short_fit.out;
  // At 15 m/s the sedan's rear wheels follow after 2.814 / 15 = 0.188 s, 9.4 samples
  // at 50 Hz: the SSI starts at lag 11.
  const Result moving =
      RunCli("identify " + csv + " --vehicle reference --speed 15 -o " + json);
  ASSERT_EQ(moving.status, 0) << moving.err;
  EXPECT_NE(moving.out.find("from lag 11"), std::string::npos) << moving.out;
  EXPECT_EQ(nlohmann::json::parse(Slurp(json))["bands"][0]["first_lag"], 11);
  EXPECT_EQ(RunCli("identify " + csv + " --input-delay 0.1876").status, 0);
}

TEST(Cli, ReadsALoggersFileAndAMatlabFile) {
  // Integer ms stamps with jitter, a lost stretch, milli-g with gravity: as loggers write.
  const std::string logged = Dir() + "/logged.csv", json = Dir() + "/modes.json";
  std::remove(json.c_str());
  ASSERT_EQ(RunCli("simulate --duration 120 --noise-snr 30 --clock-jitter 0.0009 --gaps "
                   "1:0.053 --units mg --time-unit ms --gravity -o " +
                   logged)
                .status,
            0);
  EXPECT_NE(Slurp(logged).find("time_ms,FL,FR,RL,RR\n0,"), std::string::npos);
  // Read as m/s², the milli-g numbers are no car body's: the message gives the unit.
  Result r = RunCli("identify " + logged + " -o " + json);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("channel FL read in m/s2"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--units mg"), std::string::npos) << r.err;
  EXPECT_FALSE(Exists(json));
  r = RunCli("identify " + logged + " --units mg -o " + json);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("resampled at 100 Hz"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Gap of 0.0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(1 g: the axis is vertical)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("12000 samples at 100 Hz"), std::string::npos) << r.out;
  const nlohmann::json doc = nlohmann::json::parse(Slurp(json));
  EXPECT_TRUE(doc["record"]["clock"]["resampled"].get<bool>());
  EXPECT_EQ(doc["record"]["clock"]["gaps"].size(), 1u);
  EXPECT_EQ(doc["record"]["channels"][0]["unit"], "mg");
  EXPECT_NEAR(doc["record"]["channels"][0]["offset"].get<double>(), 9.80665, 0.01);
  // The stamps' unit contradicted; an unknown unit.
  r = RunCli("identify " + logged + " --units mg --time-unit s -o " + json + "x");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--time-unit s contradicts"), std::string::npos) << r.err;
  EXPECT_EQ(RunCli("identify " + logged + " --units furlongs").status, 2);
  // A speed column gives identify the wheelbase delay (2.814 / 15 s: from lag 11 at
  // 50 Hz), and a --speed that contradicts it is refused.
  const std::string road = Dir() + "/road.csv";
  ASSERT_EQ(RunCli("simulate --duration 120 --road iso8608:C --speed 15 --speed-column -o " +
                   road)
                .status,
            0);
  r = RunCli("identify " + road + " --vehicle reference -o " + json);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("Speed column speed: 15 m/s median"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("from lag 11"), std::string::npos) << r.out;
  r = RunCli("identify " + road + " --vehicle reference --speed 5 -o " + json);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--speed 5 m/s disagrees with the speed column"), std::string::npos)
      << r.err;
  // A speed ramp's column varies too much for one speed; a ramp needs a random road.
  const std::string ramp = Dir() + "/ramp.csv";
  r = RunCli("simulate --duration 60 --road iso8608:C --speed-ramp 10:20 --speed-column -o " +
             ramp);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("iso8608:C @ 10-20 m/s (mean 15)"), std::string::npos) << r.out;
  r = RunCli("identify " + ramp + " --vehicle reference");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("calibrate it, which fits each stretch"), std::string::npos) << r.err;
  // Calibrate cuts it into stretches of steady speed; a minute's are each too short for
  // two Welch segments.
  r = RunCli("calibrate " + ramp + " --vehicle reference");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("no stretch of steady speed"), std::string::npos) << r.err;
  r = RunCli("simulate --duration 60 --speed-ramp 10:20 -o " + ramp + "x");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--road iso8608"), std::string::npos) << r.err;
  // A MATLAB file reads as its CSV does.
  const std::string mat = Dir() + "/rec.mat";
  ASSERT_EQ(RunCli("simulate --duration 120 --noise-snr 30 -o " + mat).status, 0);
  r = RunCli("identify " + mat + " -o " + json);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("12000 samples at 100 Hz"), std::string::npos) << r.out;
}

TEST(Cli, IdentifyRefusesBadRecordingsByName) {
  const std::string ragged =
      WriteFile("ragged.csv", "time,FL,FR,RL,RR\n0,1,2,3,4\n0.01,1,2\n");
  Result r = RunCli("identify " + ragged + " -o " + Dir() + "/never.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("ragged.csv:3"), std::string::npos) << r.err;
  EXPECT_FALSE(Exists(Dir() + "/never.json"));
  r = RunCli("identify " + Dir() + "/missing.csv");
  EXPECT_EQ(r.status, 2);
  r = RunCli("identify " + ragged + " --band 0.5x:20");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--band"), std::string::npos) << r.err;
  r = RunCli("identify " + ragged + " --hop-band 5:20x");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--hop-band"), std::string::npos) << r.err;
  r = RunCli("identify " + ragged + " --hop-band 20:5");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("band 20-5 Hz"), std::string::npos) << r.err;
  r = RunCli("identify " + ragged + " --method magic");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--method"), std::string::npos);
  r = RunCli("identify " + ragged + " --speed 15");  // no vehicle: no wheelbase
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--speed needs --vehicle"), std::string::npos) << r.err;
  for (const char* speed : {"-3", "inf", "nan"}) {
    r = RunCli("identify " + ragged + " --vehicle reference --speed " + speed);
    EXPECT_EQ(r.status, 2) << speed;
    EXPECT_NE(r.err.find("--speed"), std::string::npos) << r.err;
  }
  r = RunCli("identify " + ragged + " --input-delay -1");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("input delay"), std::string::npos) << r.err;
  r = RunCli("identify " + ragged + " --refine-two-tracks");  // standing: no delay terms
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("two tracks"), std::string::npos) << r.err;
  r = RunCli("identify " + ragged + " --input-delay 0.2 --refine-two-tracks " +
             "--refine-projected");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("not with variable projection"), std::string::npos) << r.err;
  for (const char* iterations : {"0", "-5", "many"}) {
    r = RunCli("identify " + ragged + " --refine-iterations " + iterations);
    EXPECT_EQ(r.status, 2) << iterations;
    EXPECT_NE(r.err.find("--refine-iterations"), std::string::npos) << r.err;
  }
  r = RunCli("identify " + ragged + " --refine-below 30");  // beyond the 20 Hz band
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("refined band"), std::string::npos) << r.err;
  const std::string csv = Dir() + "/short.csv";
  ASSERT_EQ(RunCli("simulate --duration 30 -o " + csv).status, 0);
  r = RunCli("identify " + csv);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("too short"), std::string::npos) << r.err;
}

}  // namespace

TEST(Cli, CalibratePrintsTheCornerTableAndWritesJson) {
  const std::string csv = Dir() + "/fl50.csv", json = Dir() + "/calib.json",
                    fitted = Dir() + "/fitted_car.json";
  ASSERT_EQ(
      RunCli("simulate --duration 600 --noise-snr 30 --fault FL:damper:0.5 -o " + csv)
          .status,
      0);
  const Result r = RunCli("calibrate " + csv + " --vehicle reference -o " + json +
                          " --write-vehicle " + fitted);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(RunCli("calibrate " + csv + " --vehicle reference --shape-std-from-data 0.6")
                .status,
            0);
  EXPECT_EQ(
      RunCli("calibrate " + csv + " --vehicle reference --shape-std-from-data 0").status,
      2);
  const Result modal = RunCli("calibrate " + csv + " --vehicle reference --fit modal");
  EXPECT_EQ(modal.status, 0) << modal.err;
  EXPECT_NE(modal.out.find("Fit: cost"), std::string::npos) << modal.out;
  for (const char* text :
       {"spring k [N/m]", "damper c [N s/m]", "FL", "RR", "bounce", "Fit (spectral)"}) {
    EXPECT_NE(r.out.find(text), std::string::npos) << text << "\n" << r.out;
  }
  const nlohmann::json doc = nlohmann::json::parse(Slurp(json));
  for (const char* corner : {"FL", "FR", "RL", "RR"}) {
    for (const char* field : {"spring_stiffness", "spring_stiffness_std",
                              "damper_coefficient", "damper_coefficient_std"}) {
      EXPECT_TRUE(doc["corners"][corner][field].is_number()) << corner << "." << field;
    }
    for (const char* part : {"damper", "spring"}) {
      EXPECT_TRUE(doc["health"][corner][part]["change"].is_number());
      EXPECT_TRUE(doc["health"][corner][part]["flagged"].is_boolean());
    }
  }
  EXPECT_GE(doc["modes"].size(), 3u);
  for (const char* field : {"cost", "iterations", "termination", "global_starts"}) {
    EXPECT_TRUE(doc["fit"].contains(field)) << field;
  }
  EXPECT_TRUE(doc["fit"]["ambiguities"].is_array());
  EXPECT_EQ(doc["fit"]["method"], "spectral");
  // The worn damper is the lowest of the four.
  const double fl = doc["corners"]["FL"]["damper_coefficient"];
  for (const char* corner : {"FR", "RL", "RR"}) {
    EXPECT_LT(fl, doc["corners"][corner]["damper_coefficient"].get<double>()) << corner;
  }
  // The fitted vehicle file holds the calibration's values, and monitor reads it.
  const nlohmann::json car = nlohmann::json::parse(Slurp(fitted));
  for (const char* corner : {"FL", "FR", "RL", "RR"}) {
    for (const char* field : {"spring_stiffness", "damper_coefficient"}) {
      EXPECT_DOUBLE_EQ(car["corners"][corner][field].get<double>(),
                       doc["corners"][corner][field].get<double>())
          << corner << "." << field;
    }
  }
  const Result located = RunCli("monitor --reference " + csv + " " + csv + " --vehicle " +
                                fitted + " -o " + Dir() + "/self.json");
  EXPECT_EQ(located.status, 0) << located.err;
  EXPECT_EQ(
      RunCli("calibrate " + csv + " --vehicle reference --fit modal --write-vehicle " +
             Dir() + "/no_such_dir/car.json")
          .status,
      2);
}

// At speed the spectral fit frees the masses unless told they are known.
TEST(Cli, CalibrateAtSpeedFreesTheMassesByDefault) {
  const std::string csv = Dir() + "/iso.csv", json = Dir() + "/iso.json";
  ASSERT_EQ(
      RunCli("simulate --road iso8608:C --duration 120 --noise-snr 30 -o " + csv).status,
      0);
  const auto parameter_names = [&](const std::string& options) {
    const Result r = RunCli("calibrate " + csv + " --vehicle reference --speed 15 " +
                            options + " -o " + json);
    EXPECT_EQ(r.status, 0) << r.err;
    std::vector<std::string> names;
    if (r.status != 0) return names;
    const nlohmann::json doc = nlohmann::json::parse(Slurp(json));
    for (const auto& p : doc["parameters"]) names.push_back(p["name"]);
    return names;
  };
  const std::vector<std::string> freed = parameter_names("");
  EXPECT_EQ(freed.size(), 15u);
  EXPECT_NE(std::find(freed.begin(), freed.end(), "sprung_mass"), freed.end());
  EXPECT_EQ(parameter_names("--known-masses").size(), 8u);
  const Result both =
      RunCli("calibrate " + csv + " --vehicle reference --free-masses --known-masses");
  EXPECT_EQ(both.status, 2);
  EXPECT_NE(both.err.find("--known-masses"), std::string::npos) << both.err;
}

// Without --speed or a speed column, calibrate finds the road's delay in the record,
// fits it with the springs and dampers and writes it; --speed 0 asserts standing.
TEST(Cli, CalibrateFindsTheRoadDelayWithoutASpeed) {
  const std::string csv = Dir() + "/delay.csv", json = Dir() + "/delay.json";
  ASSERT_EQ(RunCli("simulate --road iso8608:C --speed 12 --duration 120 --noise-snr 30 "
                   "--fault FR:spring:0.25 -o " + csv)
                .status,
            0);
  const Result found = RunCli("calibrate " + csv + " --vehicle reference -o " + json);
  EXPECT_EQ(found.status, 0) << found.out << found.err;
  EXPECT_NE(found.out.find("No speed given: road delay from the record"), std::string::npos)
      << found.out;
  EXPECT_NE(found.out.find("road_delay"), std::string::npos) << found.out;
  EXPECT_NE(found.out.find("Verdict: faults: FR spring"), std::string::npos) << found.out;
  const nlohmann::json doc = nlohmann::json::parse(Slurp(json));
  const double truth = 2.814 / 12;
  EXPECT_TRUE(doc["road"]["search"]["found"].get<bool>());
  EXPECT_NEAR(doc["road"]["fitted_delay_s"].get<double>(), truth, 1e-3 * truth);
  EXPECT_GT(doc["road"]["fitted_delay_std_s"].get<double>(), 0);
  const Result standing = RunCli("calibrate " + csv + " --vehicle reference --speed 0");
  EXPECT_EQ(standing.out.find("No speed given"), std::string::npos) << standing.out;
  EXPECT_EQ(standing.out.find("road_delay"), std::string::npos) << standing.out;
}

TEST(Cli, CalibrateWithoutBodyModesGivesNoVerdict) {
  // Two pure tones in a little noise: SSI finds no physical mode, so no modal fit can be
  // made.
  std::string text = "time,FL,FR,RL,RR\n";
  unsigned state = 1;
  auto noise = [&] {
    state = state * 1103515245u + 12345u;
    return 1e-3 * (static_cast<double>(state >> 8) / (1u << 24) - 0.5);
  };
  for (int k = 0; k < 12000; ++k) {
    const double t = k / 100.0;
    text += std::to_string(t);
    for (int c = 0; c < 4; ++c) {
      text += "," + std::to_string(std::sin(2 * M_PI * 3.1 * t + c) +
                                   0.5 * std::sin(2 * M_PI * 7.3 * t) + noise());
    }
    text += "\n";
  }
  const std::string csv = WriteFile("tones.csv", text), json = Dir() + "/never.json";
  const Result r = RunCli("calibrate " + csv + " --vehicle reference -o " + json);
  // The modal fit finds no body mode; the spectral fit from the nominal values finds
  // that the model misses the record: no verdict, its own exit status, nothing flagged.
  EXPECT_EQ(r.status, 3) << r.out << r.err;
  EXPECT_NE(r.out.find("body mode"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Verdict: none"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("FLAGGED"), std::string::npos) << r.out;
  EXPECT_EQ(nlohmann::json::parse(Slurp(json))["verdict"], "no_verdict");
  const Result modal = RunCli("calibrate " + csv + " --vehicle reference --fit modal");
  EXPECT_EQ(modal.status, 1);
  EXPECT_NE(modal.err.find("body mode"), std::string::npos) << modal.err;
}

TEST(Cli, CalibrateRefusesBadInputByName) {
  const std::string csv = Dir() + "/short.csv", json = Dir() + "/never.json";
  ASSERT_EQ(RunCli("simulate --duration 60 -o " + csv).status, 0);
  EXPECT_EQ(RunCli("calibrate " + csv).status, 2);  // --vehicle is required
  Result r = RunCli("calibrate " + csv + " --vehicle reference --lower 2 -o " + json);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bounds"), std::string::npos) << r.err;
  r = RunCli("calibrate " + Dir() + "/missing.csv --vehicle reference -o " + json);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("missing.csv"), std::string::npos) << r.err;
  r = RunCli("calibrate " + csv + " --vehicle reference --min-loss 1.5 -o " + json);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("min_loss"), std::string::npos) << r.err;
  r = RunCli("calibrate " + csv + " --vehicle reference --fit least -o " + json);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--fit"), std::string::npos) << r.err;
  r = RunCli("calibrate " + csv + " --vehicle reference --fit modal --free-masses -o " +
             json);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--fit spectral"), std::string::npos) << r.err;
  r = RunCli("calibrate " + csv + " --vehicle reference --free-inertias -o " + json);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--fit modal"), std::string::npos) << r.err;
  r = RunCli("calibrate " + csv + " --vehicle reference --segment 50 -o " + json);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("short.csv"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("segments"), std::string::npos) << r.err;
  EXPECT_FALSE(Exists(json));
}

TEST(Cli, SimulateProblemReproducesTheShippedRecording) {
  const std::string csv = Dir() + "/again.csv";
  ASSERT_EQ(RunCli("simulate --problem reference_sedan_FL_damper_50 -o " + csv).status,
            0);
  EXPECT_TRUE(Slurp(csv) == Slurp(std::string(SUSPCAL_DATA) +
                                  "/recordings/reference_sedan_FL_damper_50.csv"));
  const Result r =
      RunCli("simulate --problem reference_sedan_FL_damper_50 --seed 2 -o " + csv);
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(RunCli("simulate --problem no_such_problem -o " + csv).status, 2);
}

TEST(Cli, FleetBaselineAndCalibrateAgainstIt) {
  const std::string fleet = Dir() + "/fleet";
  Result r = RunCli(
      "fleet --vehicle reference --count 12 --duration 300 --noise-snr 30 "
      "--false-alarm 0.1 -o " +
      fleet);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("Baseline of reference_sedan"), std::string::npos) << r.out;
  EXPECT_EQ(r.err.find('#'),
            std::string::npos);  // no progress bar when not on a terminal
  const nlohmann::json baseline = nlohmann::json::parse(Slurp(fleet + "/baseline.json"));
  EXPECT_EQ(baseline["vehicle"], "reference_sedan");
  EXPECT_TRUE(baseline["corners"]["RL"]["damper"]["median"].is_number());

  // The same baseline again from the calibration files.
  std::string files;
  for (int k = 1; k <= 12; ++k)
    files += " " + fleet + "/vehicle_" + (k < 10 ? "000" : "00") + std::to_string(k) +
             ".calibration.json";
  const std::string again = Dir() + "/again.json";
  r = RunCli("baseline" + files + " --false-alarm 0.1 -o " + again);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(Slurp(again))["corners"], baseline["corners"]);

  r = RunCli(
      "calibrate " + std::string(SUSPCAL_DATA) +
      "/recordings/reference_sedan_FL_damper_50.csv --vehicle reference --baseline " +
      fleet + "/baseline.json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("fleet baseline"), std::string::npos) << r.out;
  // A baseline of another model is refused before any work.
  r = RunCli(
      "calibrate " + std::string(SUSPCAL_DATA) +
      "/recordings/reference_sedan_FL_damper_50.csv --vehicle midsize_suv --baseline " +
      fleet + "/baseline.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("baseline of reference_sedan"), std::string::npos) << r.err;

  // Rerun with --joint: the calibrations are reused, the joint fit added.
  r = RunCli(
      "fleet --vehicle reference --count 12 --duration 300 --noise-snr 30 "
      "--false-alarm 0.1 --joint -o " +
      fleet);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("12 already done"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Joint fit of 12 vehicles"), std::string::npos) << r.out;
  const nlohmann::json joint = nlohmann::json::parse(Slurp(fleet + "/joint.json"));
  EXPECT_EQ(joint["vehicles"], 12);
  EXPECT_EQ(joint["parameters"], 13 * 8);
  EXPECT_GT(joint["fleet"]["FL.damper_coefficient"]["mean"].get<double>(), 0);
  const nlohmann::json one =
      nlohmann::json::parse(Slurp(fleet + "/vehicle_0001.joint.json"));
  EXPECT_TRUE(one["corners"]["RR"]["damper_coefficient"].is_number());

  // The same from the files with suspcal joint, into another folder.
  r = RunCli("joint --vehicle reference" + files + " -o " + Dir() + "/joint");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(Slurp(Dir() + "/joint/joint.json"))["fleet"],
            joint["fleet"]);
  EXPECT_EQ(Slurp(Dir() + "/joint/vehicle_0001.joint.json"),
            Slurp(fleet + "/vehicle_0001.joint.json"));
  // Too few calibrations, or another model's, are refused by name.
  r = RunCli("joint --vehicle reference " + fleet + "/vehicle_0001.calibration.json " +
             fleet + "/vehicle_0002.calibration.json -o " + Dir() + "/never");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("at least 3 calibrations"), std::string::npos) << r.err;
  r = RunCli("joint --vehicle midsize_suv" + files + " -o " + Dir() + "/never");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(
      r.err.find("vehicle_0001.calibration.json is a calibration of reference_sedan"),
      std::string::npos)
      << r.err;
}

TEST(Cli, BaselineRefusesBadCalibrationsByName) {
  const std::string bad = WriteFile("bad.json", R"({"vehicle": "reference_sedan"})");
  Result r = RunCli("baseline " + bad + " -o " + Dir() + "/never.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("corners"), std::string::npos) << r.err;
  EXPECT_FALSE(Exists(Dir() + "/never.json"));
  r = RunCli("fleet --vehicle reference --count 0 -o " + Dir() + "/f");
  EXPECT_EQ(r.status, 2);
  const std::string spread =
      WriteFile("spread.json", R"({"spring": 0.05, "dampers": 0.1})");
  r = RunCli("fleet --vehicle reference --spread " + spread + " -o " + Dir() + "/f");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("dampers"), std::string::npos) << r.err;
}

// The monitor's records, simulated once for the suite: a healthy reference, another
// healthy record and one with its FL damper 80 % worn, and the worn record's test with
// the vehicle's location (sensitivity test, losses).
class CliMonitor : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ref_ = Dir() + "/ref.csv";
    same_ = Dir() + "/same.csv";
    worn_ = Dir() + "/worn.csv";
    ASSERT_EQ(RunCli("simulate --noise-snr 30 --seed 1 -o " + ref_).status, 0);
    ASSERT_EQ(RunCli("simulate --noise-snr 30 --seed 2 -o " + same_).status, 0);
    ASSERT_EQ(RunCli("simulate --noise-snr 30 --seed 2 --fault FL:damper:0.8 -o " + worn_)
                  .status,
              0);
    const std::string json = Dir() + "/located.json";
    located_run_ = RunCli("monitor --reference " + ref_ + " " + worn_ +
                          " --vehicle reference -o " + json);
    ASSERT_EQ(located_run_.status, 0) << located_run_.err;
    located_ = nlohmann::json::parse(Slurp(json));
  }

  static std::string ref_, same_, worn_;
  static Result located_run_;
  static nlohmann::json located_;
};

std::string CliMonitor::ref_, CliMonitor::same_, CliMonitor::worn_;
Result CliMonitor::located_run_;
nlohmann::json CliMonitor::located_;

// A record too short for the test's settings: the message gives the length they need
// and the options that shorten it; impossible settings name their options.
TEST_F(CliMonitor, SaysHowLongARecordItNeeds) {
  const std::string short_record = Dir() + "/short.csv";
  ASSERT_EQ(RunCli("simulate --duration 30 --seed 3 -o " + short_record).status, 0);
  const Result r = RunCli("monitor --reference " + short_record + " " + same_);
  EXPECT_EQ(r.status, 2);
  for (const char* text : {"too short", "--blocks", "--block-rows", " s."})
    EXPECT_NE(r.err.find(text), std::string::npos) << text << ": " << r.err;
  const Result bad =
      RunCli("monitor --reference " + ref_ + " " + same_ + " --order 10 --blocks 20");
  EXPECT_EQ(bad.status, 2);
  for (const char* text : {"--order", "--null-vectors", "--blocks"})
    EXPECT_NE(bad.err.find(text), std::string::npos) << text << ": " << bad.err;
}

TEST_F(CliMonitor, FindsNoChangeInAHealthyRecord) {
  const std::string json = Dir() + "/monitor.json";
  const Result r = RunCli("monitor --reference " + ref_ + " " + same_ + " -o " + json);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("no alarm"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("bootstrap covariance"), std::string::npos) << r.out;
  const nlohmann::json doc = nlohmann::json::parse(Slurp(json));
  for (const char* field :
       {"chi2", "dof", "covariance_dof", "p_value", "threshold", "alarm"}) {
    EXPECT_TRUE(doc.contains(field)) << field;
  }
  EXPECT_FALSE(doc["alarm"].get<bool>());
}

TEST_F(CliMonitor, PointsToTheWornDamper) {
  const Result& r = located_run_;
  EXPECT_NE(r.out.find("ALARM"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("The change points to FL.damper_coefficient"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("Directional alarm"), std::string::npos) << r.out;
  EXPECT_EQ(located_["points_to"], "FL.damper_coefficient");
  EXPECT_TRUE(located_["directional_alarm"].get<bool>());
  EXPECT_LT(located_["directional_threshold"].get<double>(),
            located_["sensitivity"][0]["chi2"].get<double>());
  ASSERT_EQ(located_["sensitivity"].size(), 8u);
  EXPECT_LT(located_["sensitivity"][0]["change"].get<double>(), 0);
  EXPECT_EQ(located_["location_test"], "sensitivity");
  EXPECT_EQ(located_["directional_side"], "loss");
  EXPECT_FALSE(located_["sensitivity"][0].contains("separability"));
}

// The min-max test names the same part, each part with its separability.
TEST_F(CliMonitor, MinMaxTestGivesEachPartsSeparability) {
  const std::string json = Dir() + "/monitor.json";
  const Result r = RunCli("monitor --reference " + ref_ + " " + worn_ +
                          " --vehicle reference --location-test min-max -o " + json);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("others free"), std::string::npos) << r.out;
  const nlohmann::json min_max = nlohmann::json::parse(Slurp(json));
  EXPECT_EQ(min_max["location_test"], "min-max");
  EXPECT_EQ(min_max["points_to"], "FL.damper_coefficient");
  ASSERT_EQ(min_max["sensitivity"].size(), 8u);
  for (const auto& part : min_max["sensitivity"]) {
    EXPECT_GT(part["separability"].get<double>(), 0);
    EXPECT_LE(part["separability"].get<double>(), 1);
  }
}

// The directional alarm for a loss or a gain: a higher threshold (eq. 9.15b).
TEST_F(CliMonitor, LooksForGainsTooOnRequest) {
  const std::string json = Dir() + "/monitor.json";
  const Result r = RunCli("monitor --reference " + ref_ + " " + worn_ +
                          " --vehicle reference --directional either -o " + json);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json either = nlohmann::json::parse(Slurp(json));
  EXPECT_EQ(either["directional_side"], "either");
  EXPECT_GT(either["directional_threshold"].get<double>(),
            located_["directional_threshold"].get<double>());
  EXPECT_EQ(either["points_to"], "FL.damper_coefficient");
}

// Two orders (eq. 9.16): each test at the joint rate, the verdict over both; their
// references as one file give the same tests and fix the orders.
TEST_F(CliMonitor, TestsAtSeveralOrders) {
  const std::string json = Dir() + "/monitor.json";
  Result r = RunCli("monitor --reference " + ref_ + " " + worn_ +
                    " --vehicle reference --orders 6,8 -o " + json);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("Joint verdict of the 2 orders"), std::string::npos) << r.out;
  const nlohmann::json joint = nlohmann::json::parse(Slurp(json));
  ASSERT_EQ(joint["tests"].size(), 2u);
  EXPECT_EQ(joint["tests"][0]["order"], 6);
  EXPECT_EQ(joint["tests"][1]["order"], 8);
  EXPECT_EQ(joint["tests"][0]["chi2"], located_["chi2"]);  // order 6 is the body band's
  EXPECT_TRUE(joint["alarm"].get<bool>());
  EXPECT_EQ(joint["points_to"], "FL.damper_coefficient");
  const std::string refs_file = Dir() + "/refs.json";
  r = RunCli("monitor --reference " + ref_ + " " + worn_ +
             " --vehicle reference --orders 6,8 --save-reference " + refs_file);
  ASSERT_EQ(r.status, 0) << r.err;
  const Result from_file =
      RunCli("monitor --reference " + refs_file + " " + worn_ + " --vehicle reference");
  ASSERT_EQ(from_file.status, 0) << from_file.err;
  // The same text, the reference's name and the record's speed search apart (the
  // first run searched both records before writing the reference).
  std::string from_file_out = from_file.out;
  ASSERT_EQ(from_file_out.rfind("No speed given for " + worn_, 0), 0u) << from_file_out;
  from_file_out.erase(0, from_file_out.find('\n') + 1);
  for (size_t at; (at = from_file_out.find(refs_file)) != std::string::npos;)
    from_file_out.replace(at, refs_file.size(), ref_);
  EXPECT_EQ(from_file_out, r.out.substr(r.out.find('\n', r.out.find("wrote")) + 1));
  r = RunCli("monitor --reference " + refs_file + " " + worn_ + " --orders 6,8");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--order"), std::string::npos) << r.err;
}

// A reference file, written alone, gives the same test as the recording; the analysis
// is the file's, so options that would change it (the order, the covariance's method or
// replicates, eq. 9.4 or 9.4b) are refused over it.
TEST_F(CliMonitor, AReferenceFileGivesTheSameTest) {
  const std::string ref_file = Dir() + "/ref.json";
  Result r = RunCli("monitor --reference " + ref_ + " --save-reference " + ref_file);
  ASSERT_EQ(r.status, 0) << r.err;
  const Result from_csv = RunCli("monitor --reference " + ref_ + " " + worn_);
  const Result from_file = RunCli("monitor --reference " + ref_file + " " + worn_);
  ASSERT_EQ(from_file.status, 0) << from_file.err;
  EXPECT_EQ(from_file.out.substr(from_file.out.find("chi2")),
            from_csv.out.substr(from_csv.out.find("chi2")));
  for (const char* flag :
       {"--order 4", "--covariance first-order", "--bootstrap-replicates 200"}) {
    r = RunCli(std::string("monitor ") + flag + " --reference " + ref_file + " " + worn_);
    EXPECT_EQ(r.status, 2) << flag;
    EXPECT_NE(r.err.find("fixes the analysis"), std::string::npos) << r.err;
  }
}

// The ride band: its preset's order and its sensitivity test, an order given over it;
// the covariance's method named in the output.
TEST_F(CliMonitor, TestsTheRideBand) {
  Result r =
      RunCli("monitor --band ride --vehicle reference --reference " + ref_ + " " + worn_);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("order 8"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ALARM"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("The change points to FL.damper_coefficient"), std::string::npos)
      << r.out;
  r = RunCli("monitor --band ride --order 6 --reference " + ref_ + " " + same_);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("order 6"), std::string::npos) << r.out;
  r = RunCli("monitor --covariance first-order --reference " + ref_ + " " + same_);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("first-order covariance"), std::string::npos) << r.out;
}

// Bad options and files are refused by name before any analysis (short records do).
TEST(Cli, MonitorRefusesBadInputByName) {
  const std::string ref = Dir() + "/ref.csv", same = Dir() + "/same.csv",
                    short_ref = Dir() + "/short.csv";
  ASSERT_EQ(RunCli("simulate --duration 100 --seed 1 -o " + ref).status, 0);
  ASSERT_EQ(RunCli("simulate --duration 100 --seed 2 -o " + same).status, 0);
  ASSERT_EQ(RunCli("simulate --duration 60 -o " + short_ref).status, 0);
  const std::string both = ref + " " + same;
  const std::vector<std::pair<std::string, std::string>> refused = {
      {"--reference " + both + " --vehicle reference --location-test glr",
       "--location-test"},
      {"--reference " + both + " --vehicle reference --directional up", "--directional"},
      {"--reference " + both + " --vehicle no_such_car.json", "no_such_car.json"},
      {"--reference " + both + " --orders 6,8 --order 6", "--order"},
      {"--reference " + both + " --orders 6,0", "--order"},
      {"--reference " + ref, "--save-reference"},
      {"--speed 15 --reference " + both, "need --vehicle"},
      {"--reference-speed 15 --reference " + both, "need --vehicle"},
      {"--reference " + short_ref + " " + same, "short.csv"},
      {"--band wheels --reference " + both, "--band"},
      {"--covariance jackknife --reference " + both, "--covariance"},
      {"--bootstrap-replicates 10 --reference " + both, "replicates"},
      {"--band ride --bootstrap-replicates 200 --reference " + both,
       "needs the bootstrap"}};
  for (const auto& [args, named] : refused) {
    const Result r = RunCli("monitor " + args);
    EXPECT_EQ(r.status, 2) << args;
    EXPECT_NE(r.err.find(named), std::string::npos) << args << ": " << r.err;
  }
  // A record with a speed column is tested at its speed: a --speed that contradicts it
  // is refused.
  const std::string road = Dir() + "/road.csv";
  ASSERT_EQ(RunCli("simulate --duration 100 --road iso8608:C --speed 15 --speed-column -o " +
                   road)
                .status,
            0);
  const Result r = RunCli("monitor --reference " + ref + " " + road +
                          " --vehicle reference --speed 5 --reference-speed 0");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--speed 5 m/s disagrees with the speed column"), std::string::npos)
      << r.err;
}

// Hardening: inputs no file should crash, hang or pass with. Each expects exit 2 and a
// message naming the cause, short.
class CliHardening : public ::testing::Test {
 protected:
  // A short simulated record, made once per test.
  std::string Record() {
    const std::string csv = Dir() + "/rec.csv";
    if (!Exists(csv)) {
      EXPECT_EQ(RunCli("simulate --vehicle reference --duration 60 -o " + csv).status, 0);
    }
    return csv;
  }
  static void ExpectBadInput(const Result& r, const std::string& says) {
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << r.err;
    EXPECT_LT(r.err.size(), 1000u);
  }
};

TEST_F(CliHardening, RefusesJsonTooDeepWithKeysTwiceOrHugeValuesBriefly) {
  ExpectBadInput(RunCli("modes --vehicle " +
                        WriteFile("deep.json", std::string(200000, '[') +
                                                   std::string(200000, ']'))),
                 "nested deeper than 32");
  std::string car = Slurp(std::string(SUSPCAL_DATA) + "/vehicles/reference_sedan.json");
  car.insert(car.find('{') + 1, "\"sprung_mass\": 1, ");
  ExpectBadInput(RunCli("modes --vehicle " + WriteFile("twice.json", car)),
                 "the key \"sprung_mass\" given twice");
  car = Slurp(std::string(SUSPCAL_DATA) + "/vehicles/reference_sedan.json");
  car.replace(car.find("1460"), 4, "\"" + std::string(1 << 22, 'x') + "\"");
  ExpectBadInput(RunCli("modes --vehicle " + WriteFile("huge.json", car)),
                 "sprung_mass must be a number, got \"xxxx");
}

TEST_F(CliHardening, RefusesAbsurdVehicleValuesByField) {
  std::string car = Slurp(std::string(SUSPCAL_DATA) + "/vehicles/reference_sedan.json");
  car.replace(car.find("19960"), 5, "1e20");
  ExpectBadInput(RunCli("modes --vehicle " + WriteFile("stiff.json", car)),
                 "corners.FL.spring_stiffness must be 100-1e+08 N/m, got 1e+20");
}

// Values each in range whose car the nonlinear integration cannot follow: exit 1 with
// the cause, and no file of NaN rows.
TEST_F(CliHardening, ADivergingSimulationWritesNothing) {
  std::string car = Slurp(std::string(SUSPCAL_DATA) + "/vehicles/reference_sedan.json");
  for (std::size_t at = car.find("\"damper_coefficient\": "); at != std::string::npos;
       at = car.find("\"damper_coefficient\": ", at + 1)) {
    const std::size_t value = at + 22;
    car.replace(value, car.find(',', value) - value, "1e7");
  }
  const std::string out = Dir() + "/diverged.csv", truth = Dir() + "/diverged.json";
  std::remove(out.c_str());
  const Result r = RunCli("simulate --vehicle " + WriteFile("locked.json", car) +
                          " --duration 5 --bump-stop 0.01:10 -o " + out + " --truth " + truth);
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("diverged at t = 0 s: a sample is not finite"), std::string::npos)
      << r.err;
  EXPECT_FALSE(Exists(out));
  EXPECT_FALSE(Exists(truth));
}

TEST_F(CliHardening, RefusesSimulationsThatWouldNotEnd) {
  const std::string out = Dir() + "/x.csv";
  ExpectBadInput(RunCli("simulate --duration 10 --road iso8608:C --speed 1e-6 -o " + out),
                 "speed must be 0 (standing) or 0.5-100 m/s");
  ExpectBadInput(RunCli("simulate --duration 1 --settle 1e7 -o " + out),
                 "settle time must be 0-3600 s");
  for (const char* seed : {"-1", "99999999999999999999", "1.5"})
    ExpectBadInput(RunCli(std::string("simulate --duration 1 --seed ") + seed + " -o " + out),
                   "a seed is a whole number");
  EXPECT_FALSE(Exists(out));
}

TEST_F(CliHardening, RefusesRecordingsThatAreNotFilesOrNotCsv) {
  const std::string fifo = Dir() + "/fifo.csv";
  std::system(("rm -f " + fifo + " && mkfifo " + fifo).c_str());
  ExpectBadInput(RunCli("identify " + fifo), "is not a regular file (a pipe or a device)");
  ExpectBadInput(RunCli("identify /dev/zero"), "is not a regular file");
  ExpectBadInput(RunCli("identify " + Dir()), "is a directory");
  ExpectBadInput(RunCli("identify " + WriteFile("long.csv", std::string(2 << 20, 'a'))),
                 "a line longer than 1048576 bytes");
  ExpectBadInput(RunCli("identify " + WriteFile("cr.csv", "time,FL,FR,RL,RR\r0,1,2,3,4\r")),
                 "carriage return alone");
}

TEST_F(CliHardening, ReadsAByteOrderMarkAndRefusesACorruptCell) {
  std::string text = Slurp(Record());
  const std::string marked = WriteFile("bom.csv", "\xEF\xBB\xBF" + text);
  EXPECT_EQ(RunCli("identify " + marked + " --no-refine").status, 0);
  // The 20th sample's FL cell replaced by 1e30.
  size_t line = text.find("\n0.19");
  ASSERT_NE(line, std::string::npos);
  const size_t first = text.find(',', line + 1), second = text.find(',', first + 1);
  text.replace(first + 1, second - first - 1, "1e30");
  const Result r = RunCli("identify " + WriteFile("spike.csv", text));
  ExpectBadInput(r, "channel FL reads 1e+30 m/s²");
  EXPECT_NE(r.err.find("spike.csv:"), std::string::npos) << r.err;
}

TEST_F(CliHardening, RefusesLayoutNamesARecordingCannotHold) {
  for (const char* name : {"A,B", "time", " FL", "speed_kmh"}) {
    const std::string layout = WriteFile(
        "names.json",
        std::string("{\"sensors\": [{\"name\": \"") + name + "\", \"x\": 1, \"y\": 0}]}");
    ExpectBadInput(RunCli("simulate --duration 1 --layout " + layout + " -o " + Dir() + "/n.csv"),
                   "a recording's header could not hold it");
  }
}

TEST_F(CliHardening, RefusesOutputsThatAreInputsOrCannotBeWritten) {
  const std::string rec = Record();
  const std::string before = Slurp(rec);
  ExpectBadInput(RunCli("identify " + rec + " -o " + rec), "is one of the command's inputs");
  std::system(("ln -sf " + rec + " " + Dir() + "/alias.csv").c_str());
  ExpectBadInput(RunCli("identify " + rec + " -o " + Dir() + "/alias.csv"),
                 "is one of the command's inputs");
  EXPECT_EQ(Slurp(rec), before);
  const std::string x = Dir() + "/x.csv";
  ExpectBadInput(RunCli("simulate --duration 1 -o " + x + " --truth " + x),
                 "name the same file");
  ExpectBadInput(RunCli("simulate --duration 1 -o " + Dir()), "is a directory");
  ExpectBadInput(RunCli("simulate --duration 1 -o ''"), "empty");
  const std::string calibration = Dir() + "/c.json";
  ExpectBadInput(RunCli("calibrate " + rec + " --vehicle reference -o " + calibration +
                        " --write-vehicle " + Dir() + "/nodir/car.json"),
                 "does not exist");
  EXPECT_FALSE(Exists(calibration));
}

TEST_F(CliHardening, WritesThroughLinksAndToDevicesWithTheUmasksMode) {
  const std::string target = Dir() + "/target.json", link = Dir() + "/link.json";
  std::system(("rm -f " + target + " " + link + " && touch " + target + " && ln -s " +
               target + " " + link).c_str());
  ASSERT_EQ(RunCli("modes --vehicle reference -o " + link).status, 0);
  struct stat s;
  ASSERT_EQ(::lstat(link.c_str(), &s), 0);
  EXPECT_TRUE(S_ISLNK(s.st_mode));
  EXPECT_NE(Slurp(target).find("bounce"), std::string::npos);
  const std::string fresh = Dir() + "/fresh.json";
  std::remove(fresh.c_str());
  const mode_t mask = ::umask(022);
  ASSERT_EQ(RunCli("modes --vehicle reference -o " + fresh).status, 0);
  ::umask(mask);
  ASSERT_EQ(::stat(fresh.c_str(), &s), 0);
  EXPECT_EQ(s.st_mode & 0777, 0644u);
  ASSERT_EQ(RunCli("modes --vehicle reference -o /dev/null").status, 0);
  ASSERT_EQ(::stat("/dev/null", &s), 0);
  EXPECT_TRUE(S_ISCHR(s.st_mode));
  // A hard-linked file is rewritten in place: both names see the new content.
  const std::string other = Dir() + "/other_name.json";
  std::system(("rm -f " + other + " && ln " + target + " " + other).c_str());
  ASSERT_EQ(RunCli("modes --vehicle midsize_suv -o " + target).status, 0);
  EXPECT_NE(Slurp(other).find("midsize_suv"), std::string::npos);
  ASSERT_EQ(::stat(other.c_str(), &s), 0);
  EXPECT_EQ(s.st_nlink, 2u);
  std::system(("ls " + Dir() + " | grep -c 'target.json.tmp' >" + Dir() + "/left.txt").c_str());
  EXPECT_EQ(Slurp(Dir() + "/left.txt"), "0\n");
}

TEST_F(CliHardening, LeavesNoTemporaryFileOnSigint) {
  const std::string out = Dir() + "/long.csv";
  std::system(("rm -f " + Dir() + "/long.csv*").c_str());
  // With job control, as from a terminal: a background job of a plain script ignores
  // SIGINT.
  for (const char* signal : {"INT", "TERM"}) {
    const std::string command = "bash -c 'set -m; " + std::string(SUSPCAL_CLI) +
                                " simulate --duration 36000 -o " + out +
                                " >/dev/null 2>&1 & pid=$!; sleep 1; kill -" + signal +
                                " $pid; wait $pid'";
    std::system(command.c_str());
  }
  const std::string left = Dir() + "/left.txt";
  std::system(("ls " + Dir() + " | grep -c 'long.csv.tmp' >" + left).c_str());
  EXPECT_EQ(Slurp(left), "0\n");
}

TEST_F(CliHardening, RefusesOutOfRangeOptionsBriefly) {
  const std::string rec = Record();
  ExpectBadInput(RunCli("identify " + rec + " --fs 1e300"),
                 "sampling rate must be 5 Hz - 100 kHz");
  const Result r = RunCli("identify " + rec + " --refine-iterations 0");
  ExpectBadInput(r, "--refine-iterations");
  EXPECT_LT(r.err.size(), 200u) << r.err;
}
