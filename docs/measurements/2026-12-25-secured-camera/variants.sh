#!/bin/bash
cd /work/main
mkdir -p /work/secgov/res
for round in 1 2; do
for v in plain base v1_rtps_none v2_cam_sign v3_cam_none v4_cam_sign_rtps_sign; do
  if [ $v = plain ]; then
    bench/vision/run_latency.sh build 20 > /work/secgov/res/$v.$round.txt 2>&1
  else
    AIRHOCKEY_BENCH_SECURITY=/work/secgov/$v bench/vision/run_latency.sh build 20 > /work/secgov/res/$v.$round.txt 2>&1
  fi
  echo "$v $round done $(date +%T)"
done; done
