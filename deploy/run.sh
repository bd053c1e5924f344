#!/usr/bin/env bash
# Installs what is missing, builds, and runs the main job on this host: a short fine-tuning
# campaign (configs/campaign/short.yaml: data collection, value-function pre-training, fine-tuning
# and evaluation episodes, from the shipped pre-trained policy) against the built-in simulator in
# lock-step, every service a separate process over DDS. Ends by printing where the report is.
# Usage: deploy/run.sh [CAMPAIGN.yaml] [airhockey campaign run options...]
#   e.g. deploy/run.sh configs/campaign/paper.yaml --run-dir runs/paper   (the paper's campaign)
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
deploy/build.sh
campaign=configs/campaign/short.yaml
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then campaign=$1; shift; fi
args=("$@")
if [[ " ${args[*]} " != *" --run-dir "* ]]; then
  args+=(--run-dir "runs/$(basename "$campaign" .yaml)_$(date +%Y%m%d_%H%M%S)")
fi
exec "${BUILD_DIR:-build}/bin/airhockey" campaign run "$campaign" "${args[@]}"
