"""Parameters of the simulator-side nodes (sim_node, trial_runner), validated (pure).

Same conventions as ``nodes.rosio.params`` (``get(name, default)``, errors name ``~name``);
these load the whole config (``nodes.sim.settings.AgvConfig``), simulator sections included.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Tuple

from nodes.common import topics
from nodes.common.errors import ConfigError
from nodes.common.names import CONTROLLERS, SOURCES, WALL_CHOICES, WALL_TYPES
from nodes.rosio.params import (
    UNIT_SCALES,
    Getter,
    choice_param,
    config_param,
    flag_param,
    joint_names_param,
    lockstep_params,
    names_param,
    number_param,
    queue_size_param,
    retries_param,
    text_param,
)
from nodes.sim.settings import AgvConfig, load_config, world_config
from nodes.sim.world import WORLDS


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
    joint_names: Tuple[str, str] = topics.JOINT_NAMES
    laser_frame: str = topics.LASER_FRAME
    range_frames: Tuple[str, ...] = topics.RANGE_FRAMES


def world_param(get: Getter, config: AgvConfig) -> AgvConfig:
    """``config`` in the world preset ``~world`` ("", the default: the config's own world)."""
    name = get("world", "")
    if name in ("", None):
        return config
    if name not in WORLDS:
        raise ConfigError(f"~world: must be one of {', '.join(WORLDS)}, got {name!r}")
    return world_config(config, str(name))


def sim_settings(get: Getter) -> SimSettings:
    return SimSettings(
        config=world_param(get, config_param(get, load_config)),
        real_time_factor=number_param(get, "real_time_factor", 1.0, 0.01, 1000.0),
        range_scale=UNIT_SCALES[choice_param(get, "range_units", "mm", UNIT_SCALES)],
        noise=flag_param(get, "noise", True),
        **lockstep_params(get, True),
        queue_size=queue_size_param(get),
        controller_sensor=choice_param(get, "controller_sensor", "both", (*SOURCES, "both")),
        joint_names=joint_names_param(get),
        laser_frame=text_param(get, "laser_frame", topics.LASER_FRAME),
        range_frames=names_param(get, "range_frames", topics.RANGE_FRAMES),
    )


@dataclass(frozen=True)
class TrialPose:
    """What ``~reset`` puts the simulated robot at (read at each reset call)."""

    distance_mm: float
    angle_rad: float
    noise_seed: int
    wall: str
    reset_id: int = 0  # echoed on /sim/reset_done, so the caller knows its own reset
    x_mm: float = 0.0  # along the wall (an L corner's start: end_wall_x_mm before the wall)


def trial_pose(get: Getter) -> TrialPose:
    raw = get("noise_seed", 0)
    # a 64-bit seed exceeds XML-RPC integers, so it may come as a decimal string
    seed = int(raw) if isinstance(raw, str) and raw.isdigit() else raw
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64:
        raise ConfigError(f"~noise_seed: must be an integer in [0, 2^64), got {raw!r}")
    return TrialPose(
        distance_mm=number_param(get, "initial_distance_mm", 500.0, 1.0, 10000.0),
        angle_rad=number_param(get, "initial_angle_rad", 0.0, -1.0, 1.0),
        noise_seed=seed,
        wall=choice_param(get, "wall", "straight", WALL_TYPES),
        reset_id=_reset_id(get),
        x_mm=number_param(get, "initial_x_mm", 0.0, -100000.0, 100000.0),
    )


def _reset_id(get: Getter) -> int:
    value = get("reset_id", 0)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"~reset_id: must be an integer, got {value!r}")
    return value


def optional_path(get: Getter, name: str) -> Optional[Path]:
    value = get(name, "")
    if not isinstance(value, str):
        raise ConfigError(f"~{name}: must be a path, got {value!r}")
    return Path(value) if value else None


# a campaign trial's timeout [s] where neither ~trial_timeout_s nor a longer sim.max_time_s
# in ~config sets one
DEFAULT_TRIAL_TIMEOUT_S = 120.0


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
    max_retries: int = 0  # the docking node's ~max_retries for every trial
    sensor: str = "pololu"  # the docking node's ~sensor (recorded)


def campaign_settings(get: Getter) -> CampaignSettings:
    trials = get("trials", 10)
    seed = get("seed", 0)
    for name, value in (("trials", trials), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"~{name}: must be an integer >= 0, got {value!r}")
    out = optional_path(get, "out_dir")
    if out is None:
        raise ConfigError("~out_dir: required (the folder the trial bags go to)")
    config = world_param(get, config_param(get, load_config))
    # (a trial lasts as long as the config's simulator horizon allows, at least the 120 s a
    # campaign has always had: a profile that trims at rest sets 270 s)
    timeout_s = max(DEFAULT_TRIAL_TIMEOUT_S, config.sim.max_time_s)
    return CampaignSettings(
        config=config,
        wall=choice_param(get, "wall", "both", WALL_CHOICES),
        trials=trials,
        seed=seed,
        out_dir=out,
        controller=choice_param(get, "controller", "default", CONTROLLERS),
        trial_timeout_s=number_param(get, "trial_timeout_s", timeout_s, 1.0, 3600.0),
        noise=flag_param(get, "noise", True),
        idle_priority=flag_param(get, "idle_priority", True),
        max_retries=retries_param(get),
        sensor=choice_param(get, "sensor", "pololu", SOURCES),
    )
