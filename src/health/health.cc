#include "suspcal/health/health.h"

#include <fmt/format.h>

#include <cmath>

#include "internal/json_io.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/fault.h"

namespace suspcal {
namespace {

PartHealth Assess(const ParameterEstimate& estimate, double reference,
                  const HealthOptions& options) {
  PartHealth h;
  h.change = estimate.value / reference - 1;
  h.change_std = estimate.std_dev / reference;
  h.determined = estimate.determined;
  h.at_lower_bound = estimate.at_lower_bound;
  const double loss = -h.change;
  // Only a determined value is flagged: with the pitch mode missing, say, the rear values
  // wander to a bound that the data do not ask for. On the lower bound sigma says little
  // (the bound, not the data, stops the fit), so the loss there suffices (eq. 6.3).
  h.flagged = h.determined && loss >= options.min_loss &&
              (h.at_lower_bound || loss >= options.significance * h.change_std);
  if (h.flagged) h.severity_percent = NearestSeverityPercent(loss);
  return h;
}

std::string ChangeText(const PartHealth& h) {
  std::string text;
  if (h.at_lower_bound) {
    text = fmt::format("{:+.1f} % (lower bound)", 100 * h.change);
  } else if (!h.determined) {
    text = "not determined";
  } else {
    text = fmt::format("{:+.1f} % ± {:.1f}", 100 * h.change, 100 * h.change_std);
  }
  if (h.flagged) text += fmt::format("  FLAGGED (~{} % loss)", h.severity_percent);
  return text;
}

// A number, or null when it is not finite (an undetermined value's sigma).
nlohmann::ordered_json Number(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json();
}

nlohmann::ordered_json PartJson(const PartHealth& h) {
  return {{"change", Number(h.change)},
          {"change_std", Number(h.change_std)},
          {"determined", h.determined},
          {"at_lower_bound", h.at_lower_bound},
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

}  // namespace

void WriteCalibration(const std::string& path, const std::string& recording,
                          const CalibrationSummary& calibration,
                          const HealthAssessment& health) {
  nlohmann::ordered_json doc;
  doc["vehicle"] = calibration.fitted.name;
  doc["recording"] = recording;
  for (Corner c : kAllCorners) {
    const ParameterEstimate* k = calibration.Find(ParameterName(c, Part::kSpring));
    const ParameterEstimate* d = calibration.Find(ParameterName(c, Part::kDamper));
    doc["corners"][CornerName(c)] = {{"spring_stiffness", k->value},
                                     {"spring_stiffness_std", Number(k->std_dev)},
                                     {"damper_coefficient", d->value},
                                     {"damper_coefficient_std", Number(d->std_dev)}};
  }
  for (Corner c : kAllCorners) {
    doc["health"][CornerName(c)] = {{"damper", PartJson(health.corner(c).damper)},
                                    {"spring", PartJson(health.corner(c).spring)}};
  }
  doc["sensors"] = nlohmann::ordered_json::array();
  for (const Sensor& s : calibration.layout.sensors) {
    doc["sensors"].push_back(
        {{"name", s.name}, {"x", s.position.x}, {"y", s.position.y}});
  }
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
                {"ambiguities", ambiguities}};
  doc["parameters"] = nlohmann::ordered_json::array();
  for (const ParameterEstimate& p : calibration.parameters) {
    doc["parameters"].push_back({{"name", p.name},
                                 {"nominal", p.nominal},
                                 {"value", p.value},
                                 {"std", Number(p.std_dev)},
                                 {"determined", p.determined},
                                 {"at_bound", p.at_bound}});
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
  internal::WriteTextFileAtomically(path, doc.dump(2) + "\n");
}

int NearestSeverityPercent(double loss) {
  double best = kSeverityLevels[0];
  for (double level : kSeverityLevels) {
    if (std::abs(loss - level) < std::abs(loss - best)) best = level;
  }
  return static_cast<int>(std::lround(100 * best));
}

bool HealthOptions::IsValid(std::string* error) const {
  if (significance >= 0 && min_loss > 0 && min_loss < 1) return true;
  if (error != nullptr) {
    *error =
        fmt::format("significance must be >= 0 and 0 < min_loss < 1, got {:g} and {:g}",
                    significance, min_loss);
  }
  return false;
}

bool HealthAssessment::AnyFlagged() const {
  for (const CornerHealth& c : corners) {
    if (c.damper.flagged || c.spring.flagged) return true;
  }
  return false;
}

HealthAssessment AssessHealth(const CalibrationSummary& calibration,
                              const Vehicle& reference, const HealthOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowBadInput("invalid health options: " + error);
  HealthAssessment out;
  for (Corner c : kAllCorners) {
    for (bool damper : {true, false}) {
      const std::string name = ParameterName(c, damper ? Part::kDamper : Part::kSpring);
      const ParameterEstimate* p = calibration.Find(name);
      if (p == nullptr) ThrowBadInput("the calibration has no " + name);
      const CornerParameters& ref = reference.corner(c);
      PartHealth& h =
          damper ? out.corners[Index(c)].damper : out.corners[Index(c)].spring;
      h = Assess(*p, damper ? ref.damper_coefficient : ref.spring_stiffness, options);
    }
  }
  return out;
}

std::string HealthAssessment::Report(const CalibrationSummary& calibration) const {
  std::string out =
      fmt::format("  {:<6} {:>18} {:<34} {:>16} {}\n", "corner", "spring k [N/m]",
                  "  change", "damper c [N s/m]", "  change");
  for (Corner c : kAllCorners) {
    const ParameterEstimate* k = calibration.Find(ParameterName(c, Part::kSpring));
    const ParameterEstimate* d = calibration.Find(ParameterName(c, Part::kDamper));
    const CornerHealth& h = corner(c);
    out += fmt::format("  {:<6} {:>18} {:<34} {:>16} {}\n", CornerName(c),
                       fmt::format("{:.0f} ± {:.0f}", k->value, k->std_dev),
                       "  " + ChangeText(h.spring),
                       fmt::format("{:.0f} ± {:.0f}", d->value, d->std_dev),
                       "  " + ChangeText(h.damper));
  }
  return out;
}

}  // namespace suspcal
