#!/bin/bash
cd /work/main
mkdir -p /work/secgov/res2
for i in $(seq 1 20); do
  AIRHOCKEY_BENCH_SECURITY=/work/secgov/final bench/vision/run_latency.sh build 20 > /work/secgov/res2/secured.$i.txt 2>&1
  if [ $((i % 4)) = 1 ]; then bench/vision/run_latency.sh build 20 > /work/secgov/res2/plain.$i.txt 2>&1; fi
  echo "$i done $(date +%T)"
done
