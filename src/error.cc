#include "suspcal/error.h"

namespace suspcal {

void ThrowBadInput(const std::string& message) {
  throw Error(ErrorKind::kBadInput, message);
}

void ThrowComputation(const std::string& message) {
  throw Error(ErrorKind::kComputation, message);
}

}  // namespace suspcal
