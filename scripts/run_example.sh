#!/usr/bin/env bash
# The main job on the shipped reference vehicle: set up, then calibrate each corner's
# spring and damper from the shipped example recording (the reference sedan with its
# front-left damper 50 % worn, 10 minutes at 100 Hz) and flag worn parts.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh build
out=build/example
mkdir -p "$out"
echo
build/suspcal calibrate data/recordings/reference_sedan_FL_damper_50.csv \
  --vehicle reference -o "$out/reference_sedan_FL_damper_50.calibration.json"
