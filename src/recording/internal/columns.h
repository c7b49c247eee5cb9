// The names and units in a recording's header (CSV columns or MATLAB variables): which
// column is time and in what unit, which are the wanted channels, what is left over.
#ifndef SUSPCAL_RECORDING_INTERNAL_COLUMNS_H_
#define SUSPCAL_RECORDING_INTERNAL_COLUMNS_H_

#include <string>
#include <string_view>
#include <vector>

#include "suspcal/recording/recording.h"

namespace suspcal::internal {

// The factor from `unit` to SI for `quantity`; false for a unit it cannot be in.
bool UnitFactor(Quantity quantity, const std::string& unit, double* factor);
// The units a quantity may be in, for messages: "m/s2, g, mg".
std::string KnownUnits(Quantity quantity);
// The same as a list: the candidates of a unit mistake.
std::vector<std::string> UnitNames(Quantity quantity);
// "m/s²" or "rad/s".
const char* SiUnit(Quantity quantity);
// Seconds per `unit` of a time column.
double SecondsPer(TimeUnit unit);

// A header cell "name [unit]" or "name (unit)": the name and the unit ("" if none).
struct ColumnName {
  std::string name;
  std::string unit;
};
ColumnName SplitColumnName(std::string_view header);

// True for a time column: time, t or timestamp in any case, with an optional unit as
// a bracket or a suffix (Time_ms, time [us], t(s)). `unit` gets its unit or
// kFromHeader when it names none. Throws Error (bad input) naming `where` for a time
// column in a unit that is not s, ms or us.
bool IsTimeColumn(std::string_view header, const std::string& where, TimeUnit* unit);

// True for a speed column: speed, vehicle_speed or velocity in any case, with an
// optional unit (speed_kmh, speed [km/h], v(m/s)); `factor` gets the unit's m/s (m/s
// without one). Throws Error (bad input) naming `where` for a unit that is not m/s,
// km/h or mph.
bool IsSpeedColumn(std::string_view header, const std::string& where, double* factor);

// Where the wanted channels, the time and the speed are among a file's columns.
struct ColumnMap {
  int time_column = -1;
  TimeUnit header_time_unit = TimeUnit::kFromHeader;
  int speed_column = -1;
  std::string speed_name;
  double speed_factor = 1;  // m/s per unit of the speed column
  std::vector<int> channel_columns;        // per wanted channel
  std::vector<std::string> header_units;   // per wanted channel, "" if none
  std::vector<std::string> ignored;        // the columns neither time nor wanted
};

// Maps `wanted` onto `names` (a column matches by its whole text or by its name without
// the unit). `where` ("file:line"), `noun` ("column", "variable") and `place` ("the
// header") go into the messages for a duplicate, an empty name or a missing channel.
ColumnMap MapColumns(const std::vector<std::string>& names,
                     const std::vector<std::string>& wanted, const std::string& where,
                     const std::string& noun, const std::string& place);

}  // namespace suspcal::internal

#endif  // SUSPCAL_RECORDING_INTERNAL_COLUMNS_H_
