#include "suspcal/fleet/fleet_io.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

#include "internal/json_io.h"
#include "suspcal/error.h"
#include "suspcal/health/calibration_io.h"
#include "suspcal/health/health.h"

namespace suspcal {
namespace {

double SpreadField(const nlohmann::json& doc, const char* key, double fallback,
                   const std::string& path) {
  return doc.contains(key) ? internal::RequireFinite(doc, key, "", path) : fallback;
}

}  // namespace

ManufacturingSpread ReadSpread(const std::string& path) {
  const nlohmann::json doc = internal::ParseJson(internal::ReadTextFile(path), path);
  internal::RequireObject(doc, "", path);
  internal::RejectUnknownKeys(doc, {"spring", "damper", "mass", "distribution"}, "",
                              path);
  ManufacturingSpread s;
  s.spring = SpreadField(doc, "spring", s.spring, path);
  s.damper = SpreadField(doc, "damper", s.damper, path);
  s.mass = SpreadField(doc, "mass", s.mass, path);
  if (doc.contains("distribution")) {
    const nlohmann::json& d = doc["distribution"];
    if (d == "uniform") {
      s.distribution = SpreadDistribution::kUniform;
    } else if (d == "normal") {
      s.distribution = SpreadDistribution::kNormal;
    } else {
      ThrowBadInput(fmt::format(
          "{}: distribution must be \"uniform\" or \"normal\", got {}", path, internal::Quote(d)));
    }
  }
  std::string error;
  if (!s.IsValid(&error)) ThrowBadInput(path + ": " + error);
  return s;
}

void WriteJointCalibration(const std::string& path,
                           const JointCalibrationSummary& summary) {
  nlohmann::ordered_json doc;
  doc["vehicle"] = summary.vehicle;
  doc["vehicles"] = summary.vehicles.size();
  doc["parameters"] = summary.parameters;
  doc["residuals"] = summary.residuals;
  doc["rounds"] = summary.rounds;
  doc["iterations"] = summary.iterations;
  doc["converged"] = summary.converged;
  doc["seconds"] = summary.seconds;
  doc["linear_solver"] = summary.linear_solver;
  for (const FleetPartEstimate& p : summary.fleet) {
    doc["fleet"][p.name] = {
        {"nominal", p.nominal}, {"mean", p.mean}, {"spread", p.spread}, {"tied", p.tied}};
  }
  doc["untied"] = nlohmann::ordered_json::array();
  for (const JointCalibrationSummary::Untied& u : summary.untied) {
    doc["untied"].push_back({{"source", u.source}, {"part", u.part}, {"z", u.z}});
  }
  internal::WriteJsonAtomically(path, doc, 2);
}

void WriteJointFit(const std::string& dir, const std::vector<std::string>& names,
                   const Vehicle& nominal, const JointCalibrationSummary& summary) {
  if (names.size() != summary.vehicles.size())
    ThrowBadInput("WriteJointFit: one name per vehicle is needed");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec)
    ThrowBadInput(fmt::format("cannot create the folder {}: {}", dir, ec.message()));
  for (size_t k = 0; k < names.size(); ++k) {
    const CalibrationSummary& fitted = summary.vehicles[k];
    WriteCalibration(dir + "/" + names[k] + ".joint.json", summary.recordings[k], fitted,
                     AssessHealth(fitted, nominal, HealthOptions()));
  }
  WriteJointCalibration(dir + "/joint.json", summary);
}

}  // namespace suspcal
