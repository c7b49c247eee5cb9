// JSON files compiled into the library (generated sources): the shipped vehicles of
// data/vehicles and the calibration problem instances of problems/instances.
#ifndef SUSPCAL_INTERNAL_EMBEDDED_FILES_H_
#define SUSPCAL_INTERNAL_EMBEDDED_FILES_H_

#include <string>
#include <vector>

namespace suspcal::internal {

struct EmbeddedFile {
  const char* name;  // file name without extension
  const char* text;  // file contents
};

const std::vector<EmbeddedFile>& ShippedVehicles();

}  // namespace suspcal::internal

#endif  // SUSPCAL_INTERNAL_EMBEDDED_FILES_H_
