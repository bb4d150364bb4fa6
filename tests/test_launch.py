"""Launch files set every param their nodes read: nothing is left to a private param that an
earlier ``rosrun ... _name:=value`` may have left on a shared master.

The params a node reads are found by running its settings parser with a recording getter;
the launch files are resolved by roslaunch's own loader (no master needed).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Callable, Dict, List, Set

import pytest

from nodes.rosio.params import cpu_set, docking_settings, wheel_settings
from nodes.rosio.sim_params import campaign_settings, sim_settings, trial_pose

roslaunch_config = pytest.importorskip("roslaunch.config")

ROOT = Path(__file__).resolve().parents[1]
PARSERS: Dict[str, List[Callable[[Any], Any]]] = {
    "sim_node.py": [sim_settings, trial_pose],
    "docking_node.py": [docking_settings],
    "wheel_controller_node.py": [wheel_settings],
    "trial_runner_node.py": [campaign_settings],
}


def params_read(node_type: str) -> Set[str]:
    names: Set[str] = set()

    def get(name: str, default: Any) -> Any:
        names.add(name)
        return "/tmp/out" if name == "out_dir" else default

    for parse in [*PARSERS[node_type], cpu_set]:
        parse(get)
    return names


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


def test_the_check_notices_an_unset_param(tmp_path: Path) -> None:
    (tmp_path / "x.launch").write_text(
        '<launch><node pkg="agv_docking" type="wheel_controller_node.py" name="w">'
        '<param name="controller" value="default"/></node></launch>'
    )
    node = launched(tmp_path / "x.launch", []).nodes[0]
    assert {"rate_hz", "lockstep", "cpus"} <= params_read(node.type) - {"controller"}
