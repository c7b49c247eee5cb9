#include "suspcal/recording/recording.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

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
  const std::string path = Write(
      "order.csv", "RR,extra,FL,RL,FR\n1,5,2,3,4\n2,5,1,4,3\n0,5,3,2,1\n4,5,2,1,0\n");
  RecordingOptions options;
  options.sample_rate_hz = 50;
  RecordingInfo info;
  const Eigen::MatrixXd data = ReadRecording(path, options, &info);
  EXPECT_EQ(info.channels, (std::vector<std::string>{"FL", "FR", "RL", "RR"}));
  EXPECT_DOUBLE_EQ(info.sample_rate_hz, 50);
  // First FL value back from the detrended one: y = mean + slope (k - (n - 1) / 2).
  EXPECT_NEAR(data(0, 0) + info.mean(0) + info.slope(0) * (0 - 1.5), 2.0, 1e-12);
}

TEST(Recording, RefusesEachBadInputByName) {
  ExpectRefused("empty.csv", "", "no header");
  ExpectRefused("comments.csv", "# only\n# comments\n", "no header");
  ExpectRefused("noheader.csv", "0,1,2,3,4\n0.01,1,2,3,4\n", "expected a header");
  ExpectRefused("short.csv", "time,FL,FR,RL,RR\n0,1,2,3,4\n", "1 samples");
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
  ExpectRefused("gap.csv", Valid(5) + "0.0700,1,2,3,4\n",
                ":8: a gap of 0.03 s in the time column");
  ExpectRefused("backwards.csv", Valid(5) + "0.01,1,2,3,4\n", ":8: time step");
  ExpectRefused("notime.csv", "FL,FR,RL,RR\n1,2,3,4\n2,3,4,5\n",
                "give the sampling rate");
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

}  // namespace
}  // namespace suspcal
