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
(cd build-sanitize && ctest -j"$jobs" --output-on-failure)
