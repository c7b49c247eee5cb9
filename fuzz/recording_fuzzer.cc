// A recording file (CSV, or MATLAB with SUSPCAL_FUZZ_MAT) read as `identify` and
// `calibrate` read it: the two passes, units, the clock (resampling, gaps), the speed
// column and its stretches, transients. Pieces and stretches may be short here, so that
// small inputs reach the code past those checks. Each input is read twice: with the
// default channels and the rate from the time column, and with body, gyro and wheel
// channels at a given rate in milli-g.
#include <cmath>

#include "fuzz/fuzz_input.h"
#include "suspcal/recording/recording.h"

namespace {

suspcal::RecordingOptions Options(bool second) {
  suspcal::RecordingOptions options;
  options.min_piece_s = 0.05;
  options.min_stretch_s = 0.05;
  if (second) {
    options.sample_rate_hz = 100;
    options.units = "mg";
    options.channels = {"FL", "FR", "RL", "RR"};
    suspcal::ChannelSpec gyro("pitch_rate");
    gyro.quantity = suspcal::Quantity::kAngularRate;
    suspcal::ChannelSpec wheel("wheel_FL");
    wheel.quantity = suspcal::Quantity::kWheelAcceleration;
    wheel.unit = "m/s2";
    options.channels.push_back(gyro);
    options.channels.push_back(wheel);
  }
  return options;
}

void Read(const std::string& path, const suspcal::RecordingOptions& options) {
  suspcal::fuzz::ReadOrRefuse(path, [&options](const std::string& file) {
    using suspcal::fuzz::Require;
    suspcal::RecordingInfo info;
    const Eigen::MatrixXd data = suspcal::ReadRecording(file, options, &info);
    Require(data.rows() == static_cast<Eigen::Index>(info.channels.size()),
            "one row of data per channel");
    Require(data.cols() == info.samples, "one column per sample");
    Require(data.allFinite(), "every sample finite");
    Require(info.sample_rate_hz > 0 && std::isfinite(info.sample_rate_hz),
            "a positive, finite rate");
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
#ifdef SUSPCAL_FUZZ_MAT
  const std::string path = suspcal::fuzz::InputFile(data, size, ".mat");
#else
  const std::string path = suspcal::fuzz::InputFile(data, size, ".csv");
#endif
  Read(path, Options(false));
  Read(path, Options(true));
  return 0;
}
