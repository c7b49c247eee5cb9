#include "recording/internal/columns.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <set>

#include "suspcal/error.h"

namespace suspcal::internal {
namespace {

std::string Lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

struct NamedUnit {
  const char* name;
  double factor;
};

constexpr NamedUnit kAccelerationUnits[] = {
    {"m/s2", 1.0}, {"m/s^2", 1.0}, {"m/s²", 1.0}, {"g", 9.80665}, {"mg", 9.80665e-3}};
constexpr NamedUnit kAngularRateUnits[] = {
    {"rad/s", 1.0}, {"deg/s", 0.017453292519943295}, {"°/s", 0.017453292519943295}};

}  // namespace

bool UnitFactor(Quantity quantity, const std::string& unit, double* factor) {
  const std::string u = Lower(unit);
  auto find = [&](const auto& table) {
    for (const NamedUnit& known : table) {
      if (u == known.name) {
        *factor = known.factor;
        return true;
      }
    }
    return false;
  };
  return quantity == Quantity::kAngularRate ? find(kAngularRateUnits)
                                            : find(kAccelerationUnits);
}

std::string KnownUnits(Quantity quantity) {
  return quantity == Quantity::kAngularRate ? "rad/s, deg/s" : "m/s2, g, mg";
}

std::vector<std::string> UnitNames(Quantity quantity) {
  if (quantity == Quantity::kAngularRate) return {"rad/s", "deg/s"};
  return {"m/s2", "g", "mg"};
}

const char* SiUnit(Quantity quantity) {
  return quantity == Quantity::kAngularRate ? "rad/s" : "m/s²";
}

double SecondsPer(TimeUnit unit) {
  switch (unit) {
    case TimeUnit::kMilliseconds:
      return 1e-3;
    case TimeUnit::kMicroseconds:
      return 1e-6;
    default:
      return 1.0;
  }
}

ColumnName SplitColumnName(std::string_view header) {
  header = Trim(header);
  for (const auto& [open, close] : {std::pair{'[', ']'}, std::pair{'(', ')'}}) {
    const size_t at = header.find(open);
    if (at != std::string_view::npos && at > 0 && header.back() == close) {
      return {std::string(Trim(header.substr(0, at))),
              std::string(Trim(header.substr(at + 1, header.size() - at - 2)))};
    }
  }
  return {std::string(header), ""};
}

bool IsTimeColumn(std::string_view header, const std::string& where, TimeUnit* unit) {
  ColumnName column = SplitColumnName(header);
  std::string name = Lower(column.name);
  if (column.unit.empty()) {
    const size_t underscore = name.rfind('_');
    if (underscore != std::string::npos) {
      column.unit = name.substr(underscore + 1);
      name.resize(underscore);
    }
  }
  if (name != "time" && name != "t" && name != "timestamp") return false;
  *unit = TimeUnit::kFromHeader;
  if (!column.unit.empty() && !ParseTimeUnit(Lower(column.unit), unit)) {
    ThrowBadInput(fmt::format("{}: time column {} is in {}: the time must be in s, ms or us",
                              where, header, column.unit));
  }
  return true;
}

bool IsSpeedColumn(std::string_view header, const std::string& where, double* factor) {
  ColumnName column = SplitColumnName(header);
  std::string name = Lower(column.name);
  for (const char* suffix : {"_m_s", "_mps", "_kmh", "_km_h", "_mph"}) {
    const std::string s(suffix);
    if (column.unit.empty() && name.size() > s.size() &&
        name.compare(name.size() - s.size(), s.size(), s) == 0) {
      column.unit = s.substr(1);
      name.resize(name.size() - s.size());
    }
  }
  if (name != "speed" && name != "vehicle_speed" && name != "velocity") return false;
  const std::string unit = Lower(column.unit);
  if (unit.empty() || unit == "m/s" || unit == "m_s" || unit == "mps") {
    *factor = 1.0;
  } else if (unit == "km/h" || unit == "kmh" || unit == "km_h") {
    *factor = 1 / 3.6;
  } else if (unit == "mph") {
    *factor = 0.44704;
  } else {
    ThrowBadInput(fmt::format("{}: speed column {} is in {}: the speed must be in m/s, "
                              "km/h or mph",
                              where, header, column.unit));
  }
  return true;
}

ColumnMap MapColumns(const std::vector<std::string>& names,
                     const std::vector<std::string>& wanted, const std::string& where,
                     const std::string& noun, const std::string& place) {
  ColumnMap map;
  std::set<std::string> seen;
  std::vector<ColumnName> split;
  for (size_t c = 0; c < names.size(); ++c) {
    if (Trim(names[c]).empty()) {
      ThrowBadInput(
          fmt::format("{}: {} {} of {} has no name", where, noun, c + 1, place));
    }
    if (!seen.insert(names[c]).second) {
      ThrowBadInput(fmt::format("{}: channel name {} appears twice in {}", where,
                                names[c], place));
    }
    split.push_back(SplitColumnName(names[c]));
    TimeUnit unit;
    double factor;
    if (map.time_column < 0 && IsTimeColumn(names[c], where, &unit)) {
      map.time_column = static_cast<int>(c);
      map.header_time_unit = unit;
    } else if (map.speed_column < 0 && IsSpeedColumn(names[c], where, &factor)) {
      map.speed_column = static_cast<int>(c);
      map.speed_name = names[c];
      map.speed_factor = factor;
    }
  }
  std::vector<bool> used(names.size(), false);
  if (map.time_column >= 0) used[map.time_column] = true;
  if (map.speed_column >= 0) used[map.speed_column] = true;
  for (const std::string& channel : wanted) {
    auto at = std::find(names.begin(), names.end(), channel);
    if (at == names.end()) {
      const auto by_name = std::find_if(split.begin(), split.end(), [&](const ColumnName& n) {
        return n.name == channel;
      });
      at = names.begin() + (by_name - split.begin());
    }
    if (at == names.end()) {
      std::string have;
      for (const std::string& n : names) have += (have.empty() ? "" : ", ") + n;
      ThrowBadInput(fmt::format("{}: no channel {} in {} (have: {}); use --layout to "
                                "name other channels",
                                where, channel, place, have));
    }
    const size_t c = at - names.begin();
    map.channel_columns.push_back(static_cast<int>(c));
    map.header_units.push_back(split[c].unit);
    used[c] = true;
  }
  for (size_t c = 0; c < names.size(); ++c) {
    if (!used[c]) map.ignored.push_back(names[c]);
  }
  return map;
}

}  // namespace suspcal::internal
