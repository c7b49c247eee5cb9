// Compiled in the vehicle stage's view of the tree: the calibration stage sits above it,
// so its header must not be found (tests/CMakeLists.txt, test layering.upward_include).
#include "suspcal/vehicle/vehicle.h"
#include "suspcal/calibration/calibration.h"
