"""Regenerate config/agv.yaml from the dataclass defaults and config/<node>.yaml from the
node params' declared defaults (tests check that the shipped files agree)."""

from __future__ import annotations

import sys
from pathlib import Path

import yaml

from nodes.rosio.param_files import PARSERS, param_file
from nodes.sim.settings import AgvConfig, config_as_yaml_mapping

HEADER = """\
# Every number of the docking stack, with its default: simulated robot, world and sensors
# (sim), wheel speed loops (wheels), trial sampling (trials) and the two controller presets.
# Units are in the names. `agv-sim run --config FILE` and the ROS launch files take a file
# with any subset of these keys; the README explains where each number comes from.
# Regenerate with: .venv/bin/python scripts/write_config.py
"""
NODE_HEADER = """\
# {node} private params (see the node's docstring): every one it reads, loaded by the launch
# files, so that none is left to what an earlier rosrun set on the master. Robot and sensor
# numbers live in agv.yaml. Regenerate with: .venv/bin/python scripts/write_config.py
"""


def render() -> str:
    body = yaml.safe_dump(config_as_yaml_mapping(AgvConfig()), sort_keys=False)
    return HEADER + body


def render_node(node: str) -> str:
    return NODE_HEADER.format(node=node) + yaml.safe_dump(param_file(node), sort_keys=True)


if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("config")
    (folder / "agv.yaml").write_text(render(), encoding="utf-8")
    for node in PARSERS:
        (folder / f"{node}.yaml").write_text(render_node(node), encoding="utf-8")
