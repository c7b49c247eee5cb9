#include "problems/problem_instance.h"

#include <fmt/format.h>

#include <cmath>

#include "internal/embedded_files.h"
#include "internal/json_io.h"
#include "suspcal/error.h"
#include "suspcal/simulation/road.h"
#include "suspcal/vehicle/fault.h"
#include "suspcal/vehicle/vehicle_io.h"

namespace suspcal::internal {
// Generated from problems/instances (cmake/embed_json.cmake).
const std::vector<EmbeddedFile>& ProblemInstanceFiles();
}  // namespace suspcal::internal

namespace suspcal::problems {
namespace {

// The "truth" block must be the vehicle with the faults applied: the file states the
// answer so a reader need not compute it, and this check keeps the two in step.
void CheckTruth(const nlohmann::json& truth, const Vehicle& expected,
                const std::string& source) {
  internal::RequireObject(truth, "truth", source);
  for (Corner c : kAllCorners) {
    const std::string where = fmt::format("truth.{}", CornerName(c));
    if (!truth.contains(CornerName(c)))
      ThrowBadInput(fmt::format("{}: {} is missing", source, where));
    const nlohmann::json& corner = truth[CornerName(c)];
    internal::RequireObject(corner, where, source);
    internal::RejectUnknownKeys(corner, {"spring_stiffness", "damper_coefficient"}, where,
                                source);
    const double k = internal::RequirePositive(corner, "spring_stiffness", where, source);
    const double d =
        internal::RequirePositive(corner, "damper_coefficient", where, source);
    constexpr double kTolerance = 1e-6;
    if (std::abs(k / expected.corner(c).spring_stiffness - 1) > kTolerance ||
        std::abs(d / expected.corner(c).damper_coefficient - 1) > kTolerance) {
      ThrowBadInput(
          fmt::format("{}: {} disagrees with the vehicle and its faults (expected "
                      "k {:g}, c {:g})",
                      source, where, expected.corner(c).spring_stiffness,
                      expected.corner(c).damper_coefficient));
    }
  }
}

ProblemInstance ParseInstance(const std::string& text, const std::string& source) {
  const nlohmann::json doc = internal::ParseJson(text, source);
  internal::RequireObject(doc, "the instance", source);
  internal::RejectUnknownKeys(
      doc,
      {"name", "description", "vehicle", "road", "speed_m_s", "duration_s",
       "sample_rate_hz", "snr_db", "faults", "seed", "truth"},
      "the instance", source);
  auto text_field = [&](const char* key) {
    return internal::RequireString(doc, key, "", source);
  };
  ProblemInstance p;
  p.name = text_field("name");
  p.description = text_field("description");
  p.nominal = ReadVehicle(text_field("vehicle"));
  SimulationOptions& s = p.simulation;
  s.road = ParseRoad(text_field("road"),
                     internal::RequireFinite(doc, "speed_m_s", "", source));
  s.duration_s = internal::RequirePositive(doc, "duration_s", "", source);
  s.sample_rate_hz = internal::RequirePositive(doc, "sample_rate_hz", "", source);
  s.noise_snr_db = internal::RequireFinite(doc, "snr_db", "", source);
  if (!doc.contains("seed") || !doc["seed"].is_number_unsigned()) {
    ThrowBadInput(fmt::format("{}: seed must be a non-negative integer", source));
  }
  s.seed = doc["seed"].get<std::uint64_t>();
  if (!doc.contains("faults") || !doc["faults"].is_array()) {
    ThrowBadInput(
        fmt::format("{}: faults must be an array of \"FL:damper:0.5\" strings", source));
  }
  for (const nlohmann::json& f : doc["faults"]) {
    if (!f.is_string())
      ThrowBadInput(fmt::format("{}: faults must hold strings", source));
    s.faults.push_back(ParseFault(f.get<std::string>()));
  }
  p.truth = ApplyFaults(p.nominal, s.faults);
  if (!doc.contains("truth")) ThrowBadInput(fmt::format("{}: truth is missing", source));
  CheckTruth(doc["truth"], p.truth, source);
  std::string error;
  if (!s.IsValid(&error)) ThrowBadInput(fmt::format("{}: {}", source, error));
  return p;
}

}  // namespace

ProblemInstance ReadProblemInstance(const std::string& name) {
  for (const internal::EmbeddedFile& file : internal::ProblemInstanceFiles()) {
    if (name == file.name) {
      ProblemInstance p =
          ParseInstance(file.text, fmt::format("problem instance {}", name));
      if (p.name != name) {
        ThrowBadInput(fmt::format("problem instance {} calls itself {}", name, p.name));
      }
      return p;
    }
  }
  std::string names;
  for (const std::string& n : ProblemInstanceNames())
    names += (names.empty() ? "" : ", ") + n;
  ThrowBadInput(
      fmt::format("no problem instance called '{}'; there are: {}", name, names));
}

std::vector<std::string> ProblemInstanceNames() {
  std::vector<std::string> names;
  for (const internal::EmbeddedFile& file : internal::ProblemInstanceFiles()) {
    names.emplace_back(file.name);
  }
  return names;
}

}  // namespace suspcal::problems
