#!/usr/bin/env bash
# Transfer (README "Transfer"): the legacy preset swept on the calibrated robot, a dataset and
# a network from that sweep, and the network scored on the real legacy rides. Each output is
# this script's own (bags/runs/transfer, runs/transfer, reports/transfer) and is replaced on a
# re-run. Options: TRIALS (2500), SEED (0), CONFIG (config/robots/vc200-legacy-script.yaml),
# RIDES (../shared/data/legacy-robot) from the environment.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
TRIALS="${TRIALS:-2500}"
SEED="${SEED:-0}"
CONFIG="${CONFIG:-config/robots/vc200-legacy-script.yaml}"
RIDES="${RIDES:-../shared/data/legacy-robot}"
BIN=.venv/bin
BAGS=bags/runs/transfer/sweep
DATA=runs/transfer/data
REPORT=reports/transfer/legacy
echo "transfer: sweep of $TRIALS straight trials, legacy preset, --config $CONFIG, seed $SEED"
rm -rf "$BAGS"
"$BIN/agv-sim" run --wall straight --trials "$TRIALS" --seed "$SEED" --controller legacy \
    --config "$CONFIG" --out "$BAGS" --record-hz 5 --no-scan --jobs 2
echo "transfer: datasets"
"$BIN/agv-dataset" build "$BAGS" -o "$DATA/sweep" --jobs 2 --force --quiet
"$BIN/agv-dataset" import-legacy "$RIDES" -o "$DATA/legacy" --force --quiet
echo "transfer: network"
"$BIN/agv-model" train "$DATA/sweep" -o runs/transfer/model --seed "$SEED" --force --quiet
echo "transfer: the network on the real rides"
"$BIN/agv-model" evaluate runs/transfer/model "$DATA/legacy" -o "$REPORT" --force \
    --title "Transfer: the network of the calibrated legacy sweep on the legacy rides"
echo "transfer: report in $REPORT/report.md"
