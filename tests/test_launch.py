"""Launch files set every param their nodes read: nothing is left to a private param that an
earlier ``rosrun ... _name:=value`` may have left on a shared master.

The params a node reads are found by running its settings parser with a recording getter;
the launch files are resolved by roslaunch's own loader (no master needed).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, List, Set

import pytest
import yaml

from nodes.rosio.param_files import PARSERS, defaults, param_file

roslaunch_config = pytest.importorskip("roslaunch.config")

ROOT = Path(__file__).resolve().parents[1]


def params_read(node_type: str) -> Set[str]:
    """The params the node of executable ``node_type`` reads (its parsers' requests)."""
    node = node_type.replace(".py", "").replace("trial_runner_node", "trial_runner")
    return set(defaults(node)) | ({"out_dir"} if node == "trial_runner" else set())


def launched(path: Path, args: List[str]) -> Any:
    """The launch file resolved as ``roslaunch path args...`` would (roslaunch's loader reads
    ``name:=value`` arguments from sys.argv)."""
    saved = (list(sys.argv), os.environ.get("ROS_PACKAGE_PATH"))
    sys.argv[:] = ["roslaunch", *args]
    os.environ["ROS_PACKAGE_PATH"] = str(ROOT)
    try:
        return roslaunch_config.load_config_default([str(path)], None, verbose=False)
    finally:
        sys.argv[:] = saved[0]
        if saved[1] is None:
            os.environ.pop("ROS_PACKAGE_PATH")
        else:
            os.environ["ROS_PACKAGE_PATH"] = saved[1]


@pytest.mark.parametrize(
    ("launch", "args"),
    [("docking.launch", []), ("campaign.launch", ["out_dir:=/tmp/campaign"])],
)
def test_every_param_a_node_reads_is_set(launch: str, args: List[str]) -> None:
    config = launched(ROOT / "launch" / launch, args)
    assert config.nodes
    for node in config.nodes:
        prefix = f"/{node.name}/"
        given = {k[len(prefix) :] for k in config.params if k.startswith(prefix)}
        missing = params_read(node.type) - given
        assert not missing, f"{launch}: {node.name} relies on unset ~{sorted(missing)}"


@pytest.mark.parametrize("node", sorted(PARSERS))
def test_shipped_param_files_are_the_declared_defaults(node: str) -> None:
    shipped = yaml.safe_load((ROOT / "config" / f"{node}.yaml").read_text())
    assert shipped == param_file(node), "regenerate: .venv/bin/python scripts/write_config.py"


def test_the_check_notices_an_unset_param(tmp_path: Path) -> None:
    (tmp_path / "x.launch").write_text(
        '<launch><node pkg="agv_docking" type="wheel_controller_node.py" name="w">'
        '<param name="controller" value="default"/></node></launch>'
    )
    node = launched(tmp_path / "x.launch", []).nodes[0]
    assert {"rate_hz", "lockstep", "cpus"} <= params_read(node.type) - {"controller"}
