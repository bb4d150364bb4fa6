#!/usr/bin/env bash
# The main job (README "Quick start"): set everything up, then run `agv-main`: a ROS docking
# campaign, a headless sweep, the datasets, the model, its evaluation and reports/<run>/.
# Re-running reuses finished steps; arguments go to agv-main (e.g. --redo, --run NAME).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/env.sh
exec .venv/bin/agv-main "$@"
