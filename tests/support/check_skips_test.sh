#!/usr/bin/env bash
# tests/check-skips.sh: allowed skips pass; a GoogleTest case that skipped itself inside a passing
# test binary, and a CTest test not run, each fail it and are named; no JUnit file is an error.
set -uo pipefail
here="$(dirname "$0")"
check="$here/../check-skips.sh"
fail() { echo "FAIL: $*"; exit 1; }
out=$("$check" "$here/check_skips/allowed.xml" 2>&1) || fail "allowed skips rejected: $out"
grep -q "skipped, allowed: MultiHost.DiscoveryGoesOnlyThroughTheServers" <<<"$out" || fail "allowed skip not printed: $out"
out=$("$check" "$here/check_skips/not_allowed.xml" 2>&1) && fail "a skip outside the allow-list passed: $out"
grep -q "not allowed: Report.PicturesAreDrawn" <<<"$out" || fail "the gtest skip not named: $out"
grep -q "not allowed: other_test" <<<"$out" || fail "the CTest test not run not named: $out"
"$check" "$here/check_skips/missing.xml" >/dev/null 2>&1 && fail "a missing JUnit file passed"
echo "check-skips: allowed / not allowed / missing file as expected"
