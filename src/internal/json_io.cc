#include "internal/json_io.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "internal/atomic_file.h"
#include "suspcal/error.h"

namespace suspcal::internal {
namespace {

std::string FieldName(const std::string& where, const std::string& key) {
  return where.empty() ? key : where + "." + key;
}

}  // namespace

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowBadInput(fmt::format("cannot open {}", path));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) ThrowBadInput(fmt::format("cannot read {}", path));
  return text.str();
}

nlohmann::json ParseJson(const std::string& text, const std::string& source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the 1-based offset of the error; turn it into a line number.
    const size_t end = std::min<size_t>(e.byte, text.size());
    const long line = 1 + std::count(text.begin(), text.begin() + end, '\n');
    ThrowBadInput(fmt::format("{}:{}: not valid JSON ({})", source, line, e.what()));
  } catch (const nlohmann::json::exception& e) {  // for example a number overflow
    ThrowBadInput(fmt::format("{}: not valid JSON ({})", source, e.what()));
  }
}

void RequireObject(const nlohmann::json& object, const std::string& where,
                   const std::string& source) {
  if (!object.is_object()) {
    ThrowBadInput(fmt::format("{}: {} must be a JSON object, got {}", source,
                              where.empty() ? "the document" : where, object.dump()));
  }
}

std::string RequireString(const nlohmann::json& object, const std::string& key,
                          const std::string& where, const std::string& source) {
  const std::string field = FieldName(where, key);
  const auto it = object.find(key);
  if (it == object.end()) ThrowBadInput(fmt::format("{}: {} is missing", source, field));
  if (!it->is_string()) {
    ThrowBadInput(
        fmt::format("{}: {} must be a string, got {}", source, field, it->dump()));
  }
  return it->get<std::string>();
}

double RequireFinite(const nlohmann::json& object, const std::string& key,
                     const std::string& where, const std::string& source) {
  const std::string field = FieldName(where, key);
  const auto it = object.find(key);
  if (it == object.end()) ThrowBadInput(fmt::format("{}: {} is missing", source, field));
  if (!it->is_number()) {
    ThrowBadInput(
        fmt::format("{}: {} must be a number, got {}", source, field, it->dump()));
  }
  const double value = it->get<double>();
  if (!std::isfinite(value)) {
    ThrowBadInput(fmt::format("{}: {} must be finite, got {}", source, field, value));
  }
  return value;
}

double RequirePositive(const nlohmann::json& object, const std::string& key,
                       const std::string& where, const std::string& source) {
  const double value = RequireFinite(object, key, where, source);
  if (!(value > 0)) {
    ThrowBadInput(
        fmt::format("{}: {} must be > 0, got {}", source, FieldName(where, key), value));
  }
  return value;
}

void RejectUnknownKeys(const nlohmann::json& object,
                       std::initializer_list<const char*> allowed,
                       const std::string& where, const std::string& source) {
  for (const auto& item : object.items()) {
    bool known = false;
    for (const char* name : allowed) known = known || item.key() == name;
    if (!known) {
      ThrowBadInput(
          fmt::format("{}: unknown field {}", source, FieldName(where, item.key())));
    }
  }
}

nlohmann::json ComplexToJson(std::complex<double> value) {
  return nlohmann::json::array({value.real(), value.imag()});
}

void WriteTextFileAtomically(const std::string& path, const std::string& text) {
  AtomicFile file(path);
  file.Write(text);
  file.Commit();
}

}  // namespace suspcal::internal
