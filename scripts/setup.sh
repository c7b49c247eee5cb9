#!/usr/bin/env bash
# Installs the Debian packages suspcal needs (when missing), then configures and builds.
# Usage: scripts/setup.sh [BUILD_DIR [extra cmake arguments...]]; SUSPCAL_SETUP_PACKAGES
# names further packages (clang for the sanitizer build).
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make libeigen3-dev libceres-dev libsuitesparse-dev libnlopt-cxx-dev
          libgtest-dev libbenchmark-dev libcli11-dev nlohmann-json3-dev libfmt-dev
          libmatio-dev zlib1g-dev
          ${SUSPCAL_SETUP_PACKAGES:-})
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "Installing: ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi

build_dir=${1:-build}
shift || true
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build_dir" -j"$(nproc)" >/dev/null
echo "Built suspcal in $build_dir"
