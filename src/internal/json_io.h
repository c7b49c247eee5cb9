// JSON and file helpers shared by the readers and writers of src/. nlohmann::json stays
// out of the public headers.
#ifndef SUSPCAL_INTERNAL_JSON_IO_H_
#define SUSPCAL_INTERNAL_JSON_IO_H_

#include <complex>
#include <nlohmann/json.hpp>
#include <string>

namespace suspcal::internal {

// The largest JSON file read, bytes, and the deepest nesting of arrays and objects
// parsed: suspcal's own files are a few kB deep 4.
inline constexpr std::size_t kMaxJsonBytes = 16u << 20;
inline constexpr int kMaxJsonDepth = 32;

// The whole content of a regular file of at most `max_bytes`; throws Error (bad input)
// naming it when it cannot be read, is a directory, a pipe or a device, or is larger.
std::string ReadTextFile(const std::string& path, std::size_t max_bytes = kMaxJsonBytes);

// Parses JSON text; throws Error (bad input) with `source` and line on a syntax error,
// on nesting deeper than kMaxJsonDepth, and on a key given twice in one object.
nlohmann::json ParseJson(const std::string& text, const std::string& source);

// A JSON value as a message quotes it: numbers, booleans and null as they are, strings
// up to 40 characters, arrays and objects by kind and size.
std::string Quote(const nlohmann::json& value);

// Reads member `key` of `object` as a finite number > 0. `where` is the dotted field path
// used in messages ("corners.FL"), `source` the file. Throws Error (bad input) if the
// member is missing, not a number, not finite or not > 0.
double RequirePositive(const nlohmann::json& object, const std::string& key,
                       const std::string& where, const std::string& source);

// Reads member `key` as a whole number in [minimum, maximum]; throws Error (bad input)
// otherwise, before any conversion to int can overflow.
int RequireWholeNumber(const nlohmann::json& object, const std::string& key,
                       const std::string& where, const std::string& source, int minimum,
                       int maximum = 1000000);

// Reads member `key` as a finite number (any sign).
double RequireFinite(const nlohmann::json& object, const std::string& key,
                     const std::string& where, const std::string& source);

// Reads member `key` as a string; throws Error (bad input) if it is missing or not one.
std::string RequireString(const nlohmann::json& object, const std::string& key,
                          const std::string& where, const std::string& source);

// Throws Error (bad input) if `object` is not a JSON object.
void RequireObject(const nlohmann::json& object, const std::string& where,
                   const std::string& source);

// Throws Error (bad input) naming the first member of `object` not in `allowed`.
void RejectUnknownKeys(const nlohmann::json& object,
                       std::initializer_list<const char*> allowed,
                       const std::string& where, const std::string& source);

// [re, im] for a complex number.
nlohmann::json ComplexToJson(std::complex<double> value);

// Writes `text` to `path` whole or not at all (temporary file, then rename).
void WriteTextFileAtomically(const std::string& path, const std::string& text);

// `doc` as text (nlohmann's dump with `indent`) and a newline. Throws Error
// (computation) naming `what` and the member when a number in it is not finite: a
// writer that means "not known" writes null itself, and a NaN that reaches here is a
// computation that failed, which the dump would write as null unnoticed.
std::string DumpFinite(const nlohmann::json& doc, int indent, const std::string& what);
std::string DumpFinite(const nlohmann::ordered_json& doc, int indent,
                       const std::string& what);

// Writes DumpFinite(doc, indent, path) to `path` whole or not at all.
void WriteJsonAtomically(const std::string& path, const nlohmann::json& doc,
                         int indent = 2);
void WriteJsonAtomically(const std::string& path, const nlohmann::ordered_json& doc,
                         int indent = 2);

}  // namespace suspcal::internal

#endif  // SUSPCAL_INTERNAL_JSON_IO_H_
