"""Node parameters: read from a plain mapping (rospy's private params), validated (pure).

Every node builds its settings through ``*_settings(get)`` where ``get(name, default)`` is
``rospy.get_param('~' + name, default)`` in the node and a dict lookup in the tests, so the
parsing is testable without a ROS master. Errors name the parameter (``~name``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, FrozenSet, Optional, Set

from nodes.errors import ConfigError
from nodes.settings import AgvConfig, load_config
from nodes.sim.world import WALL_TYPES

Getter = Callable[[str, Any], Any]
UNIT_SCALES = {"mm": 1.0, "m": 0.001}


def _number(
    get: Getter, name: str, default: float, low: float = -math.inf, high: float = math.inf
) -> float:
    value = get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"~{name}: must be a number, got {value!r}")
    if not low <= value <= high:
        raise ConfigError(f"~{name}: must be in [{low}, {high}], got {value!r}")
    return float(value)


def _choice(get: Getter, name: str, default: str, choices: Any) -> str:
    value = get(name, default)
    if value not in choices:
        raise ConfigError(f"~{name}: must be one of {', '.join(choices)}, got {value!r}")
    return str(value)


def _flag(get: Getter, name: str, default: bool) -> bool:
    value = get(name, default)
    if not isinstance(value, bool):
        raise ConfigError(f"~{name}: must be true or false, got {value!r}")
    return value


def _path(get: Getter, name: str) -> str:
    """A file-path param ("" when unset)."""
    path = get(name, "")
    if not isinstance(path, str):
        raise ConfigError(f"~{name}: must be a file path, got {path!r}")
    return path


def _queue_size(get: Getter) -> Optional[int]:
    """``~queue_size``: 0 (the default) publishes synchronously, writing each message to every
    subscriber's socket in the publishing thread (no queue thread hand-off: the lockstep loop's
    latency); N > 0 uses rospy's queued publishing with N-message queues. None means 0."""
    value = get("queue_size", 0)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(f"~queue_size: must be an integer >= 0, got {value!r}")
    return value or None


def _lockstep(get: Getter, default: bool) -> Dict[str, Any]:
    """``~lockstep`` and ``~lockstep_timeout_s`` (wall seconds a lockstep wait lasts at most),
    as keyword arguments of a node's settings."""
    return {
        "lockstep": _flag(get, "lockstep", default),
        "lockstep_timeout_s": _number(get, "lockstep_timeout_s", 0.1, 0.001, 10.0),
    }


def cpu_set(get: Getter) -> Optional[FrozenSet[int]]:
    """``~cpus``: the CPUs a node's threads may run on: "0", "0,2", "1-3" (or an integer, or
    a list of them); None for "" (the default) or "any": wherever the OS puts them
    (roslaunch drops an empty ``arg:=`` from the command line, so launch files take "any")."""
    value = get("cpus", "")
    if value == "any":
        return None
    bad = ConfigError(f"~cpus: must be CPU numbers like 0, 0,2 or 1-3, got {value!r}")
    if isinstance(value, int) and not isinstance(value, bool):
        value = str(value)
    elif isinstance(value, (list, tuple)):
        value = ",".join(str(v) for v in value)
    if not isinstance(value, str):
        raise bad
    cpus: Set[int] = set()
    for part in value.replace(" ", "").split(","):
        if not part:
            continue
        low, dash, high = part.partition("-")
        high = high if dash else low
        if not (low.isdigit() and high.isdigit() and int(low) <= int(high)):
            raise bad
        cpus.update(range(int(low), int(high) + 1))
    return frozenset(cpus) if cpus else None


def _config(get: Getter) -> AgvConfig:
    path = _path(get, "config")
    try:
        return load_config(Path(path) if path else None)
    except ConfigError as err:
        raise ConfigError(f"~config: {err}") from err


def _model_path(get: Getter) -> str:
    path = _path(get, "model_path")
    if path and not Path(path).is_file():
        raise ConfigError(f"~model_path: no such file {path!r}")
    return path


@dataclass(frozen=True)
class SimSettings:
    config: AgvConfig
    real_time_factor: float
    range_scale: float
    noise: bool
    lockstep: bool
    lockstep_timeout_s: float
    queue_size: Optional[int] = None
    controller_sensor: str = "both"


def sim_settings(get: Getter) -> SimSettings:
    return SimSettings(
        config=_config(get),
        real_time_factor=_number(get, "real_time_factor", 1.0, 0.01, 1000.0),
        range_scale=UNIT_SCALES[_choice(get, "range_units", "mm", UNIT_SCALES)],
        noise=_flag(get, "noise", True),
        **_lockstep(get, True),
        queue_size=_queue_size(get),
        controller_sensor=_choice(get, "controller_sensor", "both", ("pololu", "tfmini", "both")),
    )


@dataclass(frozen=True)
class TrialPose:
    """What ``~reset`` puts the simulated robot at (read at each reset call)."""

    distance_mm: float
    angle_rad: float
    noise_seed: int
    wall: str


def trial_pose(get: Getter) -> TrialPose:
    raw = get("noise_seed", 0)
    # a 64-bit seed exceeds XML-RPC integers, so it may come as a decimal string
    seed = int(raw) if isinstance(raw, str) and raw.isdigit() else raw
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64:
        raise ConfigError(f"~noise_seed: must be an integer in [0, 2^64), got {raw!r}")
    return TrialPose(
        distance_mm=_number(get, "initial_distance_mm", 500.0, 1.0, 10000.0),
        angle_rad=_number(get, "initial_angle_rad", 0.0, -1.0, 1.0),
        noise_seed=seed,
        wall=_choice(get, "wall", "straight", WALL_TYPES),
    )


@dataclass(frozen=True)
class DockingSettings:
    config: AgvConfig
    controller: str
    wall: str
    sensor: str
    distance_setpoint_mm: float
    front_setpoint_mm: float
    base_speed_rad_s: float
    range_scale: float
    autostart: bool
    control_rate_hz: float
    stale_timeout_s: float
    fault_timeout_s: float
    trigger: str
    model_path: str = ""
    max_docking_distance_mm: float = 20000.0
    queue_size: Optional[int] = None
    lockstep: bool = False
    lockstep_timeout_s: float = 0.1


def docking_settings(get: Getter) -> DockingSettings:
    config = _config(get)
    return DockingSettings(
        config=config,
        controller=_choice(get, "controller", "default", ("default", "legacy")),
        wall=_choice(get, "wall", "straight", WALL_TYPES),
        sensor=_choice(get, "sensor", "pololu", ("pololu", "tfmini")),
        distance_setpoint_mm=_number(get, "distance_setpoint_mm", 500.0, 50.0, 5000.0),
        front_setpoint_mm=_number(get, "front_setpoint_mm", 250.0, 50.0, 5000.0),
        base_speed_rad_s=_number(get, "base_speed_rad_s", 2.5, 0.5, 20.0),
        range_scale=UNIT_SCALES[_choice(get, "range_units", "mm", UNIT_SCALES)],
        autostart=_flag(get, "autostart", False),
        control_rate_hz=_number(get, "control_rate_hz", config.sim.control_rate_hz, 1.0, 1000.0),
        stale_timeout_s=_number(get, "stale_timeout_s", 0.3, 0.01, 10.0),
        fault_timeout_s=_number(get, "fault_timeout_s", 1.0, 0.01, 60.0),
        trigger=_choice(get, "trigger", "joint_states", ("joint_states", "timer")),
        model_path=_model_path(get),
        max_docking_distance_mm=_number(get, "max_docking_distance_mm", 20000.0, 1.0, 1e7),
        queue_size=_queue_size(get),
        **_lockstep(get, False),
    )


@dataclass(frozen=True)
class WheelSettings:
    config: AgvConfig
    controller: str
    rate_hz: float
    stale_timeout_s: float
    queue_size: Optional[int] = None
    lockstep: bool = False
    lockstep_timeout_s: float = 0.1


def wheel_settings(get: Getter) -> WheelSettings:
    config = _config(get)
    return WheelSettings(
        config=config,
        controller=_choice(get, "controller", "default", ("default", "legacy")),
        rate_hz=_number(get, "rate_hz", config.sim.control_rate_hz, 1.0, 1000.0),
        stale_timeout_s=_number(get, "stale_timeout_s", 0.2, 0.01, 10.0),
        queue_size=_queue_size(get),
        **_lockstep(get, False),
    )


def optional_path(get: Getter, name: str) -> Optional[Path]:
    value = get(name, "")
    if not isinstance(value, str):
        raise ConfigError(f"~{name}: must be a path, got {value!r}")
    return Path(value) if value else None


@dataclass(frozen=True)
class CampaignSettings:
    config: AgvConfig
    wall: str
    trials: int
    seed: int
    out_dir: Path
    controller: str
    trial_timeout_s: float
    noise: bool
    idle_priority: bool = True


def campaign_settings(get: Getter) -> CampaignSettings:
    trials = get("trials", 10)
    seed = get("seed", 0)
    for name, value in (("trials", trials), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"~{name}: must be an integer >= 0, got {value!r}")
    out = optional_path(get, "out_dir")
    if out is None:
        raise ConfigError("~out_dir: required (the folder the trial bags go to)")
    return CampaignSettings(
        config=_config(get),
        wall=_choice(get, "wall", "both", (*WALL_TYPES, "both")),
        trials=trials,
        seed=seed,
        out_dir=out,
        controller=_choice(get, "controller", "default", ("default", "legacy")),
        trial_timeout_s=_number(get, "trial_timeout_s", 120.0, 1.0, 3600.0),
        noise=_flag(get, "noise", True),
        idle_priority=_flag(get, "idle_priority", True),
    )
