#!/usr/bin/env bash
# Set up, build and run the whole test suite: once in Release, once under
# AddressSanitizer and UndefinedBehaviorSanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
scripts/setup.sh build
(cd build && ctest -j"$jobs" --output-on-failure)
scripts/setup.sh build-sanitize -DSUSPCAL_SANITIZE=ON -DSUSPCAL_BUILD_BENCHMARKS=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo
(cd build-sanitize && ctest -j"$jobs" --output-on-failure)
