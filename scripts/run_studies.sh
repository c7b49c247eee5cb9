#!/usr/bin/env bash
# Set up, build and run the Monte Carlo studies of the test suite (ctest label study):
# statistical checks over many simulated records, too long for every change.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh build
(cd build && ctest -j"$(nproc)" --output-on-failure -L study)
