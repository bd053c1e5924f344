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
# A skipped test is not a pass: the JUnit file is checked for tests that did not run
# (tests/check-skips.sh, allow-list tests/skip-allowlist.txt).
rc=0
ctest --test-dir "$build_dir" --output-on-failure --output-junit junit.xml -j "${JOBS:-$(nproc)}" "$@" || rc=$?
skips=0
tests/check-skips.sh "$build_dir/junit.xml" || skips=$?
[[ $rc != 0 ]] && exit "$rc"
exit "$skips"
