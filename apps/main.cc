// suspcal: suspension calibration and condition monitoring from body vibration.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <iostream>

#include "apps/commands.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal::apps {
namespace {
int exit_status = 0;
}  // namespace

void SetExitStatus(int status) { exit_status = status; }
int ExitStatus() { return exit_status; }

std::string VehicleOptionHelp() {
  std::string names;
  for (const std::string& name : ShippedVehicleNames())
    names += (names.empty() ? "" : ", ") + name;
  return "vehicle JSON file, or a shipped vehicle: " + names;
}

SensorLayout LayoutOrCorners(const std::string& layout_path, const Vehicle& vehicle) {
  return layout_path.empty() ? CornerLayout(vehicle) : ReadLayout(layout_path);
}

}  // namespace suspcal::apps

int main(int argc, char** argv) {
  CLI::App app{
      "suspcal: vehicle-suspension calibration and condition monitoring from "
      "body vibration"};
  app.require_subcommand(1);
  suspcal::apps::AddModesCommand(app);
  suspcal::apps::AddSimulateCommand(app);
  suspcal::apps::AddIdentifyCommand(app);
  suspcal::apps::AddCalibrateCommand(app);
  suspcal::apps::AddBaselineCommand(app);
  suspcal::apps::AddFleetCommand(app);
  suspcal::apps::AddJointCommand(app);
  suspcal::apps::AddMonitorCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help is a "parse error" with exit code 0; any real one is bad input.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const suspcal::Error& e) {
    std::cerr << "suspcal: error: " << e.what() << "\n";
    return e.exit_status();
  } catch (const std::exception& e) {
    std::cerr << "suspcal: internal error: " << e.what() << "\n";
    return 1;
  }
  return suspcal::apps::ExitStatus();
}
