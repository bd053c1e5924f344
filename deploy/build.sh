#!/usr/bin/env bash
# Configures and builds the project into build/ (Release, warnings as errors by default).
# Usage: deploy/build.sh [extra cmake -D options...]
# Environment: BUILD_DIR (default build), BUILD_TYPE (default Release), JOBS (default: cores).
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir="${BUILD_DIR:-build}"
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" -DAIRHOCKEY_WERROR=ON "$@"
cmake --build "$build_dir" -j "${JOBS:-$(nproc)}"
