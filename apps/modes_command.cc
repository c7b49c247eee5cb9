// suspcal modes: the analytic modes of a vehicle model.
#include <fmt/format.h>

#include <complex>
#include <iostream>
#include <memory>

#include "apps/commands.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal::apps {
namespace {

struct ModesArgs {
  std::string vehicle = "reference";
  std::string layout;
  std::string output;
};

void PrintModes(const Vehicle& vehicle, const SensorLayout& layout,
                const std::vector<Mode>& modes) {
  std::cout << fmt::format(
      "Modes of {} (7-DOF model; shape = displacement at the sensors, "
      "|amplitude| and phase in degrees)\n",
      vehicle.name);
  std::string header = fmt::format("  {:<8} {:>9} {:>8}", "mode", "f [Hz]", "zeta");
  for (const Sensor& s : layout.sensors) header += fmt::format(" {:>13}", s.name);
  std::cout << header << "\n";
  for (const Mode& mode : modes) {
    std::string row = fmt::format("  {:<8} {:>9.3f} {:>8.3f}", ModeLabelName(mode.label),
                                  mode.frequency_hz, mode.damping_ratio);
    for (Eigen::Index s = 0; s < mode.shape.size(); ++s) {
      row += fmt::format(" {:>6.3f} {:>5.0f}°", std::abs(mode.shape(s)),
                         std::arg(mode.shape(s)) * 180.0 / 3.141592653589793);
    }
    std::cout << row << "\n";
  }
}

}  // namespace

void AddModesCommand(CLI::App& root) {
  auto args = std::make_shared<ModesArgs>();
  CLI::App* cmd = root.add_subcommand(
      "modes",
      "Natural frequencies, damping ratios and mode shapes of the vehicle model");
  cmd->add_option("--vehicle", args->vehicle, VehicleOptionHelp())->capture_default_str();
  cmd->add_option(
      "--layout", args->layout,
      "sensor layout JSON {\"sensors\": [{\"name\", \"x\", \"y\"}]} (m, x forward "
      "of the CG, y left), with \"kind\" angular_rate (\"axis\" pitch or roll) or "
      "wheel_acceleration (\"corner\") for other sensors (docs/model.md §8); default: "
      "one sensor above each wheel");
  cmd->add_option("-o,--output", args->output, "write the modes as JSON to this file");
  cmd->callback([args] {
    CheckFiles({args->vehicle, args->layout}, {{"-o", args->output}});
    const Vehicle vehicle = ReadVehicle(args->vehicle);
    const SensorLayout layout = LayoutOrCorners(args->layout, vehicle);
    const std::vector<Mode> modes = ComputeModes(vehicle, layout);
    PrintModes(vehicle, layout, modes);
    if (!args->output.empty()) {
      WriteModes(args->output, vehicle.name, layout, modes);
      std::cout << "wrote " << args->output << "\n";
    }
  });
}

}  // namespace suspcal::apps
