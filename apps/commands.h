// The subcommands of the suspcal tool. Each Add*Command registers its options on `root`
// and a callback that calls the library and prints the result.
#ifndef SUSPCAL_APPS_COMMANDS_H_
#define SUSPCAL_APPS_COMMANDS_H_

#include <CLI/CLI.hpp>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "suspcal/calibration/spectral_calibration.h"
#include "suspcal/identification/identification.h"
#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal::apps {

void AddModesCommand(CLI::App& root);
void AddSimulateCommand(CLI::App& root);
void AddIdentifyCommand(CLI::App& root);
void AddCalibrateCommand(CLI::App& root);
void AddBaselineCommand(CLI::App& root);
void AddFleetCommand(CLI::App& root);
void AddJointCommand(CLI::App& root);
void AddMonitorCommand(CLI::App& root);

// Parses --band LOW:HIGH (Hz) into the options; throws Error (bad input) otherwise.
void ParseBand(const std::string& text, IdentificationOptions* options);
// "A:B" into *first, *second; bad input naming `flag` and the expected `form`
// otherwise.
void ParsePair(const std::string& text, const std::string& flag, const std::string& form,
               double* first, double* second);
// "LOW:HIGH" in Hz into *low, *high; bad input naming `flag` otherwise.
void ParseRange(const std::string& text, const std::string& flag, double* low,
                double* high);

// An output file and the option that names it.
struct NamedPath {
  std::string flag;  // "-o", "--truth"
  std::string path;  // "" when not asked for
};
// Before a command computes: throws Error (bad input) when an output is a directory,
// goes into a directory that does not exist or cannot be written, is one of `inputs`
// (the same file by device and inode, whatever its name) or is another output.
void CheckFiles(const std::vector<std::string>& inputs,
                const std::vector<NamedPath>& outputs);

// The check of a --seed: a whole number 0 .. 2^64 - 1 in digits (CLI11 would wrap -1
// and larger numbers silently).
CLI::Validator SeedValidator();

// Registers how to read a recording: --fs, --units, --time-unit, --max-gap and
// --keep-transients.
void AddRecordingOptions(CLI::App* cmd, RecordingOptions* options);

// The names of --time-unit: s, ms, us.
const std::map<std::string, TimeUnit>& TimeUnitNames();

// Registers --speed and --input-delay (mutually exclusive) on `cmd`: the road input's
// front-to-rear delay that the identification skips.
void AddInputDelayOptions(CLI::App* cmd, std::optional<double>* speed,
                          IdentificationOptions* options);
// Sets options->input_delay_s = wheelbase / speed for --speed > 0; throws Error (bad
// input) for a negative speed or a speed without a vehicle (null).
void ApplySpeed(double speed, const Vehicle* vehicle, IdentificationOptions* options);

// --free-masses and --known-masses of the spectral fit; neither leaves `masses` at its
// default (free at speed).
void AddMassFitOptions(CLI::App* cmd, MassFit* masses);

// The exit status of a command whose result is not an error: 0, or kNoVerdictStatus
// when a calibration could not reach a verdict on the car.
inline constexpr int kNoVerdictStatus = 3;
void SetExitStatus(int status);
int ExitStatus();

// Help text for --vehicle, listing the shipped names.
std::string VehicleOptionHelp();
// The layout file if given, else one sensor above each wheel.
SensorLayout LayoutOrCorners(const std::string& layout_path, const Vehicle& vehicle);

}  // namespace suspcal::apps

#endif  // SUSPCAL_APPS_COMMANDS_H_
