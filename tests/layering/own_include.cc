// Compiled in the vehicle stage's view of the tree: its own headers and the core's are
// found (tests/CMakeLists.txt, test layering.own_include).
#include "internal/json_io.h"
#include "suspcal/error.h"
#include "suspcal/vehicle/modal.h"
#include "suspcal/vehicle/vehicle.h"
