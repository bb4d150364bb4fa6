"""The node param files (config/<node>.yaml) made from the params' one declaration: each
node's settings parser, run with a getter that records the default it asks for.

``scripts/write_config.py`` writes them; a test checks the shipped files equal them, and
tests/test_launch.py that the launch files leave no param a node reads unset.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, List

from nodes.rosio.params import cpu_set, docking_settings, wheel_settings
from nodes.rosio.sim_params import campaign_settings, sim_settings, trial_pose

# node -> the parsers that read its params (the first is its settings, the rest its calls)
PARSERS: Dict[str, List[Callable[[Any], Any]]] = {
    "sim_node": [sim_settings, trial_pose, cpu_set],
    "docking_node": [docking_settings, cpu_set],
    "wheel_controller_node": [wheel_settings, cpu_set],
    "trial_runner": [campaign_settings, cpu_set],
}
# What the launch files run with where it differs from a bare rosrun's defaults: a docking
# one can watch (docking.launch), and a start the simulator's first trial is drawn near.
LAUNCH_VALUES: Dict[str, Dict[str, Any]] = {
    "sim_node": {"initial_distance_mm": 600.0, "initial_angle_rad": 0.1},
    "docking_node": {"distance_setpoint_mm": 400.0, "base_speed_rad_s": 2.6},
}
REQUIRED = {"out_dir"}  # launch arguments without a default: not in the files


def defaults(node: str) -> Dict[str, Any]:
    """Every param node ``node`` reads, with the default its parser declares (YAML-ready)."""
    found: Dict[str, Any] = {}

    def get(name: str, default: Any) -> Any:
        if name in REQUIRED:
            return "/nonexistent/placeholder"
        found[name] = list(default) if isinstance(default, tuple) else default
        return default

    for parse in PARSERS[node]:
        parse(get)
    return found


def param_file(node: str) -> Dict[str, Any]:
    """The contents of config/<node>.yaml."""
    return {**defaults(node), **LAUNCH_VALUES.get(node, {})}
