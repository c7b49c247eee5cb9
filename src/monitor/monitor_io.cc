#include "suspcal/monitor/monitor_io.h"

#include <fmt/format.h>

#include <cmath>
#include <set>

#include "internal/json_io.h"
#include "suspcal/error.h"
#include "suspcal/recording/preprocessing.h"

namespace suspcal {
namespace {

constexpr int kFormatVersion = 1;
constexpr const char* kFormatKey = "suspcal_monitor_reference";
// A file of several references, one per order (eq. 9.16).
constexpr const char* kReferencesKey = "suspcal_monitor_references";

nlohmann::ordered_json MatrixJson(const Eigen::MatrixXd& m) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

// Member `key` as a rows x cols matrix of finite numbers (an array of rows).
Eigen::MatrixXd RequireMatrix(const nlohmann::json& doc, const std::string& key,
                              Eigen::Index rows, Eigen::Index cols,
                              const std::string& source) {
  const auto it = doc.find(key);
  auto fail = [&](const std::string& why) {
    ThrowBadInput(fmt::format("{}: {} must be a {} x {} matrix (an array of rows): {}",
                              source, key, rows, cols, why));
  };
  if (it == doc.end()) fail("missing");
  if (!it->is_array() || static_cast<Eigen::Index>(it->size()) != rows) {
    fail(fmt::format("got {} rows", it->is_array() ? it->size() : 0));
  }
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const nlohmann::json& row = (*it)[r];
    if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != cols) {
      fail(fmt::format("row {} has {} entries", r + 1, row.is_array() ? row.size() : 0));
    }
    for (Eigen::Index c = 0; c < cols; ++c) {
      if (!row[c].is_number() || !std::isfinite(row[c].get<double>())) {
        fail(fmt::format("row {}, column {} is not a finite number", r + 1, c + 1));
      }
      m(r, c) = row[c].get<double>();
    }
  }
  return m;
}

std::vector<std::string> RequireChannels(const nlohmann::json& doc,
                                         const std::string& source) {
  const auto it = doc.find("channels");
  if (it == doc.end() || !it->is_array() || it->empty()) {
    ThrowBadInput(fmt::format("{}: channels must be a non-empty array of names", source));
  }
  std::vector<std::string> channels;
  std::set<std::string> seen;
  for (const nlohmann::json& name : *it) {
    if (!name.is_string() || name.get<std::string>().empty() ||
        !seen.insert(name.get<std::string>()).second) {
      ThrowBadInput(fmt::format("{}: channels must be distinct non-empty names, got {}",
                                source, internal::Quote(name)));
    }
    channels.push_back(name.get<std::string>());
  }
  return channels;
}

nlohmann::ordered_json ReferenceJson(const MonitorReference& reference) {
  return {{kFormatKey, kFormatVersion},
          {"source", reference.source},
          {"channels", reference.channels},
          {"band_low_hz", reference.band_low_hz},
          {"band_high_hz", reference.band_high_hz},
          {"sample_rate_hz", reference.sample_rate_hz},
          {"recording_rate_hz", reference.recording_rate_hz},
          {"block_rows", reference.block_rows},
          {"first_lag", reference.first_lag},
          {"blocks", reference.blocks},
          {"covariance_method", CovarianceMethodName(reference.covariance_method)},
          {"bootstrap_replicates", reference.bootstrap_replicates},
          {"order", reference.subspace.cols()},
          {"null_vectors", reference.null_space.cols()},
          {"subspace", MatrixJson(reference.subspace)},
          {"null_space", MatrixJson(reference.null_space)},
          {"covariance", MatrixJson(reference.covariance)}};
}

// A reference from its JSON object; `path` names it in messages.
MonitorReference ReferenceOf(const nlohmann::json& doc, const std::string& path) {
  internal::RequireObject(doc, "", path);
  internal::RejectUnknownKeys(
      doc,
      {kFormatKey, "source", "channels", "band_low_hz", "band_high_hz", "sample_rate_hz",
       "recording_rate_hz", "block_rows", "first_lag", "blocks", "covariance_method",
       "bootstrap_replicates", "order", "null_vectors", "subspace", "null_space",
       "covariance"},
      "", path);
  if (internal::RequireWholeNumber(doc, kFormatKey, "", path, 1) != kFormatVersion) {
    ThrowBadInput(fmt::format("{}: {} {} is not this version's ({})", path, kFormatKey,
                              internal::Quote(doc[kFormatKey]), kFormatVersion));
  }
  MonitorReference r;
  r.source = internal::RequireString(doc, "source", "", path);
  r.channels = RequireChannels(doc, path);
  r.band_low_hz = internal::RequirePositive(doc, "band_low_hz", "", path);
  r.band_high_hz = internal::RequirePositive(doc, "band_high_hz", "", path);
  std::string error;
  if (!IsValidBand(r.band_low_hz, r.band_high_hz, &error)) {
    ThrowBadInput(path + ": " + error);
  }
  r.sample_rate_hz = internal::RequirePositive(doc, "sample_rate_hz", "", path);
  r.recording_rate_hz = internal::RequirePositive(doc, "recording_rate_hz", "", path);
  if (r.recording_rate_hz < r.sample_rate_hz) {
    ThrowBadInput(fmt::format("{}: recording_rate_hz {} is below sample_rate_hz {}", path,
                              r.recording_rate_hz, r.sample_rate_hz));
  }
  r.block_rows = internal::RequireWholeNumber(doc, "block_rows", "", path, 1);
  r.first_lag = internal::RequireWholeNumber(doc, "first_lag", "", path, 1);
  r.blocks = internal::RequireWholeNumber(doc, "blocks", "", path, 10);
  // Files written before the bootstrap (eq. 9.4b) hold first-order covariances.
  if (doc.contains("covariance_method")) {
    const std::string method =
        internal::RequireString(doc, "covariance_method", "", path);
    if (!ParseCovarianceMethod(method, &r.covariance_method)) {
      ThrowBadInput(
          fmt::format("{}: covariance_method must be bootstrap or first-order, got '{}'",
                      path, method));
    }
  }
  if (r.covariance_method == CovarianceMethod::kBootstrap) {
    r.bootstrap_replicates =
        internal::RequireWholeNumber(doc, "bootstrap_replicates", "", path, 100);
    if (r.bootstrap_replicates > 100000) {
      ThrowBadInput(fmt::format("{}: bootstrap_replicates must be at most 100000, got {}",
                                path, r.bootstrap_replicates));
    }
  }
  const int order = internal::RequireWholeNumber(doc, "order", "", path, 1);
  const int null_vectors =
      internal::RequireWholeNumber(doc, "null_vectors", "", path, 1);
  const Eigen::Index rows = static_cast<Eigen::Index>(r.block_rows) *
                            static_cast<Eigen::Index>(r.channels.size());
  if (order + null_vectors > rows) {
    ThrowBadInput(fmt::format("{}: order {} plus {} null vectors exceed the {} rows",
                              path, order, null_vectors, rows));
  }
  r.subspace = RequireMatrix(doc, "subspace", rows, order, path);
  r.null_space = RequireMatrix(doc, "null_space", rows, null_vectors, path);
  const Eigen::Index p = static_cast<Eigen::Index>(order) * null_vectors;
  r.covariance = RequireMatrix(doc, "covariance", p, p, path);
  return r;
}

}  // namespace

void WriteMonitorReference(const std::string& path, const MonitorReference& reference) {
  internal::WriteJsonAtomically(path, ReferenceJson(reference), 1);
}

MonitorReference ReadMonitorReference(const std::string& path) {
  return ReferenceOf(internal::ParseJson(internal::ReadTextFile(path), path), path);
}

void WriteMonitorReferences(const std::string& path,
                            const std::vector<MonitorReference>& references) {
  nlohmann::ordered_json doc = {{kReferencesKey, kFormatVersion},
                                {"references", nlohmann::ordered_json::array()}};
  for (const MonitorReference& r : references)
    doc["references"].push_back(ReferenceJson(r));
  internal::WriteJsonAtomically(path, doc, 1);
}

std::vector<MonitorReference> ReadMonitorReferences(const std::string& path) {
  const nlohmann::json doc = internal::ParseJson(internal::ReadTextFile(path), path);
  internal::RequireObject(doc, "", path);
  if (!doc.contains(kReferencesKey)) return {ReferenceOf(doc, path)};
  internal::RejectUnknownKeys(doc, {kReferencesKey, "references"}, "", path);
  if (internal::RequireWholeNumber(doc, kReferencesKey, "", path, 1) != kFormatVersion) {
    ThrowBadInput(fmt::format("{}: {} {} is not this version's ({})", path,
                              kReferencesKey, internal::Quote(doc[kReferencesKey]),
                              kFormatVersion));
  }
  const auto it = doc.find("references");
  if (it == doc.end() || !it->is_array() || it->empty()) {
    ThrowBadInput(fmt::format("{}: references must be a non-empty array", path));
  }
  std::vector<MonitorReference> references;
  for (size_t k = 0; k < it->size(); ++k) {
    references.push_back(
        ReferenceOf((*it)[k], fmt::format("{}: references[{}]", path, k)));
    const MonitorReference& first = references.front();
    const MonitorReference& r = references.back();
    if (r.channels != first.channels || r.sample_rate_hz != first.sample_rate_hz ||
        r.recording_rate_hz != first.recording_rate_hz) {
      ThrowBadInput(fmt::format(
          "{}: references[{}] has other channels or rates than references[0]", path, k));
    }
  }
  return references;
}

namespace {

// The test's JSON object of WriteMonitorResult.
nlohmann::ordered_json MonitorJson(const MonitorResult& result,
                                   const ChangeLocation* location) {
  nlohmann::ordered_json doc = {{"chi2", result.chi2},
                                {"dof", result.dof},
                                {"covariance_dof", result.covariance_dof},
                                {"p_value", result.p_value},
                                {"threshold", result.threshold},
                                {"alarm", result.alarm}};
  if (location != nullptr) {
    const bool min_max = location->test == LocationTest::kMinMax;
    doc["location_test"] = min_max ? "min-max" : "sensitivity";
    doc["directional_side"] = AlarmSideName(location->side);
    doc["directional_threshold"] = location->threshold;
    doc["directional_alarm"] = location->alarm;
    doc["points_to"] = location->points_to.empty()
                           ? nlohmann::ordered_json()
                           : nlohmann::ordered_json(location->points_to);
    doc["sensitivity"] = nlohmann::ordered_json::array();
    for (const PartSensitivity& part : location->parts) {
      nlohmann::ordered_json entry = {{"part", part.part},
                                      {"chi2", part.chi2},
                                      {"p_value", part.p_value},
                                      {"change", part.change}};
      if (min_max) entry["separability"] = part.separability;
      doc["sensitivity"].push_back(entry);
    }
  }
  return doc;
}

}  // namespace

void WriteMonitorResult(const std::string& path, const MonitorResult& result,
                        const ChangeLocation* location) {
  internal::WriteJsonAtomically(path, MonitorJson(result, location), 2);
}

void WriteJointMonitorResult(const std::string& path, const JointMonitorResult& joint) {
  nlohmann::ordered_json doc = {{"alarm", joint.alarm}};
  if (!joint.locations.empty()) {
    doc["directional_alarm"] = joint.directional_alarm;
    doc["points_to"] = joint.points_to.empty() ? nlohmann::ordered_json()
                                               : nlohmann::ordered_json(joint.points_to);
  }
  doc["tests"] = nlohmann::ordered_json::array();
  for (size_t t = 0; t < joint.tests.size(); ++t) {
    nlohmann::ordered_json test = {{"order", joint.orders[t]}};
    test.update(MonitorJson(joint.tests[t],
                            joint.locations.empty() ? nullptr : &joint.locations[t]));
    doc["tests"].push_back(test);
  }
  internal::WriteJsonAtomically(path, doc, 2);
}

}  // namespace suspcal
