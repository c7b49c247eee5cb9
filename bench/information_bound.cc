// The Cramér-Rao bound of each corner's spring and damper from one recording
// (docs/spectral_fit.md §1), for the shipped vehicles, two roads, three bands and two
// sets of nuisance parameters; and the smallest damper loss any unbiased calibration
// could find in 95 % of cars at a per-car false-alarm rate of 1 % over the 8 parts.
// Usage: information_bound [duration_s=600]
#include "suspcal/calibration/information_bound.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace {

using namespace suspcal;

// z of a one-sided 1 % / 8 false-alarm rate (the calibration's default 3.02) plus z of
// a 95 % detection rate: a loss of this many sigma (in log) is found in 95 % of cars.
constexpr double kDetectableSigmas = 3.023 + 1.645;

std::string Percent(const std::array<double, kNumCorners>& values) {
  std::string out;
  for (double v : values) out += fmt::format(" {:.1f} |", 100 * v);
  return out;
}

void PrintVehicle(const std::string& name, double duration) {
  const Vehicle vehicle = ReadVehicle(name);
  const SensorLayout layout = CornerLayout(vehicle);
  fmt::print("\n### {} ({:g} s, 100 Hz, 30 dB)\n\n", name, duration);
  fmt::print(
      "| road | band, Hz | input covariance | k FL | k FR | k RL | k RR | c FL | c FR | "
      "c RL | c RR | smallest damper loss found |\n|---|---|---|---|---|---|---|---|---|"
      "---|---|---|\n");
  for (const char* road_name : {"white", "iso8608:C"}) {
    const RoadOptions road = ParseRoad(road_name, std::nullopt);
    for (auto [low, high] : {std::pair{0.5, 20.0}, {0.5, 4.0}, {0.0, 50.0}}) {
      for (bool unknown : {false, true}) {
        InformationBoundOptions options;
        options.duration_s = duration;
        options.band_low_hz = low;
        options.band_high_hz = high;
        options.unknown_input_correlation = unknown;
        const InformationBound b =
            ComputeInformationBound(vehicle, layout, road, options);
        const double worst = *std::max_element(b.damper_std.begin(), b.damper_std.end());
        fmt::print("| {} | {:g}-{:g} | {} |{}{} {:.0f} % |\n", DescribeRoad(road), low,
                   high, unknown ? "unknown" : "levels only", Percent(b.spring_std),
                   Percent(b.damper_std),
                   100 * (1 - std::exp(-kDetectableSigmas * worst)));
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 600;
  if (!(duration > 0)) {
    fmt::print(stderr, "usage: information_bound [duration_s=600]\n");
    return 2;
  }
  fmt::print("Lower bound of the std of the relative error of k and c, %.\n");
  for (const char* name : {"reference_sedan", "midsize_suv"})
    PrintVehicle(name, duration);
  return 0;
}
