#include "suspcal/health/calibration_io.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "internal/json_io.h"
#include "recording/internal/record_json.h"
#include "vehicle/internal/serialize.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/fault.h"

namespace suspcal {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

nlohmann::ordered_json Number(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json();
}

nlohmann::ordered_json PartJson(const PartHealth& h) {
  return {{"change", Number(h.change)},
          {"change_std", Number(h.change_std)},
          {"determined", h.determined},
          {"at_lower_bound", h.at_lower_bound},
          {"at_upper_bound", h.at_upper_bound},
          {"unresolved", h.unresolved},
          {"above_reference", h.above_reference},
          {"flagged", h.flagged},
          {"severity", h.flagged ? nlohmann::ordered_json(h.severity_percent)
                                 : nlohmann::ordered_json()}};
}

nlohmann::ordered_json ModeFitJson(const ModeFit& m) {
  nlohmann::ordered_json shape = nlohmann::ordered_json::array();
  for (Eigen::Index s = 0; s < m.identified.shape.size(); ++s) {
    shape.push_back({m.identified.shape(s).real(), m.identified.shape(s).imag()});
  }
  nlohmann::ordered_json j;
  j["label"] =
      m.label.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(m.label);
  j["frequency_hz"] = m.identified.frequency_hz;
  j["frequency_std"] = Number(m.identified.frequency_std);
  j["damping_ratio"] = m.identified.damping_ratio;
  j["damping_ratio_std"] = Number(m.identified.damping_ratio_std);
  j["shape"] = shape;
  j["used"] = m.used;
  if (!m.label.empty()) {
    j["model_frequency_hz"] = m.model_frequency_hz;
    j["model_damping_ratio"] = m.model_damping_ratio;
    j["mac"] = m.mac;
  }
  return j;
}

void ReadPart(const nlohmann::json& corner, const char* key, const std::string& where,
              const std::string& source, double* value, double* std_dev) {
  *value = internal::RequirePositive(corner, key, where, source);
  const std::string std_key = std::string(key) + "_std";
  if (corner.contains(std_key) && corner[std_key].is_null()) {
    *std_dev = kInf;  // the calibration did not determine it
  } else {
    *std_dev = internal::RequirePositive(corner, std_key, where, source);
  }
}

// A sigma that may be null (not computed): NaN then.
double OptionalStd(const nlohmann::json& object, const char* key,
                   const std::string& where, const std::string& source) {
  if (object.contains(key) && object[key].is_null()) return std::nan("");
  return internal::RequirePositive(object, key, where, source);
}

SensorLayout ReadSensors(const nlohmann::json& sensors, const std::string& source) {
  if (!sensors.is_array()) ThrowBadInput(source + ": sensors must be an array");
  SensorLayout layout;
  for (size_t k = 0; k < sensors.size(); ++k) {
    const std::string where = fmt::format("sensors[{}]", k);
    layout.sensors.push_back(internal::SensorFromJson(sensors[k], where, source));
  }
  std::string error;
  if (!layout.IsValid(&error)) ThrowBadInput(source + ": sensors: " + error);
  return layout;
}

Eigen::VectorXcd ReadShape(const nlohmann::json& mode, const std::string& where,
                           int sensors, const std::string& source) {
  if (!mode.contains("shape") || !mode["shape"].is_array() ||
      static_cast<int>(mode["shape"].size()) != sensors) {
    ThrowBadInput(
        fmt::format("{}: {}.shape must be an array of {} [re, im] pairs, one "
                    "per sensor",
                    source, where, sensors));
  }
  Eigen::VectorXcd shape(sensors);
  for (int s = 0; s < sensors; ++s) {
    const nlohmann::json& z = mode["shape"][s];
    if (!z.is_array() || z.size() != 2 || !z[0].is_number() || !z[1].is_number() ||
        !std::isfinite(z[0].get<double>()) || !std::isfinite(z[1].get<double>())) {
      ThrowBadInput(fmt::format("{}: {}.shape[{}] must be a finite [re, im] pair", source,
                                where, s));
    }
    shape(s) = {z[0].get<double>(), z[1].get<double>()};
  }
  return shape;
}

std::vector<ModeFit> ReadModes(const nlohmann::json& modes, int sensors,
                               const std::string& source) {
  if (!modes.is_array()) ThrowBadInput(source + ": modes must be an array");
  std::vector<ModeFit> out;
  for (size_t k = 0; k < modes.size(); ++k) {
    const std::string where = fmt::format("modes[{}]", k);
    const nlohmann::json& m = modes[k];
    internal::RequireObject(m, where, source);
    ModeFit fit;
    if (m.contains("label") && !m["label"].is_null())
      fit.label = internal::RequireString(m, "label", where, source);
    fit.identified.frequency_hz =
        internal::RequirePositive(m, "frequency_hz", where, source);
    fit.identified.frequency_std = OptionalStd(m, "frequency_std", where, source);
    fit.identified.damping_ratio =
        internal::RequirePositive(m, "damping_ratio", where, source);
    fit.identified.damping_ratio_std = OptionalStd(m, "damping_ratio_std", where, source);
    fit.identified.shape = ReadShape(m, where, sensors, source);
    if (!m.contains("used") || !m["used"].is_boolean())
      ThrowBadInput(fmt::format("{}: {}.used must be true or false", source, where));
    fit.used = m["used"].get<bool>();
    out.push_back(std::move(fit));
  }
  return out;
}

// The position of `name` among the 8 corner values (springs FL..RR, then dampers), -1
// for another value.
int CornerValueIndex(const std::string& name) {
  for (Corner c : kAllCorners) {
    if (name == ParameterName(c, Part::kSpring)) return Index(c);
    if (name == ParameterName(c, Part::kDamper)) return kNumCorners + Index(c);
  }
  return -1;
}

// The correlation of the 8 corner values from the names of `parameters` and the rows of
// `correlation` (an n x n matrix in their order): the block of those 8 when there are
// more (the masses a spectral fit freed), which is the correlation of their marginal
// distribution; empty when one of the 8 is missing.
Eigen::MatrixXd CornerCorrelation(const std::vector<std::string>& names,
                                  const Eigen::MatrixXd& correlation) {
  constexpr int kValues = 2 * kNumCorners;
  if (correlation.rows() != static_cast<Eigen::Index>(names.size())) return {};
  std::vector<int> row_of(kValues, -1);  // each corner value's row in `correlation`
  for (size_t i = 0; i < names.size(); ++i) {
    const int at = CornerValueIndex(names[i]);
    if (at >= 0) row_of[at] = static_cast<int>(i);
  }
  if (std::find(row_of.begin(), row_of.end(), -1) != row_of.end()) return {};
  Eigen::MatrixXd out(kValues, kValues);
  for (int i = 0; i < kValues; ++i)
    for (int j = 0; j < kValues; ++j) out(i, j) = correlation(row_of[i], row_of[j]);
  return out;
}

Eigen::MatrixXd ReadCornerCorrelation(const nlohmann::json& doc,
                                      const std::string& path) {
  const nlohmann::json& parameters = doc["parameters"];
  const nlohmann::json& rows = doc["correlation"];
  if (!parameters.is_array() || !rows.is_array() || rows.size() != parameters.size()) {
    ThrowBadInput(path + ": parameters and correlation must be arrays of one size");
  }
  std::vector<std::string> names;
  for (size_t i = 0; i < parameters.size(); ++i) {
    names.push_back(internal::RequireString(parameters[i], "name",
                                            fmt::format("parameters[{}]", i), path));
  }
  const Eigen::Index n = static_cast<Eigen::Index>(names.size());
  Eigen::MatrixXd correlation(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const nlohmann::json& row = rows[i];
    if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != n) {
      ThrowBadInput(fmt::format("{}: correlation[{}] must hold {} numbers", path, i, n));
    }
    for (Eigen::Index j = 0; j < n; ++j) {
      if (!row[j].is_number() || !(std::abs(row[j].get<double>()) <= 1 + 1e-9)) {
        ThrowBadInput(fmt::format("{}: correlation[{}][{}] must be a number in [-1, 1]",
                                  path, i, j));
      }
      correlation(i, j) = row[j].get<double>();
    }
  }
  return CornerCorrelation(names, correlation);
}

std::vector<AdequacyFinding> ReadFindings(const nlohmann::json& findings,
                                          const std::string& source) {
  if (!findings.is_array()) ThrowBadInput(source + ": reasons must be an array");
  std::vector<AdequacyFinding> out;
  for (size_t k = 0; k < findings.size(); ++k) {
    const std::string where = fmt::format("reasons[{}]", k);
    internal::RequireObject(findings[k], where, source);
    out.push_back({internal::RequireString(findings[k], "reason", where, source),
                   internal::RequireString(findings[k], "message", where, source)});
  }
  return out;
}

nlohmann::ordered_json FindingsJson(const std::vector<AdequacyFinding>& findings) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const AdequacyFinding& f : findings)
    out.push_back({{"reason", f.reason}, {"message", f.message}});
  return out;
}

nlohmann::ordered_json AdequacyJson(const Adequacy& a) {
  nlohmann::ordered_json bands = nlohmann::ordered_json::array();
  for (const BandAdequacy& b : a.bands) {
    bands.push_back({{"low_hz", b.low_hz},
                     {"high_hz", b.high_hz},
                     {"mismatch", Number(b.mismatch)},
                     {"mismatch_limit", Number(b.mismatch_limit)},
                     {"power_db", b.power_db},
                     {"power_limit_db", Number(b.power_limit_db)}});
  }
  return {{"adequate", a.adequate()},
          {"converged", a.converged},
          {"mismatch", Number(a.mismatch)},
          {"mismatch_limit", Number(a.mismatch_limit)},
          {"bands", bands},
          {"findings", FindingsJson(a.findings)}};
}

// A sigma, or null for a value the data did not determine.
nlohmann::ordered_json StdJson(const ParameterEstimate& e) {
  return e.determined ? Number(e.std_dev) : nlohmann::ordered_json();
}

}  // namespace


void WriteCalibration(const std::string& path, const std::string& recording,
                      const CalibrationSummary& calibration, const HealthAssessment& health,
                      const RecordingInfo* record, const RoadDelay* road_delay) {
  nlohmann::ordered_json doc;
  doc["vehicle"] = calibration.fitted.name;
  doc["recording"] = recording;
  doc["verdict"] = VerdictName(health.verdict);
  doc["reasons"] = FindingsJson(health.reasons);
  doc["advice"] = health.advice;
  if (record != nullptr) doc["record"] = internal::RecordJson(*record);
  if (road_delay != nullptr) {
    doc["road"]["search"] = {{"found", road_delay->found},
                             {"delay_s", road_delay->delay_s},
                             {"delay_std_s", Number(road_delay->std_s)},
                             {"deviance_gain", road_delay->deviance_gain},
                             {"at_range_end", road_delay->at_range_end}};
  }
  if (calibration.road_delay) {
    doc["road"]["fitted_delay_s"] = calibration.road_delay->value;
    doc["road"]["fitted_delay_std_s"] = StdJson(*calibration.road_delay);
  }
  for (const SpeedFit& f : calibration.speeds) {
    nlohmann::ordered_json entry = {{"speed_m_s", f.speed_m_s},
                                    {"duration_s", f.duration_s},
                                    {"stretches", f.stretches},
                                    {"mismatch", f.mismatch},
                                    {"adequate", f.adequate}};
    if (f.road_delay) {
      entry["fitted_delay_s"] = f.road_delay->value;
      entry["fitted_delay_std_s"] = StdJson(*f.road_delay);
    }
    doc["road"]["speeds"].push_back(entry);
  }
  if (calibration.road_delay_spread) {
    doc["road"]["delay_spread_s"] = calibration.road_delay_spread->value;
    doc["road"]["delay_spread_std_s"] = StdJson(*calibration.road_delay_spread);
  }
  for (Corner c : kAllCorners) {
    const ParameterEstimate* k = calibration.Find(ParameterName(c, Part::kSpring));
    const ParameterEstimate* d = calibration.Find(ParameterName(c, Part::kDamper));
    doc["corners"][CornerName(c)] = {{"spring_stiffness", k->value},
                                     {"spring_stiffness_std", StdJson(*k)},
                                     {"damper_coefficient", d->value},
                                     {"damper_coefficient_std", StdJson(*d)}};
  }
  for (Corner c : kAllCorners) {
    doc["health"][CornerName(c)] = {{"damper", PartJson(health.corner(c).damper)},
                                    {"spring", PartJson(health.corner(c).spring)}};
  }
  doc["sensors"] = internal::LayoutJson(calibration.layout);
  doc["modes"] = nlohmann::ordered_json::array();
  for (const ModeFit& m : calibration.modes) doc["modes"].push_back(ModeFitJson(m));
  nlohmann::ordered_json ambiguities = nlohmann::ordered_json::array();
  for (const Ambiguity& a : calibration.ambiguities) {
    nlohmann::ordered_json values;
    for (size_t k = 0; k < a.values.size(); ++k) {
      values[calibration.parameters[k].name] = a.values[k];
    }
    ambiguities.push_back({{"cost", a.cost}, {"values", values}});
  }
  doc["fit"] = {{"method", calibration.method},
                {"cost", calibration.cost},
                {"residuals", calibration.residuals},
                {"covariance_scale", calibration.covariance_scale},
                {"iterations", calibration.iterations},
                {"termination", calibration.termination},
                {"global_starts", calibration.global_starts},
                {"pairing_rounds", calibration.pairing_rounds},
                {"reweightings", calibration.reweightings},
                {"suspension_forces", calibration.suspension_forces},
                {"record_duration_s", Number(calibration.record_duration_s)},
                {"ambiguities", ambiguities},
                {"adequacy", AdequacyJson(calibration.adequacy)}};
  doc["parameters"] = nlohmann::ordered_json::array();
  for (const ParameterEstimate& p : calibration.parameters) {
    doc["parameters"].push_back({{"name", p.name},
                                 {"nominal", p.nominal},
                                 {"value", p.value},
                                 {"std", Number(p.std_dev)},
                                 {"determined", p.determined},
                                 {"at_bound", p.at_bound},
                                 {"at_lower_bound", p.at_lower_bound}});
  }
  nlohmann::ordered_json correlation = nlohmann::ordered_json::array();
  for (Eigen::Index i = 0; i < calibration.correlation.rows(); ++i) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (Eigen::Index j = 0; j < calibration.correlation.cols(); ++j) {
      row.push_back(Number(calibration.correlation(i, j)));
    }
    correlation.push_back(row);
  }
  doc["correlation"] = correlation;
  internal::WriteJsonAtomically(path, doc, 2);
}

CalibrationRecord ReadCalibration(const std::string& path) {
  const nlohmann::json doc = internal::ParseJson(internal::ReadTextFile(path), path);
  internal::RequireObject(doc, "", path);
  CalibrationRecord r;
  r.source = path;
  r.vehicle = internal::RequireString(doc, "vehicle", "", path);
  if (doc.contains("recording"))
    r.recording = internal::RequireString(doc, "recording", "", path);
  if (doc.contains("verdict")) {
    r.verdict = internal::RequireString(doc, "verdict", "", path);
    if (r.verdict != "healthy" && r.verdict != "faults" && r.verdict != "no_verdict") {
      ThrowBadInput(fmt::format(
          "{}: verdict must be healthy, faults or no_verdict, got '{}'", path, r.verdict));
    }
  }
  if (doc.contains("reasons")) r.reasons = ReadFindings(doc["reasons"], path);
  if (!doc.contains("corners")) ThrowBadInput(path + ": corners is missing");
  const nlohmann::json& corners = doc["corners"];
  internal::RequireObject(corners, "corners", path);
  for (Corner c : kAllCorners) {
    const std::string where = std::string("corners.") + CornerName(c);
    if (!corners.contains(CornerName(c)))
      ThrowBadInput(fmt::format("{}: {} is missing", path, where));
    const nlohmann::json& corner = corners[CornerName(c)];
    internal::RequireObject(corner, where, path);
    const int i = Index(c);
    ReadPart(corner, "spring_stiffness", where, path, &r.spring_stiffness[i],
             &r.spring_stiffness_std[i]);
    ReadPart(corner, "damper_coefficient", where, path, &r.damper_coefficient[i],
             &r.damper_coefficient_std[i]);
  }
  if (doc.contains("sensors")) r.layout = ReadSensors(doc["sensors"], path);
  if (doc.contains("modes")) {
    if (r.layout.size() == 0 && !doc["modes"].empty())
      ThrowBadInput(path + ": modes are given without their sensors");
    r.modes = ReadModes(doc["modes"], r.layout.size(), path);
  }
  if (doc.contains("fit")) {
    internal::RequireObject(doc["fit"], "fit", path);
    r.covariance_scale =
        internal::RequirePositive(doc["fit"], "covariance_scale", "fit", path);
    if (doc["fit"].contains("method"))
      r.method = internal::RequireString(doc["fit"], "method", "fit", path);
  }
  if (doc.contains("parameters") && doc.contains("correlation"))
    r.correlation = ReadCornerCorrelation(doc, path);
  return r;
}

CalibrationRecord RecordOf(const CalibrationSummary& calibration,
                           const std::string& source) {
  CalibrationRecord r;
  r.source = source;
  r.vehicle = calibration.fitted.name;
  for (Corner c : kAllCorners) {
    const ParameterEstimate* k = calibration.Find(ParameterName(c, Part::kSpring));
    const ParameterEstimate* d = calibration.Find(ParameterName(c, Part::kDamper));
    if (k == nullptr || d == nullptr)
      ThrowBadInput(source + ": a corner's estimate is missing");
    r.spring_stiffness[Index(c)] = k->value;
    r.spring_stiffness_std[Index(c)] = k->determined ? k->std_dev : kInf;
    r.damper_coefficient[Index(c)] = d->value;
    r.damper_coefficient_std[Index(c)] = d->determined ? d->std_dev : kInf;
  }
  r.layout = calibration.layout;
  r.modes = calibration.modes;
  r.covariance_scale = calibration.covariance_scale;
  r.method = calibration.method;
  std::vector<std::string> names;
  for (const ParameterEstimate& p : calibration.parameters) names.push_back(p.name);
  r.correlation = CornerCorrelation(names, calibration.correlation);
  return r;
}

}  // namespace suspcal
