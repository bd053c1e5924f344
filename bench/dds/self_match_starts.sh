#!/usr/bin/env bash
# Fast DDS matching between our own processes: STARTS starts of the demo set (health monitor,
# simulator in real time with its camera, vision, estimator), each on a fresh domain, with the
# XTypes type information in discovery on or off (AIRHOCKEY_DDS_TYPE_INFORMATION). A start passes
# when `airhockey status`, 6 s in, sees all four services alive and the three streams that need a
# writer matched in another process flowing: puck detections (vision got the simulator's frames),
# puck states (the estimator got vision's detections) and world states. Prints a line per start
# and a summary; exits 1 if any start failed.
#   bench/dds/self_match_starts.sh [BUILD_DIR] [STARTS] [on|off]
set -u
cd "$(dirname "$0")/../.."
build=${1:-build}; starts=${2:-50}; info=${3:-off}
bin=$build/bin
export AIRHOCKEY_DDS_TYPE_INFORMATION=$info
failed=0
out=$(mktemp -d /tmp/self_match.XXXXXX)
for i in $(seq 1 "$starts"); do
  domain=$((180 + i % 40))
  "$bin/airhockey" launch configs/launch/demo.yaml --domain "$domain" --duration-s 10 > "$out/launch_$i.log" 2>&1 &
  launcher=$!
  sleep 6
  "$bin/airhockey" status --domain "$domain" --listen-s 2 > "$out/status_$i.txt" 2>&1
  wait "$launcher"
  alive=$(grep -cE "^(health|simulator|vision|estimator) .* alive " "$out/status_$i.txt")
  rate() { awk -v t="$1" '$1 ~ t"$" {print int($4)}' "$out/status_$i.txt"; }
  det=$(rate puck_detection); puck=$(rate puck_state); world=$(rate world_state)
  ok=yes
  [ "$alive" = 4 ] && [ "${det:-0}" -ge 100 ] && [ "${puck:-0}" -ge 100 ] && [ "${world:-0}" -ge 40 ] || ok=no
  [ $ok = no ] && failed=$((failed + 1))
  echo "start $i domain $domain: alive $alive/4, detections ${det:-0} Hz, puck states ${puck:-0} Hz, world states ${world:-0} Hz: $ok"
done
echo "type information $info: $((starts - failed)) of $starts starts matched everything (logs: $out)"
[ $failed = 0 ]
