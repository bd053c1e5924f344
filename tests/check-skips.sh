#!/usr/bin/env bash
# Fails when a test did not run: a CTest test reported as skipped or not run, or a GoogleTest case
# that skipped itself (GTEST_SKIP), unless tests/skip-allowlist.txt allows it. A skip is not a
# pass. Reads CTest's JUnit file (ctest --output-junit), which holds each test's output.
#   tests/check-skips.sh BUILD/junit.xml
set -euo pipefail
junit="$1"
allow="$(dirname "$0")/skip-allowlist.txt"
[[ -f "$junit" ]] || { echo "check-skips: no JUnit file $junit" >&2; exit 2; }

patterns=()
if [[ -f "$allow" ]]; then
  while IFS= read -r line; do
    line="${line%%#*}"
    line="${line//[[:space:]]/}"
    [[ -n "$line" ]] && patterns+=("$line")
  done < "$allow"
fi
echo "check-skips: allowed to skip (tests/skip-allowlist.txt): ${patterns[*]:-none}"

# CTest level: <testcase name="..." ... status="notrun"> (skipped, or never started).
mapfile -t skipped < <(
  { sed -n 's/.*<testcase name="\([^"]*\)".*status="\(notrun\|disabled\)".*/\1/p' "$junit"
    grep -o '\[  SKIPPED \] [A-Za-z_][A-Za-z0-9_]*\.[A-Za-z0-9_/]*' "$junit" | sed 's/^\[  SKIPPED \] //'
  } | sort -u)

bad=0
for name in "${skipped[@]}"; do
  [[ -z "$name" ]] && continue
  ok=0
  for p in "${patterns[@]}"; do
    # shellcheck disable=SC2053  # the allow-list entries are glob patterns
    [[ "$name" == $p ]] && ok=1
  done
  if [[ $ok == 1 ]]; then
    echo "check-skips: skipped, allowed: $name"
  else
    echo "check-skips: SKIPPED, not allowed: $name" >&2
    bad=1
  fi
done
[[ $bad == 0 ]] && echo "check-skips: every test that did not run is on the allow-list (${#skipped[@]} skipped)"
exit "$bad"
