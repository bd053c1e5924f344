#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite (unit, integration, slow).
# Usage: deploy/test.sh [ctest options...]   e.g. deploy/test.sh -L unit   (the quick subset)
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
deploy/build.sh
build_dir="${BUILD_DIR:-build}"
# Stale Fast DDS shared-memory files of an earlier crashed run would slow discovery down.
fastdds shm clean >/dev/null 2>&1 || true
ctest --test-dir "$build_dir" --output-on-failure -j "${JOBS:-$(nproc)}" "$@"
