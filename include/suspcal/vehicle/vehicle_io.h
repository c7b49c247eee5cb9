// The vehicle stage's files: vehicle files (and the shipped vehicles compiled into the
// library), sensor layouts and the modes of a vehicle (docs/model.md §1, §5).
#ifndef SUSPCAL_VEHICLE_VEHICLE_IO_H_
#define SUSPCAL_VEHICLE_VEHICLE_IO_H_

#include <string>
#include <vector>

#include "suspcal/vehicle/layout.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle.h"

namespace suspcal {

// Reads a vehicle from a JSON file (format in docs/model.md §1), or, when `name_or_path`
// is the name of a shipped vehicle ("reference", "reference_sedan", ...), from the copy
// compiled into the library. Throws Error (bad input) naming the file and the field for
// a missing, non-numeric, non-finite, zero or negative value, or an unknown field.
Vehicle ReadVehicle(const std::string& name_or_path);

// Parses vehicle JSON text; `source` names it in error messages.
Vehicle ParseVehicleJson(const std::string& text, const std::string& source);

// The vehicle as JSON text in the format ReadVehicle reads.
std::string VehicleToJson(const Vehicle& vehicle);

// Writes VehicleToJson(vehicle) to `path`, whole or not at all. Throws Error naming the
// file when it cannot be written.
void WriteVehicle(const std::string& path, const Vehicle& vehicle);

// Names of the vehicles compiled into the library; "reference" is an alias of
// "reference_sedan".
std::vector<std::string> ShippedVehicleNames();

// Reads a layout file: {"sensors": [{"name": "S1", "x": 1.0, "y": 0.7}, ...]}
// (x forward of the CG, y left, metres). Throws Error (bad input) naming the file and
// the field on a malformed entry, a duplicate name or a non-finite position.
SensorLayout ReadLayout(const std::string& path);

// Writes {"vehicle", "sensors", "modes": [{"label", "frequency_hz", "damping_ratio",
// "shape": {"FL": [re, im], ...}}]} to `path`, whole or not at all.
void WriteModes(const std::string& path, const std::string& vehicle_name,
                const SensorLayout& layout, const std::vector<Mode>& modes);

}  // namespace suspcal

#endif  // SUSPCAL_VEHICLE_VEHICLE_IO_H_
