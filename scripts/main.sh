#!/usr/bin/env bash
# The main job. For now: set everything up, then a headless docking sweep of both wall types
# with the default controller, printing its summary (later stages add the ROS campaign,
# the dataset, the model and the report). Extra arguments go to `agv-sim run`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "main: headless docking sweep (agv-sim run --wall both --trials 500 --seed 0 $*)" >&2
exec .venv/bin/agv-sim run --wall both --trials 500 --seed 0 "$@"
