#!/usr/bin/env bash
# Set up, build and run the test suite: the unit and long tests in Release, then the
# unit tests again under AddressSanitizer and UndefinedBehaviorSanitizer, with a short
# run of each fuzz target of the readers (fuzz/; scripts/fuzz.sh runs them longer).
# Both builds use clang, which compiles suspcal in four fifths of g++'s time
# (build-test/ and build-sanitize/; build/ stays g++'s, as scripts/setup.sh makes it).
# The Monte Carlo studies are left to scripts/run_studies.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
start=$SECONDS
SUSPCAL_SETUP_PACKAGES="clang libclang-rt-14-dev" scripts/setup.sh build-test \
  -DCMAKE_CXX_COMPILER=clang++
(cd build-test && ctest -j"$jobs" --output-on-failure -LE study)
release=$SECONDS
# -O1 without NDEBUG: assertions stay on, and the build stays short.
SUSPCAL_SETUP_PACKAGES="clang libclang-rt-14-dev" scripts/setup.sh build-sanitize -DSUSPCAL_SANITIZE=ON \
  -DSUSPCAL_FUZZ=ON -DSUSPCAL_BUILD_BENCHMARKS=OFF -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS_RELEASE=-O1
(cd build-sanitize && ctest -j"$jobs" --output-on-failure -L 'unit|fuzz')
echo "Release pass $((release - start)) s, sanitizer pass $((SECONDS - release)) s"
