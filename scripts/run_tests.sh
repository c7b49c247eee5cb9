#!/usr/bin/env bash
# Set up, build and run the whole test suite: once in Release, once under
# AddressSanitizer and UndefinedBehaviorSanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
scripts/setup.sh build
(cd build && ctest -j"$jobs" --output-on-failure)
# -O1 without NDEBUG: assertions stay on, and the build stays short.
scripts/setup.sh build-sanitize -DSUSPCAL_SANITIZE=ON -DSUSPCAL_BUILD_BENCHMARKS=OFF \
  -DCMAKE_CXX_FLAGS_RELEASE=-O1
# Two numerical studies are left to the Release pass, where they take 12-15 s against
# 180-200 s here: the spread of sigma over records at speed and the refinement's second
# start (the code they run is run under the sanitizers by
# SpectralCalibration.ModelsTheWheelbaseDelayAtSpeed, Cli.CalibrateAtSpeed* and
# Identification.TheVehicleModelStartsTheRefinementWhereSsiFallsShort). Together they
# took about 380 of the sanitizer pass's 2000 CPU seconds.
(cd build-sanitize && ctest -j"$jobs" --output-on-failure \
  -E 'SigmaAtSpeedIsTheScatterOverRecords|StartsFromTheModelsModesWhenSsiHasNone')
