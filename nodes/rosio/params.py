"""Node parameters: read from a plain mapping (rospy's private params), validated (pure).

Robot-side nodes (docking, wheels) load only the control part of ``~config``
(``nodes.control.settings``); the simulator's nodes take theirs from ``nodes.rosio.sim_params``.
Every node builds its settings through ``*_settings(get)`` where ``get(name, default)`` is
``rospy.get_param('~' + name, default)`` in the node and a dict lookup in the tests, so the
parsing is testable without a ROS master. Errors name the parameter (``~name``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, FrozenSet, Optional, Sequence, Set, Tuple, TypeVar

from nodes.common import topics
from nodes.common.errors import ConfigError
from nodes.common.names import CONTROLLERS, SOURCES, WALL_TYPES
from nodes.control.settings import CONTROL_RATE_HZ, ControlConfig, load_control_config

Getter = Callable[[str, Any], Any]
T = TypeVar("T")
UNIT_SCALES = {"mm": 1.0, "m": 0.001}


def number_param(
    get: Getter, name: str, default: float, low: float = -math.inf, high: float = math.inf
) -> float:
    value = get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"~{name}: must be a number, got {value!r}")
    if not low <= value <= high:
        raise ConfigError(f"~{name}: must be in [{low}, {high}], got {value!r}")
    return float(value)


def choice_param(get: Getter, name: str, default: str, choices: Any) -> str:
    value = get(name, default)
    if value not in choices:
        raise ConfigError(f"~{name}: must be one of {', '.join(choices)}, got {value!r}")
    return str(value)


def flag_param(get: Getter, name: str, default: bool) -> bool:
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


def queue_size_param(get: Getter) -> Optional[int]:
    """``~queue_size``: 0 (the default) publishes synchronously, writing each message to every
    subscriber's socket in the publishing thread (no queue thread hand-off: the lockstep loop's
    latency); N > 0 uses rospy's queued publishing with N-message queues. None means 0."""
    value = get("queue_size", 0)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(f"~queue_size: must be an integer >= 0, got {value!r}")
    return value or None


MAX_RETRIES = 10  # ~max_retries and a Dock goal's max_retries at most


def retries_param(get: Getter) -> int:
    """``~max_retries``: approaches after a failed one (0, the default: none)."""
    value = get("max_retries", 0)
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_RETRIES:
        raise ConfigError(f"~max_retries: must be an integer in [0, {MAX_RETRIES}], got {value!r}")
    return value


def lockstep_params(get: Getter, default: bool) -> Dict[str, Any]:
    """``~lockstep`` and ``~lockstep_timeout_s`` (wall seconds a lockstep wait lasts at most),
    as keyword arguments of a node's settings."""
    return {
        "lockstep": flag_param(get, "lockstep", default),
        "lockstep_timeout_s": number_param(get, "lockstep_timeout_s", 0.1, 0.001, 10.0),
    }


def joint_names_param(get: Getter) -> Tuple[str, str]:
    """``~joint_names``: the wheels' joint names in /joint_states, [left, right] (default:
    the legacy robot's, nodes.common.topics.JOINT_NAMES)."""
    left, right = names_param(get, "joint_names", topics.JOINT_NAMES)
    return left, right


def names_param(get: Getter, name: str, default: Sequence[str]) -> Tuple[str, ...]:
    """A list of non-empty strings as long as ``default`` (frame ids, say)."""
    value = get(name, list(default))
    ok = isinstance(value, (list, tuple)) and len(value) == len(default)
    if not ok or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(
            f"~{name}: must be a list of {len(default)} non-empty names, got {value!r}"
        )
    return tuple(str(v) for v in value)


def text_param(get: Getter, name: str, default: str) -> str:
    """A non-empty string param (a frame id, say)."""
    value = get(name, default)
    if not isinstance(value, str) or not value:
        raise ConfigError(f"~{name}: must be a non-empty string, got {value!r}")
    return value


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


def config_path(get: Getter) -> Optional[Path]:
    """``~config``: the YAML file of overrides (None when unset)."""
    path = _path(get, "config")
    return Path(path) if path else None


def config_param(get: Getter, load: Callable[[Optional[Path]], T]) -> T:
    """``~config`` loaded with ``load`` (the robot side's or the simulator's loader); an
    error in the file is named as the param's."""
    try:
        return load(config_path(get))
    except ConfigError as err:
        raise ConfigError(f"~config: {err}") from err


def _model_path(get: Getter) -> str:
    path = _path(get, "model_path")
    if path and not Path(path).is_file():
        raise ConfigError(f"~model_path: no such file {path!r}")
    return path


@dataclass(frozen=True)
class DockingSettings:
    config: ControlConfig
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
    joint_names: Tuple[str, str] = topics.JOINT_NAMES
    max_retries: int = 0  # approaches after a failed one (controllers.<preset>.retry)


def docking_settings(get: Getter) -> DockingSettings:
    config = config_param(get, load_control_config)
    return DockingSettings(
        config=config,
        controller=choice_param(get, "controller", "default", CONTROLLERS),
        wall=choice_param(get, "wall", "straight", WALL_TYPES),
        sensor=choice_param(get, "sensor", "pololu", SOURCES),
        distance_setpoint_mm=number_param(get, "distance_setpoint_mm", 500.0, 50.0, 5000.0),
        front_setpoint_mm=number_param(get, "front_setpoint_mm", 250.0, 50.0, 5000.0),
        base_speed_rad_s=number_param(get, "base_speed_rad_s", 2.5, 0.5, 20.0),
        range_scale=UNIT_SCALES[choice_param(get, "range_units", "mm", UNIT_SCALES)],
        autostart=flag_param(get, "autostart", False),
        control_rate_hz=number_param(get, "control_rate_hz", CONTROL_RATE_HZ, 1.0, 1000.0),
        stale_timeout_s=number_param(get, "stale_timeout_s", 0.3, 0.01, 10.0),
        fault_timeout_s=number_param(get, "fault_timeout_s", 1.0, 0.01, 60.0),
        trigger=choice_param(get, "trigger", "joint_states", ("joint_states", "timer")),
        model_path=_model_path(get),
        max_docking_distance_mm=number_param(get, "max_docking_distance_mm", 20000.0, 1.0, 1e7),
        queue_size=queue_size_param(get),
        **lockstep_params(get, False),
        joint_names=joint_names_param(get),
        max_retries=retries_param(get),
    )


@dataclass(frozen=True)
class WheelSettings:
    config: ControlConfig
    controller: str
    rate_hz: float
    stale_timeout_s: float
    queue_size: Optional[int] = None
    lockstep: bool = False
    lockstep_timeout_s: float = 0.1
    joint_names: Tuple[str, str] = topics.JOINT_NAMES


def wheel_settings(get: Getter) -> WheelSettings:
    config = config_param(get, load_control_config)
    return WheelSettings(
        config=config,
        controller=choice_param(get, "controller", "default", CONTROLLERS),
        rate_hz=number_param(get, "rate_hz", CONTROL_RATE_HZ, 1.0, 1000.0),
        stale_timeout_s=number_param(get, "stale_timeout_s", 0.2, 0.01, 10.0),
        queue_size=queue_size_param(get),
        **lockstep_params(get, False),
        joint_names=joint_names_param(get),
    )
