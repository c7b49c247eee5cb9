#include "internal/json_io.h"

#include <fmt/format.h>

#include <sys/stat.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "internal/atomic_file.h"
#include "suspcal/error.h"

namespace suspcal::internal {
namespace {

std::string FieldName(const std::string& where, const std::string& key) {
  return where.empty() ? key : where + "." + key;
}

// Whether a number in `j` is not finite; `where` gets the first one's JSON pointer.
template <typename Json>
bool FindNonFinite(const Json& j, const std::string& at, std::string* where) {
  if (j.is_number_float() && !std::isfinite(j.template get<double>())) {
    *where = at.empty() ? "/" : at;
    return true;
  }
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (FindNonFinite(it.value(), at + "/" + it.key(), where)) return true;
    }
  } else if (j.is_array()) {
    for (std::size_t k = 0; k < j.size(); ++k) {
      if (FindNonFinite(j[k], at + "/" + std::to_string(k), where)) return true;
    }
  }
  return false;
}

template <typename Json>
std::string DumpFiniteOf(const Json& doc, int indent, const std::string& what) {
  std::string where;
  if (FindNonFinite(doc, "", &where)) {
    ThrowComputation(fmt::format("could not write {}: its value at {} is not finite (a "
                                 "computation failed)",
                                 what, where));
  }
  return doc.dump(indent) + "\n";
}

}  // namespace

std::string ReadTextFile(const std::string& path, std::size_t max_bytes) {
  struct stat status;
  if (::stat(path.c_str(), &status) != 0) ThrowBadInput(fmt::format("cannot open {}", path));
  if (S_ISDIR(status.st_mode)) ThrowBadInput(fmt::format("{} is a directory, not a file", path));
  if (!S_ISREG(status.st_mode)) {
    ThrowBadInput(fmt::format("{} is not a regular file (a pipe or a device): save it to a "
                              "file first", path));
  }
  if (static_cast<std::size_t>(status.st_size) > max_bytes) {
    ThrowBadInput(fmt::format("{} holds {} bytes, more than the {} read", path,
                              status.st_size, max_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowBadInput(fmt::format("cannot open {}", path));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) ThrowBadInput(fmt::format("cannot read {}", path));
  return text.str();
}

nlohmann::json ParseJson(const std::string& text, const std::string& source) {
  // Per open array or object, the keys seen (empty for an array).
  std::vector<std::set<std::string>> open;
  std::string refused;
  const nlohmann::json::parser_callback_t check =
      [&](int /*depth*/, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
        using Event = nlohmann::json::parse_event_t;
        if (event == Event::object_start || event == Event::array_start) {
          open.emplace_back();
          if (open.size() > static_cast<std::size_t>(kMaxJsonDepth)) {
            refused = fmt::format("nested deeper than {} arrays and objects", kMaxJsonDepth);
            throw std::runtime_error(refused);
          }
        } else if (event == Event::object_end || event == Event::array_end) {
          if (!open.empty()) open.pop_back();
        } else if (event == Event::key && !open.empty() &&
                   !open.back().insert(parsed.get<std::string>()).second) {
          refused = fmt::format("the key {} given twice in one object", Quote(parsed));
          throw std::runtime_error(refused);
        }
        return true;
      };
  try {
    return nlohmann::json::parse(text, check);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the 1-based offset of the error; turn it into a line number.
    const size_t end = std::min<size_t>(e.byte, text.size());
    const long line = 1 + std::count(text.begin(), text.begin() + end, '\n');
    ThrowBadInput(fmt::format("{}:{}: not valid JSON ({})", source, line, e.what()));
  } catch (const nlohmann::json::exception& e) {  // for example a number overflow
    ThrowBadInput(fmt::format("{}: not valid JSON ({})", source, e.what()));
  } catch (const std::runtime_error&) {
    ThrowBadInput(fmt::format("{}: not accepted: {}", source, refused));
  }
}

std::string Quote(const nlohmann::json& value) {
  constexpr std::size_t kLongest = 40;
  // A string cut inside a UTF-8 sequence, or one that was never UTF-8, is quoted with
  // U+FFFD in place of what is not.
  constexpr auto kReplace = nlohmann::json::error_handler_t::replace;
  if (value.is_string()) {
    const std::string& s = value.get_ref<const std::string&>();
    if (s.size() <= kLongest) return nlohmann::json(s).dump(-1, ' ', false, kReplace);
    return nlohmann::json(s.substr(0, kLongest)).dump(-1, ' ', false, kReplace) +
           fmt::format(" (a string of {} bytes)", s.size());
  }
  if (value.is_array()) return fmt::format("an array of {} elements", value.size());
  if (value.is_object()) return fmt::format("an object of {} members", value.size());
  return value.dump(-1, ' ', false, kReplace);
}

void RequireObject(const nlohmann::json& object, const std::string& where,
                   const std::string& source) {
  if (!object.is_object()) {
    ThrowBadInput(fmt::format("{}: {} must be a JSON object, got {}", source,
                              where.empty() ? "the document" : where, Quote(object)));
  }
}

std::string RequireString(const nlohmann::json& object, const std::string& key,
                          const std::string& where, const std::string& source) {
  const std::string field = FieldName(where, key);
  const auto it = object.find(key);
  if (it == object.end()) ThrowBadInput(fmt::format("{}: {} is missing", source, field));
  if (!it->is_string()) {
    ThrowBadInput(
        fmt::format("{}: {} must be a string, got {}", source, field, Quote(*it)));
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
        fmt::format("{}: {} must be a number, got {}", source, field, Quote(*it)));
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

int RequireWholeNumber(const nlohmann::json& object, const std::string& key,
                       const std::string& where, const std::string& source, int minimum,
                       int maximum) {
  const double value = RequireFinite(object, key, where, source);
  if (value != std::floor(value) || value < minimum || value > maximum) {
    ThrowBadInput(fmt::format("{}: {} must be a whole number in [{}, {}], got {}", source,
                              FieldName(where, key), minimum, maximum, value));
  }
  return static_cast<int>(value);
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

std::string DumpFinite(const nlohmann::json& doc, int indent, const std::string& what) {
  return DumpFiniteOf(doc, indent, what);
}

std::string DumpFinite(const nlohmann::ordered_json& doc, int indent,
                       const std::string& what) {
  return DumpFiniteOf(doc, indent, what);
}

void WriteJsonAtomically(const std::string& path, const nlohmann::json& doc, int indent) {
  WriteTextFileAtomically(path, DumpFinite(doc, indent, path));
}

void WriteJsonAtomically(const std::string& path, const nlohmann::ordered_json& doc,
                         int indent) {
  WriteTextFileAtomically(path, DumpFinite(doc, indent, path));
}

}  // namespace suspcal::internal
