"""The whole configuration in one place: simulator, wheel loops, controllers, trial sampling.

``config/agv.yaml`` holds every number with its default; ``load_config`` reads a YAML file of
overrides (any subset of that file) onto the defaults, and names the field at fault on error.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Sequence

from nodes.common.config import from_mapping, merge, read_config_yaml, require, to_mapping
from nodes.common.names import CONTROLLERS
from nodes.control.docking import DockingConfig
from nodes.control.settings import ControlConfig, merge_controllers
from nodes.control.wheels import WheelControlConfig, legacy_wheels
from nodes.sim.faults import FaultConfig
from nodes.sim.simulator import SimConfig
from nodes.sim.trials import TrialSamplingConfig
from nodes.sim.world import with_world

_CONTROL = ControlConfig()


@dataclass(frozen=True)
class AgvConfig:
    """Everything a docking run needs: the simulator, trial sampling and the robot-side
    :class:`~nodes.control.settings.ControlConfig` (its fields, flat, as the YAML has them)."""

    sim: SimConfig = field(default_factory=SimConfig)
    wheels: WheelControlConfig = field(default_factory=WheelControlConfig)
    legacy_wheels: WheelControlConfig = field(default_factory=legacy_wheels)
    trials: TrialSamplingConfig = field(default_factory=TrialSamplingConfig)
    default_controller: DockingConfig = field(default_factory=DockingConfig)
    legacy_controller: DockingConfig = field(default_factory=lambda: _CONTROL.legacy_controller)

    def __post_init__(self) -> None:
        self._check_trials()

    def _check_trials(self) -> None:
        """Sampled trials must be ones the robot can run safely: each preset's safety limits
        for the setpoint and speed, and a start clear of the wall."""
        t, robot = self.trials, self.sim.robot
        clear = robot.footprint_half_width_mm + t.min_clearance_mm
        require(
            t.distance_mm[0] >= clear,
            "trials.distance_mm",
            f"must start >= {clear:g} mm from the wall (half-width "
            f"{robot.footprint_half_width_mm:g} + min_clearance_mm {t.min_clearance_mm:g}), "
            f"got {t.distance_mm[0]:g}",
        )
        world = self.sim.world
        behind = world.end_wall_x_mm - t.end_wall_ahead_mm[1] - robot.footprint_rear_mm
        require(
            behind > world.side_wall_start_x_mm,
            "trials.end_wall_ahead_mm",
            f"an L start {t.end_wall_ahead_mm[1]:g} mm before the end wall (sim.world."
            f"end_wall_x_mm {world.end_wall_x_mm:g}) would put the robot's rear beyond the side "
            f"wall's start ({world.side_wall_start_x_mm:g})",
        )
        for name in CONTROLLERS:
            safety = getattr(self, f"{name}_controller").safety
            for value, speed in (
                (t.distance_setpoint_mm[0], t.base_speed_rad_s[0]),
                (t.distance_setpoint_mm[1], t.base_speed_rad_s[1]),
            ):
                problem = safety.goal_problem(value, speed)
                require(problem is None, "trials", f"{problem} (controllers.{name}.safety)")

    @property
    def control(self) -> ControlConfig:
        """The robot-side part (what the docking and wheel nodes load)."""
        return ControlConfig(
            self.wheels, self.legacy_wheels, self.default_controller, self.legacy_controller
        )

    def controller(self, name: str) -> DockingConfig:
        return self.control.controller(name)

    def wheel_loops(self, name: str) -> WheelControlConfig:
        """The wheel loops that go with controller preset ``name``."""
        return self.control.wheel_loops(name)


def config_from_mapping(data: Mapping[str, Any], where: str = "") -> AgvConfig:
    """Overrides (a subset of config/agv.yaml) onto the defaults."""
    prefix = f"{where}: " if where else ""
    data = dict(data)
    controllers = data.pop("controllers", None)
    base = to_mapping(AgvConfig())
    for key in data:
        require(
            key in base,
            f"{prefix}{key}",
            f"unknown section (known: {', '.join(sorted(base))}, controllers)",
        )
    merged = merge(merge_controllers(base, controllers, prefix), data)
    try:
        return from_mapping(AgvConfig, merged)
    except ValueError as err:
        raise type(err)(f"{prefix}{err}") from err


def resolve_noise(config: AgvConfig, noise: bool = True) -> AgvConfig:
    """The config a run really uses: every random error (noise, spikes, dropouts) off when the
    run asks for no noise (``--no-noise``, ``~noise false``) or the config says
    ``sim.noise: false``; otherwise ``config`` itself."""
    if noise and config.sim.noise:
        return config
    return replace(config, sim=config.sim.without_noise())


def with_faults(config: AgvConfig, names: Sequence[str]) -> AgvConfig:
    """``config`` with the faults ``names`` injected (``--fault``): a fault the config already
    lists keeps its settings, the others get their defaults."""
    have = {f.name for f in config.sim.faults}
    added = tuple(FaultConfig(n) for n in dict.fromkeys(names) if n not in have)
    if not added:
        return config
    return replace(config, sim=replace(config.sim, faults=config.sim.faults + added))


def world_config(config: AgvConfig, world: Optional[str]) -> AgvConfig:
    """``config`` in world preset ``world`` (``--world``; None: as it is)."""
    if world is None:
        return config
    return replace(config, sim=replace(config.sim, world=with_world(config.sim.world, world)))


def load_config(path: Optional[Path] = None) -> AgvConfig:
    """Defaults, with the YAML file at ``path`` (if any) applied on top."""
    if path is None:
        return AgvConfig()
    return config_from_mapping(read_config_yaml(Path(path)), str(path))


def config_as_yaml_mapping(config: AgvConfig) -> Dict[str, Any]:
    """The YAML layout of a config (controllers grouped under ``controllers``)."""
    flat = to_mapping(config)
    return {
        "sim": flat["sim"],
        "wheels": flat["wheels"],
        "legacy_wheels": flat["legacy_wheels"],
        "trials": flat["trials"],
        "controllers": {
            "default": flat["default_controller"],
            "legacy": flat["legacy_controller"],
        },
    }
