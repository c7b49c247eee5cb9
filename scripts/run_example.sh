#!/usr/bin/env bash
# The main job on the shipped reference vehicle: set up, then the model's modes and a
# 10-minute simulated recording of the car with its front-left damper 50 % worn, then
# the modes identified from that recording alone.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh build
out=build/example
mkdir -p "$out"
echo
build/suspcal modes --vehicle reference -o "$out/modes.json"
echo
build/suspcal simulate --vehicle reference --duration 600 --fs 100 --road white \
  --fault FL:damper:0.5 --noise-snr 30 --seed 1 \
  -o "$out/reference_FL_damper_50.csv" --truth "$out/reference_FL_damper_50.truth.json"
echo
build/suspcal identify "$out/reference_FL_damper_50.csv" --vehicle reference \
  -o "$out/reference_FL_damper_50.modes.json" \
  --stabilization "$out/reference_FL_damper_50.stabilization.csv"
