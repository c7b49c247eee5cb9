#include "suspcal/recording/recording.h"
#include "suspcal/recording/spectrum.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <matio.h>
#include <zlib.h>

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include "suspcal/error.h"

namespace suspcal {
namespace {

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/suspcal_rec_" + name;
  std::ofstream(path) << text;
  return path;
}

// A valid record: time plus four channels of a few sines, `n` rows.
std::string Valid(int n, double fs = 100) {
  std::string text = "# comment\ntime,FL,FR,RL,RR\n";
  for (int k = 0; k < n; ++k) {
    const double t = k / fs;
    text += std::to_string(t) + "," + std::to_string(std::sin(7 * t)) + "," +
            std::to_string(std::cos(3 * t)) + "," + std::to_string(std::sin(2 * t + 1)) +
            "," + std::to_string(std::sin(11 * t) + 0.1 * std::cos(5 * t)) + "\n";
  }
  return text;
}

void ExpectRefused(const std::string& name, const std::string& text,
                   const std::string& expected, RecordingOptions options = {}) {
  const std::string path = Write(name, text);
  try {
    ScanRecording(path, options);
    ADD_FAILURE() << name << ": accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
        << name << ": " << e.what() << "\nexpected: " << expected;
  }
}

TEST(Recording, ReadsTimeColumnAndChannels) {
  const std::string path = Write("valid.csv", Valid(500));
  RecordingInfo info;
  const Eigen::MatrixXd data = ReadRecording(path, {}, &info);
  EXPECT_EQ(info.samples, 500);
  EXPECT_NEAR(info.sample_rate_hz, 100.0, 1e-3);
  ASSERT_EQ(info.channels.size(), 4u);
  EXPECT_EQ(info.channels[3], "RR");
  EXPECT_EQ(data.cols(), 500);
  // Mean and linear trend removed.
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(data.row(c).mean(), 0.0, 1e-12);
}

TEST(Recording, ChannelsByNameInAnyOrderAndExtraColumnsIgnored) {
  std::string text = "RR,extra,FL,RL,FR\n";
  for (int k = 0; k < 20; ++k) {
    text += fmt::format("{:.6f},5,{:.6f},{:.6f},{:.6f}\n", std::cos(k), 2 + std::sin(k),
                        std::sin(2 * k + 1), std::sin(3 * k) + 0.5);
  }
  const std::string path = Write("order.csv", text);
  RecordingOptions options;
  options.sample_rate_hz = 50;
  RecordingInfo info;
  const Eigen::MatrixXd data = ReadRecording(path, options, &info);
  EXPECT_EQ(info.channels, (std::vector<std::string>{"FL", "FR", "RL", "RR"}));
  EXPECT_DOUBLE_EQ(info.sample_rate_hz, 50);
  // First FL value back from the detrended one: y = mean + slope (k - (n - 1) / 2).
  EXPECT_NEAR(data(0, 0) + info.mean(0) + info.slope(0) * (0 - 9.5), 2.0, 1e-12);
}

TEST(Recording, RefusesEachBadInputByName) {
  ExpectRefused("empty.csv", "", "no header");
  ExpectRefused("comments.csv", "# only\n# comments\n", "no header");
  ExpectRefused("noheader.csv", "0,1,2,3,4\n0.01,1,2,3,4\n", "expected a header");
  ExpectRefused("short.csv", "time,FL,FR,RL,RR\n0,1,2,3,4\n", "1 samples: too short");
  ExpectRefused("two_rows.csv", "time,FL,FR,RL,RR\n0,1,2,3,4\n0.01,2,1,4,3\n",
                "2 samples: too short");
  ExpectRefused("ragged.csv", Valid(10) + "0.1,1,2,3\n", ":13: expected 5");
  std::string bad = Valid(20);
  bad.insert(bad.find("\n0.050000,") + 1, "0.045,1,x,3,4\n");
  ExpectRefused("nonnumeric.csv", bad, "column 3 (FR): 'x' is not a number");
  ExpectRefused("nan.csv", Valid(5) + "0.05,1,2,nan,4\n",
                "column 4 (RL): nan is not a finite");
  ExpectRefused("inf.csv", Valid(5) + "0.05,1,2,3,inf\n",
                "column 5 (RR): inf is not a finite");
  ExpectRefused("duplicate.csv", "time,FL,FR,FL,RR\n0,1,2,3,4\n", "FL appears twice");
  ExpectRefused("missing.csv", "time,FL,FR,RL\n0,1,2,3\n", "no channel RR");
  ExpectRefused("gap.csv", Valid(20) + "0.2200,1,2,3,4\n",
                ":23: a gap of 0.03 s in the time column");
  ExpectRefused("backwards.csv", Valid(5) + "0.01,1,2,3,4\n", ":8: time step");
  std::string decreasing = "time,FL,FR,RL,RR\n", tiny = decreasing;
  for (int k = 0; k < 40; ++k) {
    const std::string values = fmt::format(",{:.4f},{:.4f},{:.4f},{:.4f}\n", std::sin(k),
                                           std::cos(k), std::sin(2 * k), std::cos(3 * k));
    decreasing += fmt::format("{:.2f}", -0.01 * k) + values;
    tiny += fmt::format("{:.17g}", 1e-300 * k) + values;
  }
  ExpectRefused("decreasing.csv", decreasing,
                ":3: time step -0.01 (from 0 to -0.01): the time must increase");
  ExpectRefused("tiny_step.csv", tiny, "gives 1e+300 Hz: no vibration logger samples so");
  std::string no_time = "FL,FR,RL,RR\n";
  for (int k = 0; k < 20; ++k) no_time += fmt::format("{},2,{},4\n", k % 3, k % 5);
  ExpectRefused("notime.csv", no_time, "give the sampling rate");
  RecordingOptions fs;
  fs.sample_rate_hz = 200;
  ExpectRefused("disagree.csv", Valid(50), "disagrees with the time column", fs);
}

TEST(Recording, RefusesConstantAndClippedChannels) {
  std::string constant = "time,FL,FR,RL,RR\n";
  for (int k = 0; k < 200; ++k) {
    constant += std::to_string(k * 0.01) + "," + std::to_string(std::sin(k * 0.3)) +
                ",0.5," + std::to_string(std::cos(k * 0.2)) + "," +
                std::to_string(std::sin(k * 0.7)) + "\n";
  }
  ExpectRefused("constant.csv", constant, "channel FR is constant");
  std::string clipped = "time,FL,FR,RL,RR\n";
  for (int k = 0; k < 1000; ++k) {
    const double x = std::min(0.8, std::sin(k * 0.05));  // rails at 0.8
    clipped += std::to_string(k * 0.01) + "," + std::to_string(std::sin(k * 0.3)) + "," +
               std::to_string(std::cos(k * 0.1)) + "," + std::to_string(x) + "," +
               std::to_string(std::sin(k * 0.7)) + "\n";
  }
  ExpectRefused("clipped.csv", clipped, "channel RL is clipped");
  // A small vibration on a large offset is not constant: its variance is not cancelled
  // away by the offset's square.
  std::string offset = "time,FL,FR,RL,RR\n";
  for (int k = 0; k < 2000; ++k) {
    offset += fmt::format("{:.2f},{:.17g},{:.17g},{:.17g},{:.17g}\n", k * 0.01,
                          1e4 + 1e-5 * std::sin(k * 0.3), std::cos(k * 0.1),
                          std::sin(k * 0.05), std::sin(k * 0.7));
  }
  RecordingOptions quiet;
  quiet.levels.acceleration_min = 1e-9;
  RecordingInfo info;
  ReadRecording(Write("offset.csv", offset), quiet, &info);
  EXPECT_NEAR(info.rms(0), 1e-5 / std::sqrt(2.0), 1e-7);
  EXPECT_NEAR(info.mean(0), 1e4, 1e-6);
}

TEST(Recording, MissingFileIsBadInput) {
  EXPECT_THROW(ScanRecording("/nonexistent/rec.csv", {}), Error);
}

TEST(Recording, StreamingChunksGiveTheWholeRecord) {
  const std::string path = Write("chunks.csv", Valid(1000));
  RecordingInfo info;
  const Eigen::MatrixXd whole = ReadRecording(path, {}, &info);
  Eigen::MatrixXd pieces(4, 0);
  StreamRecording(info, 77, [&](const Eigen::Ref<const Eigen::MatrixXd>& chunk) {
    pieces.conservativeResize(4, pieces.cols() + chunk.cols());
    pieces.rightCols(chunk.cols()) = chunk;
  });
  EXPECT_EQ(pieces, whole);
}

// Time stamps in integer ms with steps of 9, 10 and 11 ms around 10 ms, each channel a
// sine at its own frequency sampled at the stamps' exact times.
std::string JitteredSines(const std::vector<double>& frequencies_hz, int rows,
                          unsigned seed, const std::string& time_header = "time_ms") {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.9, 0.9);
  std::string text = time_header;
  for (size_t c = 0; c < frequencies_hz.size(); ++c) text += ",S" + std::to_string(c);
  text += "\n";
  long previous = -1;
  for (int k = 0; k < rows; ++k) {
    const long ms = std::max(previous + 1, std::lround(10.0 * k + jitter(rng)));
    previous = ms;
    text += std::to_string(ms);
    for (double f : frequencies_hz) {
      char cell[32];
      std::snprintf(cell, sizeof(cell), ",%.9g", std::sin(2 * M_PI * f * ms * 1e-3 + 0.3));
      text += cell;
    }
    text += "\n";
  }
  return text;
}

// The gain (dB) and phase (degrees) of the resampled row against sin(2π f t + 0.3)
// on the grid, by least squares.
std::pair<double, double> GainAndPhase(const Eigen::RowVectorXd& y, double fs, double f) {
  Eigen::MatrixXd basis(y.size(), 2);
  for (Eigen::Index j = 0; j < y.size(); ++j) {
    const double phase = 2 * M_PI * f * j / fs + 0.3;
    basis(j, 0) = std::sin(phase);
    basis(j, 1) = std::cos(phase);
  }
  const Eigen::Vector2d ab = basis.colPivHouseholderQr().solve(y.transpose());
  return {20 * std::log10(ab.norm()), std::atan2(ab(1), ab(0)) * 180 / M_PI};
}

TEST(RecordingClock, JitteredStampsResampleWithinATenthOfADecibelAndHalfADegree) {
  const std::vector<double> frequencies = {1.03, 5.07, 10.11, 15.13, 19.51};
  const std::string path = Write("jitter_ms.csv", JitteredSines(frequencies, 6000, 3));
  RecordingOptions options;
  options.channels = {"S0", "S1", "S2", "S3", "S4"};
  options.levels.acceleration_min = 1e-6;
  RecordingInfo info;
  const Eigen::MatrixXd data = ReadRecording(path, options, &info);
  EXPECT_TRUE(info.clock.resampled);
  EXPECT_EQ(info.clock.time_unit, "ms");
  EXPECT_NEAR(info.clock.median_step_s, 0.010, 1e-12);
  EXPECT_NEAR(info.sample_rate_hz, 100.0, 1e-9);
  EXPECT_GE(info.clock.max_step_s, 0.011 - 1e-12);
  EXPECT_TRUE(info.clock.gaps.empty());
  EXPECT_NE(info.Report().find("resampled at 100 Hz"), std::string::npos) << info.Report();
  for (size_t c = 0; c < frequencies.size(); ++c) {
    const auto [gain_db, phase_deg] =
        GainAndPhase(data.row(static_cast<Eigen::Index>(c)), 100.0, frequencies[c]);
    EXPECT_LT(std::abs(gain_db), 0.1) << frequencies[c] << " Hz";
    EXPECT_LT(std::abs(phase_deg), 0.5) << frequencies[c] << " Hz";
  }
}


TEST(RecordingClock, GapsSplitTheRecordAndAreLeftOut) {
  // 30 s, a 53 ms gap after 12 s, another 60 ms gap at 25 s... the second piece would be
  // too short with the default 20 s, so the pieces must last 10 s here.
  std::string text = "time,FL,FR,RL,RR\n";
  double t = 0;
  for (int k = 0; t < 40; ++k) {
    char row[160];
    std::snprintf(row, sizeof(row), "%.3f,%.9g,%.9g,%.9g,%.9g\n", t, std::sin(7.1 * t),
                  std::cos(3.3 * t), std::sin(2.2 * t + 1), std::sin(11.7 * t));
    text += row;
    t += (k == 1200 || k == 2600) ? 0.053 : 0.010;
  }
  const std::string path = Write("gaps.csv", text);
  RecordingOptions options;
  options.min_piece_s = 10;
  RecordingInfo info;
  const Eigen::MatrixXd data = ReadRecording(path, options, &info);
  ASSERT_EQ(info.clock.gaps.size(), 2u);
  EXPECT_EQ(info.clock.gaps[0].line, 1203);  // header on line 1, row k on line k + 2
  EXPECT_NEAR(info.clock.gaps[0].from_s, 12.0, 1e-9);
  EXPECT_NEAR(info.clock.gaps[0].to_s, 12.053, 1e-9);
  // The grid samples strictly inside (12.00, 12.053): 12.01 .. 12.05.
  EXPECT_EQ(info.clock.gaps[0].samples.first, 1201);
  EXPECT_EQ(info.clock.gaps[0].samples.end, 1206);
  EXPECT_EQ(info.excluded().size(), 2u);
  EXPECT_EQ(info.used_samples(), info.samples - 10);
  for (Eigen::Index k = 1201; k < 1206; ++k) EXPECT_EQ(data.col(k).norm(), 0.0);
  // Either side of a gap the record is the signal at its own time.
  const double after = 12.053 + 0.007;  // grid sample 1206 at 12.06 s
  EXPECT_NEAR(data(0, 1206) + info.mean(0) + info.slope(0) * (1206 - 0.5 * (info.samples - 1)),
              std::sin(7.1 * after), 1e-6);
  EXPECT_NE(info.Report().find("Gap of 0.053 s before row 1203"), std::string::npos)
      << info.Report();
  // With the default 20 s, the middle piece (12.05 to 26.05 s) is refused by line.
  ExpectRefused("gaps_short.csv", text, ":1203: a gap of 0.053 s");
  // Bridged when allowed: no gap, the clock is resampled.
  RecordingOptions bridged;
  bridged.max_gap_s = 0.06;
  const RecordingInfo whole = ScanRecording(path, bridged);
  EXPECT_TRUE(whole.clock.gaps.empty());
  EXPECT_TRUE(whole.clock.resampled);
}

TEST(RecordingClock, TimeUnitsFromTheHeaderOrTheOption) {
  std::string ms = "Time_ms,FL,FR,RL,RR\n", us = "t [us],FL,FR,RL,RR\n",
              plain = "time,FL,FR,RL,RR\n";
  for (int k = 0; k < 500; ++k) {
    const std::string values = "," + std::to_string(std::sin(0.7 * k)) + "," +
                               std::to_string(std::cos(0.3 * k)) + "," +
                               std::to_string(std::sin(0.2 * k + 1)) + "," +
                               std::to_string(std::sin(1.1 * k)) + "\n";
    ms += std::to_string(5 * k) + values;
    us += std::to_string(5000 * k) + values;
    plain += std::to_string(5 * k) + values;
  }
  for (const auto& [name, text] : {std::pair{"ms.csv", ms}, std::pair{"us.csv", us}}) {
    const RecordingInfo info = ScanRecording(Write(name, text), {});
    EXPECT_NEAR(info.sample_rate_hz, 200.0, 1e-9) << name;
    EXPECT_FALSE(info.clock.resampled) << name;
  }
  RecordingOptions in_ms;
  in_ms.time_unit = TimeUnit::kMilliseconds;
  EXPECT_NEAR(ScanRecording(Write("plain_ms.csv", plain), in_ms).sample_rate_hz, 200.0,
              1e-9);
  // Read in seconds, 5 ms stamps are 0.2 Hz: the message names the option.
  ExpectRefused("plain_s.csv", plain, "--time-unit s|ms|us");
  RecordingOptions in_s;
  in_s.time_unit = TimeUnit::kSeconds;
  ExpectRefused("contradiction.csv", ms, "--time-unit s contradicts the time column's unit ms",
                in_s);
}

// Four channels in `unit`, with the header naming it or not.
std::string InUnit(double factor, const std::string& header) {
  std::string text = header + "\n";
  for (int k = 0; k < 2000; ++k) {
    char row[160];
    std::snprintf(row, sizeof(row), "%.4f,%.9g,%.9g,%.9g,%.9g\n", 0.01 * k,
                  factor * (9.80665 + 0.8 * std::sin(0.7 * k)),
                  factor * 0.5 * std::cos(0.31 * k), factor * 0.4 * std::sin(0.23 * k),
                  factor * 0.3 * std::sin(1.13 * k));
    text += row;
  }
  return text;
}

TEST(RecordingUnits, UnitsScalesAndSignsGiveTheSameRecord) {
  RecordingInfo reference_info;
  const Eigen::MatrixXd reference =
      ReadRecording(Write("si.csv", InUnit(1, "time,FL,FR,RL,RR")), {}, &reference_info);
  EXPECT_NEAR(reference_info.mean(0), 9.80665, 1e-3);
  EXPECT_NE(reference_info.Report().find("FL +9.807 m/s² (1 g: the axis is vertical)"),
            std::string::npos)
      << reference_info.Report();
  const double per_mg = 1 / 9.80665e-3;
  RecordingOptions mg;
  mg.units = "mg";
  RecordingInfo info;
  EXPECT_TRUE(ReadRecording(Write("mg.csv", InUnit(per_mg, "time,FL,FR,RL,RR")), mg, &info)
                  .isApprox(reference, 1e-7));
  EXPECT_EQ(info.specs[0].unit, "mg");
  // The unit from the header's brackets; the channels still named FL..RR.
  EXPECT_TRUE(ReadRecording(Write("mg_header.csv",
                                  InUnit(1 / 9.80665, "time,FL [g],FR [g],RL [g],RR [g]")),
                            {}, &info)
                  .isApprox(reference, 1e-7));
  EXPECT_EQ(info.specs[2].unit, "g");
  // Per channel: FR in mg, RL upside down, RR with a scale of 2 on the reading.
  RecordingOptions per_channel;
  per_channel.channels = {"FL", "FR", "RL", "RR"};
  per_channel.channels[1].unit = "mg";
  per_channel.channels[2].sign = -1;
  per_channel.channels[3].scale = 2;
  std::string text = "time,FL,FR,RL,RR\n";
  for (int k = 0; k < 2000; ++k) {
    char row[160];
    std::snprintf(row, sizeof(row), "%.4f,%.9g,%.9g,%.9g,%.9g\n", 0.01 * k,
                  9.80665 + 0.8 * std::sin(0.7 * k), per_mg * 0.5 * std::cos(0.31 * k),
                  -0.4 * std::sin(0.23 * k), 0.5 * 0.3 * std::sin(1.13 * k));
    text += row;
  }
  EXPECT_TRUE(ReadRecording(Write("mixed.csv", text), per_channel, &info)
                  .isApprox(reference, 1e-7));
}

TEST(RecordingUnits, ImpossibleLevelsAndContradictionsAreRefusedByChannel) {
  // Milli-g numbers read as m/s²: the message names the channel and the likely unit.
  ExpectRefused("mg_as_si.csv", InUnit(1 / 9.80665e-3, "time,FL,FR,RL,RR"),
                "channel FL read in m/s2 has an RMS of");
  ExpectRefused("mg_as_si2.csv", InUnit(1 / 9.80665e-3, "time,FL,FR,RL,RR"),
                "the numbers look like mg: give the unit (--units mg");
  RecordingOptions g;
  g.units = "g";
  ExpectRefused("mg_as_g.csv", InUnit(1 / 9.80665e-3, "time,FL,FR,RL,RR"),
                "more than any car body's", g);
  RecordingOptions mg;
  mg.units = "mg";
  ExpectRefused("si_as_mg.csv", InUnit(0.1, "time,FL,FR,RL,RR"),
                "below any accelerometer's noise", mg);
  ExpectRefused("contradicts.csv", InUnit(1 / 9.80665, "time,FL [g],FR,RL,RR"),
                "channel FL is given in mg, but its header says g", mg);
  ExpectRefused("volts.csv", InUnit(1, "time,FL [V],FR,RL,RR"),
                "channel FL is in V by the header");
  RecordingOptions unknown;
  unknown.units = "ft/s2";
  EXPECT_FALSE(unknown.IsValid(nullptr));
}

TEST(RecordingUnits, ColumnsNotInTheLayoutAreNoted) {
  std::string text = InUnit(1, "time,FL,speed,FR,RL,RR,temperature");
  // Give the two extra columns values: rewrite each row with them inserted.
  std::string rows = "time,FL,speed,FR,RL,RR,temperature\n";
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    const size_t first = line.find(',', line.find(',') + 1);
    rows += line.substr(0, first) + ",12.5" + line.substr(first) + ",21\n";
  }
  const RecordingInfo info = ScanRecording(Write("extra.csv", rows), {});
  // The speed column is the speed, not an ignored column.
  EXPECT_EQ(info.ignored_columns, (std::vector<std::string>{"temperature"}));
  EXPECT_NEAR(info.speed.median_m_s, 12.5, 1e-12);
  EXPECT_NE(info.Report().find("Columns not in the layout, ignored: temperature"),
            std::string::npos);
}


// The record of InUnit(1, ...) as a MATLAB file of `version`, written by the library.
std::string WriteMat(const std::string& name, MatVersion version) {
  const std::string path = ::testing::TempDir() + "/suspcal_rec_" + name;
  MatRecordingWriter writer(path, {"FL", "FR", "RL", "RR"}, version);
  for (int k = 0; k < 2000; ++k) {
    Eigen::Vector4d y(9.80665 + 0.8 * std::sin(0.7 * k), 0.5 * std::cos(0.31 * k),
                      0.4 * std::sin(0.23 * k), 0.3 * std::sin(1.13 * k));
    writer.Consume(0.01 * k, y);
  }
  writer.Commit();
  return path;
}

TEST(RecordingMat, Version5And73ReadAsTheirCsv) {
  RecordingInfo csv_info;
  const Eigen::MatrixXd csv =
      ReadRecording(Write("as_csv.csv", InUnit(1, "time,FL,FR,RL,RR")), {}, &csv_info);
  for (const auto& [name, version] :
       {std::pair{"v5.mat", MatVersion::kV5}, std::pair{"v73.mat", MatVersion::kV73}}) {
    RecordingInfo info;
    const Eigen::MatrixXd mat = ReadRecording(WriteMat(name, version), {}, &info);
    EXPECT_NEAR(info.sample_rate_hz, 100.0, 1e-9) << name;
    EXPECT_TRUE(mat.isApprox(csv, 1e-7)) << name;
  }
}

// A MATLAB file with the four channels and `extra` written through libmatio directly.
std::string WriteRawMat(const std::string& name, int rows,
                        const std::function<void(mat_t*)>& extra,
                        matio_compression compression = MAT_COMPRESSION_NONE) {
  const std::string path = ::testing::TempDir() + "/suspcal_rec_" + name;
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
  for (const char* channel : {"time", "FL", "FR", "RL", "RR"}) {
    if (extra && std::string(channel) == "RR") break;
    std::vector<double> values(rows);
    for (int k = 0; k < rows; ++k) {
      values[k] = channel == std::string("time") ? 0.01 * k : std::sin(0.1 * k + channel[1]);
    }
    size_t dims[2] = {values.size(), 1};
    matvar_t* var = Mat_VarCreate(channel, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                                  values.data(), 0);
    Mat_VarWrite(mat, var, compression);
    Mat_VarFree(var);
  }
  if (extra) extra(mat);
  Mat_Close(mat);
  return path;
}

void WriteRR(mat_t* mat, size_t rows, size_t columns, double bad_value = 0.5) {
  std::vector<double> values(rows * columns, 0.25);
  for (size_t k = 0; k < values.size(); ++k) values[k] = std::cos(0.2 * k);
  values[values.size() / 2] = bad_value;
  size_t dims[2] = {rows, columns};
  matvar_t* var = Mat_VarCreate("RR", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, values.data(), 0);
  Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE);
  Mat_VarFree(var);
}

void ExpectMatRefused(const std::string& path, const std::string& expected) {
  try {
    ScanRecording(path, {});
    ADD_FAILURE() << path << ": accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
        << e.what() << "\nexpected: " << expected;
  }
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void PutWord(std::string* bytes, std::size_t at, std::uint32_t word) {
  std::memcpy(bytes->data() + at, &word, 4);
}

// Tags that claim more than their file or array holds are refused before libmatio
// allocates what they claim (found by fuzzing: 1.7 GB and 4 s from a 2.8 KB file), in
// plain and in compressed elements; undamaged compressed files read as plain ones.
TEST(RecordingMat, DamagedTagsAreRefusedBeforeLibmatioReadsThem) {
  // The first variable, time (400 x 1 doubles): its tag at byte 128, the dimensions'
  // data at 160, the name as a small element at 168, the data's tag at 176.
  const std::string plain = Slurp(WriteRawMat("plain.mat", 400, {}));
  std::string dims = plain, data = plain;
  PutWord(&dims, 164, 1 << 24);
  PutWord(&data, 180, 0x7fffffff);
  ExpectMatRefused(Write("dims.mat", dims),
                   "at byte 152: an array of 6710886400 elements with 3200 bytes of data");
  ExpectMatRefused(Write("data.mat", data), "at byte 176: an element of 2147483647 bytes");
  // The same variable deflated: a compressed element.
  std::uint32_t size;
  std::memcpy(&size, plain.data() + 132, 4);
  std::string element = plain.substr(128, 8 + size);
  PutWord(&element, 36, 1 << 24);  // the dimensions, as above
  std::string deflated(compressBound(element.size()), '\0');
  uLongf length = deflated.size();
  ASSERT_EQ(compress2(reinterpret_cast<Bytef*>(deflated.data()), &length,
                      reinterpret_cast<const Bytef*>(element.data()), element.size(), 6),
            Z_OK);
  std::string compressed = plain.substr(0, 128) + std::string(8, '\0') +
                           deflated.substr(0, length);
  PutWord(&compressed, 128, 15);
  PutWord(&compressed, 132, static_cast<std::uint32_t>(length));
  ExpectMatRefused(Write("compressed.mat", compressed),
                   "in the compressed element at byte 128, at byte 24: an array of "
                   "6710886400 elements");
  const std::string zlib = WriteRawMat("zlib.mat", 400, {}, MAT_COMPRESSION_ZLIB);
  RecordingOptions short_pieces;
  short_pieces.min_piece_s = 1;
  RecordingInfo a, b;
  EXPECT_TRUE(ReadRecording(zlib, short_pieces, &a)
                  .isApprox(ReadRecording(Write("plain_again.mat", plain), short_pieces, &b)));
}

TEST(RecordingMat, RefusesVariablesThatAreNotTheChannelsVectors) {
  ExpectMatRefused(WriteRawMat("matrix.mat", 400, [](mat_t* m) { WriteRR(m, 200, 2); }),
                   "variable RR is not a numeric vector");
  ExpectMatRefused(WriteRawMat("length.mat", 400, [](mat_t* m) { WriteRR(m, 399, 1); }),
                   "variable RR has 399 elements, time has 400");
  ExpectMatRefused(WriteRawMat("nan.mat", 400, [](mat_t* m) { WriteRR(m, 400, 1, NAN); }),
                   "variable RR, element 201: nan is not a finite number");
  ExpectMatRefused(WriteRawMat("text.mat", 400,
                               [](mat_t* m) {
                                 char text[] = "not a channel";
                                 size_t dims[2] = {1, sizeof(text) - 1};
                                 matvar_t* var = Mat_VarCreate("RR", MAT_C_CHAR, MAT_T_UINT8,
                                                               2, dims, text, 0);
                                 Mat_VarWrite(m, var, MAT_COMPRESSION_NONE);
                                 Mat_VarFree(var);
                               }),
                   "variable RR is not a numeric vector");
  ExpectMatRefused(WriteRawMat("missing.mat", 400, [](mat_t*) {}),
                   "no channel RR in the file's variables");
  const std::string not_mat = Write("text.mat", "time,FL\n0,1\n");
  ExpectMatRefused(not_mat, "as a MATLAB file");
}


// Four channels and a speed column of `speeds(k)` (in the header's unit).
std::string WithSpeed(const std::string& speed_header, const std::function<double(int)>& speed) {
  std::string text = "time,FL,FR,RL,RR," + speed_header + "\n";
  for (int k = 0; k < 3000; ++k) {
    char row[200];
    std::snprintf(row, sizeof(row), "%.4f,%.9g,%.9g,%.9g,%.9g,%.4f\n", 0.01 * k,
                  0.8 * std::sin(0.7 * k), 0.5 * std::cos(0.31 * k), 0.4 * std::sin(0.23 * k),
                  0.3 * std::sin(1.13 * k), speed(k));
    text += row;
  }
  return text;
}

TEST(RecordingSpeed, ASpeedColumnGivesTheRecordsSpeed) {
  RecordingOptions options;
  // km/h, steady within 2 %: its median in m/s.
  RecordingInfo info = ScanRecording(
      Write("kmh.csv", WithSpeed("speed [km/h]", [](int k) { return 54 + (k % 3 - 1); })),
      options);
  ASSERT_TRUE(info.speed.present());
  EXPECT_TRUE(info.ignored_columns.empty());
  EXPECT_NEAR(info.speed.median_m_s, 15.0, 1e-9);
  EXPECT_TRUE(info.speed.steady);
  EXPECT_NEAR(RecordSpeed(info, options, nullptr), 15.0, 1e-9);
  EXPECT_NE(info.Report().find("Speed column speed [km/h]: 15 m/s median"), std::string::npos)
      << info.Report();
  // A speed given that agrees is kept; one that does not is refused.
  const double close = 15.5, far = 10;
  EXPECT_DOUBLE_EQ(RecordSpeed(info, options, &close), 15.5);
  try {
    RecordSpeed(info, options, &far);
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--speed 10 m/s disagrees with the speed column"),
              std::string::npos)
        << e.what();
  }
  // Standing: below 1 m/s throughout.
  info = ScanRecording(Write("still.csv", WithSpeed("speed", [](int k) { return 0.1 * (k % 3); })),
                       options);
  EXPECT_TRUE(info.speed.standing);
  EXPECT_EQ(RecordSpeed(info, options, nullptr), 0.0);
  // A ramp from 5 to 20 m/s is not one speed.
  info = ScanRecording(Write("ramp.csv", WithSpeed("speed_m_s", [](int k) { return 5 + 0.005 * k; })),
                       options);
  EXPECT_FALSE(info.speed.steady);
  try {
    RecordSpeed(info, options, nullptr);
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("runs from 5 to 20 m/s"), std::string::npos)
        << e.what();
  }
  // Its stretches of steady speed, each within 10 % of its median: a factor 1.1 / 0.9
  // apiece, so seven from 5 to 20 m/s.
  options.min_stretch_s = 1;
  info = ScanRecording(Write("ramp.csv", WithSpeed("speed_m_s", [](int k) { return 5 + 0.005 * k; })),
                       options);
  EXPECT_EQ(info.speed.stretches.size(), 7u);
  for (const SpeedStretch& s : info.speed.stretches) {
    SCOPED_TRACE(s.samples.first);
    const double low = 5 + 0.005 * s.samples.first, high = 5 + 0.005 * (s.samples.end - 1);
    EXPECT_NEAR(s.speed_m_s, (low + high) / 2, 0.01);
    EXPECT_LE(high - s.speed_m_s, 0.1 * s.speed_m_s + 0.01);
  }
  options.min_stretch_s = 30;
  // Negative and absurd speeds are refused by line.
  ExpectRefused("negative.csv", WithSpeed("speed", [](int k) { return k == 100 ? -2.0 : 10.0; }),
                ":102: speed -2 m/s");
  ExpectRefused("absurd.csv", WithSpeed("speed", [](int k) { return k == 7 ? 400.0 : 10.0; }),
                ":9: speed 400 m/s");
  ExpectRefused("furlongs.csv", WithSpeed("speed [furlong/fortnight]", [](int) { return 1.0; }),
                "speed column speed [furlong/fortnight] is in furlong/fortnight");
}

// A car that stands, drives at 10 m/s, then at 20 m/s: three stretches on the grid; the
// change of speed between the last two, shorter than the shortest stretch, is left out.
TEST(RecordingSpeed, AVaryingSpeedIsCutIntoSteadyStretches) {
  RecordingOptions options;
  options.min_stretch_s = 5;
  const RecordingInfo info = ScanRecording(
      Write("steps.csv", WithSpeed("speed", [](int k) {
              return k < 1000 ? 0.3 : k < 2000 ? 10.0 + 0.01 * (k % 7) : k < 2050 ? 15 : 20.0;
            })),
      options);
  EXPECT_FALSE(info.speed.steady);
  ASSERT_EQ(info.speed.stretches.size(), 3u);
  const SpeedStretch& still = info.speed.stretches[0];
  EXPECT_EQ(still.samples.first, 0);
  EXPECT_EQ(still.samples.end, 1000);
  EXPECT_EQ(still.speed_m_s, 0.0);
  EXPECT_EQ(info.speed.stretches[1].samples.first, 1000);
  EXPECT_EQ(info.speed.stretches[1].samples.end, 2000);
  EXPECT_NEAR(info.speed.stretches[1].speed_m_s, 10.03, 1e-9);
  EXPECT_EQ(info.speed.stretches[2].samples.first, 2050);
  EXPECT_EQ(info.speed.stretches[2].samples.end, 3000);
  EXPECT_DOUBLE_EQ(info.speed.stretches[2].speed_m_s, 20.0);
}

// The spectral estimators' segments are the 5-smooth lengths nearest the asked
// duration, so that no rate makes their FFT cost its length squared.
TEST(Spectrum, SegmentsHaveOnlySmallPrimeFactors) {
  EXPECT_EQ(FastSegment(20.48, 100), 2048);
  EXPECT_EQ(FastSegment(20.48, 128), 2592);  // 2621 is prime
  EXPECT_EQ(FastSegment(5.12, 128), 648);    // 655 = 5 x 131
  EXPECT_EQ(FastSegment(20.48, 400), 8192);
  EXPECT_EQ(FastSegment(0.01, 100), 8);
}

}  // namespace
}  // namespace suspcal
