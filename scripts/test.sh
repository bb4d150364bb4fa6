#!/usr/bin/env bash
# The whole test suite: lint, format, types, Python 3.8 compatibility of nodes/, pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export PATH="$PWD/.venv/bin:$PATH"
echo "== ruff"; ruff check . && ruff format --check .
echo "== mypy (pure packages)"; mypy nodes/common nodes/control nodes/sim nodes/bags nodes/simrun nodes/rosio/params.py nodes/rosio/sim_params.py nodes/rosio/param_files.py nodes/rosio/campaign.py nodes/rosio/dock_goal.py nodes/prediction.py dataset model pipeline
echo "== vermin (nodes/ must run on Python 3.8)"
vermin --no-tips --violations -t=3.8- --eval-annotations --backport dataclasses nodes/ model/predictor.py
echo "== pytest"; pytest "$@"
