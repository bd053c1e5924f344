#!/usr/bin/env bash
# The camera pipeline's latency with every service as its own process on this machine: starts the
# demo manifest (health, simulator in real time with the nominal profile, vision, estimator) on a
# domain of its own and runs `airhockey latency` beside it (docs/vision.md, "Latency").
# Usage: bench/vision/run_latency.sh [build-dir] [seconds]     (defaults: build, 30)
# AIRHOCKEY_BENCH_SECURITY=DIR: everything secured with the lab's security folder DIR
# (deploy/security/make-pki.sh), for the cost of DDS Security (docs/deployment.md).
set -euo pipefail
build=${1:-build}
seconds=${2:-30}
domain=${AIRHOCKEY_BENCH_DOMAIN:-$((201 + $$ % 30))}
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
logs=$(mktemp -d /tmp/airhockey_latency.XXXXXX)
secure_launch=()
secure_tool=()
if [ -n "${AIRHOCKEY_BENCH_SECURITY:-}" ]; then
  secure_launch=(--dds-security "$AIRHOCKEY_BENCH_SECURITY")
  secure_tool=(--dds-participant airhockey.participant.secure --dds-security "$AIRHOCKEY_BENCH_SECURITY")
  echo "secured with $AIRHOCKEY_BENCH_SECURITY"
fi
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg); domain $domain; logs in $logs"
"$build/bin/airhockey" launch configs/launch/demo.yaml --domain "$domain" --log-dir "$logs" "${secure_launch[@]}" \
  --duration-s $((seconds + 15)) > "$logs/launch.out" 2>&1 &
launch=$!
trap 'kill -INT $launch 2>/dev/null || true; wait $launch 2>/dev/null || true' EXIT
# The services need a few seconds to start and the vision service to find the table pose.
"$build/bin/airhockey" latency --domain "$domain" "${secure_tool[@]}" --warmup-s 6 --duration-s "$seconds" --report-s 3600
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
