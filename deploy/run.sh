#!/usr/bin/env bash
# Installs what is missing, builds, and runs the main job on this host against the built-in
# simulator. Until the campaign coordinator exists, the main job is the default service set
# (configs/launch/demo.yaml) under the launcher, with the operator's status table printed while
# it runs.
# Usage: deploy/run.sh [airhockey launch options...]   (default: --duration-s 15 --status-after-s 6)
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
deploy/build.sh
args=("$@")
[ ${#args[@]} -eq 0 ] && args=(--duration-s 15 --status-after-s 6)
exec "${BUILD_DIR:-build}/bin/airhockey" launch configs/launch/demo.yaml "${args[@]}"
