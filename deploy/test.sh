#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite (unit, integration, slow).
# Usage: deploy/test.sh [ctest options...]   e.g. deploy/test.sh -L unit   (the quick subset)
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
deploy/build.sh
build_dir="${BUILD_DIR:-build}"
# No `fastdds shm clean` here: beside live services (a campaign on the same lab machine) it takes
# their shared-memory lock files and breaks them. The tests run on domains of their own and count
# only their own domain's files (tests/support/test_env.hpp).
ctest --test-dir "$build_dir" --output-on-failure -j "${JOBS:-$(nproc)}" "$@"
