// The one error type of suspcal's public boundary.
#ifndef SUSPCAL_ERROR_H_
#define SUSPCAL_ERROR_H_

#include <stdexcept>
#include <string>

namespace suspcal {

// What kind of failure an Error reports; the command-line tool maps it to its exit
// status.
enum class ErrorKind {
  kBadInput,     // Malformed or impossible input: a file, a field, an option. Exit 2.
  kComputation,  // Valid input on which the computation could not be done. Exit 1.
};

// Thrown at the library boundary for every failure caused by user input. The message
// names the file, line, channel or field at fault, in "expected ..., got ..." form where
// that applies. Internal invariants are asserted, never thrown.
class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message)
      : std::runtime_error(message), kind_(kind) {}

  ErrorKind kind() const { return kind_; }
  // The command-line exit status for this error: 2 for bad input, 1 for computation.
  int exit_status() const { return kind_ == ErrorKind::kBadInput ? 2 : 1; }

 private:
  ErrorKind kind_;
};

// Shorthands for the two kinds.
[[noreturn]] void ThrowBadInput(const std::string& message);
[[noreturn]] void ThrowComputation(const std::string& message);

}  // namespace suspcal

#endif  // SUSPCAL_ERROR_H_
