"""Regenerate config/agv.yaml from the dataclass defaults (a test checks they agree)."""

from __future__ import annotations

import sys
from pathlib import Path

import yaml

from nodes.sim.settings import AgvConfig, config_as_yaml_mapping

HEADER = """\
# Every number of the docking stack, with its default: simulated robot, world and sensors
# (sim), wheel speed loops (wheels), trial sampling (trials) and the two controller presets.
# Units are in the names. `agv-sim run --config FILE` and the ROS launch files take a file
# with any subset of these keys; the README explains where each number comes from.
# Regenerate with: .venv/bin/python scripts/write_config.py
"""


def render() -> str:
    body = yaml.safe_dump(config_as_yaml_mapping(AgvConfig()), sort_keys=False)
    return HEADER + body


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("config/agv.yaml")
    out.write_text(render(), encoding="utf-8")
