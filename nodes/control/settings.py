"""The robot-side part of the configuration: wheel loops and the two controller presets.

What runs on the robot (docking and wheel nodes) loads only this from ``config/agv.yaml``:
the sections ``wheels``, ``legacy_wheels`` and ``controllers``. The simulator's sections
(``sim``, ``trials``) are the simulator's to read and check (``nodes.sim.settings``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Mapping, Optional

from nodes.common.config import from_mapping, merge, read_config_yaml, require, to_mapping
from nodes.common.names import CONTROLLERS
from nodes.control.docking import PRESETS, DockingConfig
from nodes.control.wheels import WheelControlConfig, legacy_wheels

# The control loop's default rate [Hz]: the simulator's step and the nodes' loops.
CONTROL_RATE_HZ = 50.0
CONTROL_SECTIONS = ("wheels", "legacy_wheels", "controllers")


def _legacy() -> DockingConfig:
    return PRESETS["legacy"]()


@dataclass(frozen=True)
class ControlConfig:
    """The wheel loops and controller presets a docking run uses."""

    wheels: WheelControlConfig = field(default_factory=WheelControlConfig)
    legacy_wheels: WheelControlConfig = field(default_factory=legacy_wheels)
    default_controller: DockingConfig = field(default_factory=DockingConfig)
    legacy_controller: DockingConfig = field(default_factory=_legacy)

    def controller(self, name: str) -> DockingConfig:
        require(name in PRESETS, "controller", f"must be one of {', '.join(PRESETS)}, got {name!r}")
        result: DockingConfig = getattr(self, f"{name}_controller")
        return result

    def wheel_loops(self, name: str) -> WheelControlConfig:
        """The wheel loops that go with controller preset ``name``."""
        self.controller(name)
        return self.legacy_wheels if name == "legacy" else self.wheels


def merge_controllers(base: Dict[str, Any], controllers: Any, prefix: str) -> Dict[str, Any]:
    """``base`` (flat field form, ``<name>_controller``) with a YAML ``controllers`` section
    merged on; an unknown preset is named."""
    controllers = controllers or {}
    require(isinstance(controllers, dict), f"{prefix}controllers", "must be a mapping")
    merged = dict(base)
    for name in controllers:
        require(
            name in CONTROLLERS,
            f"{prefix}controllers.{name}",
            f"unknown controller (known: {', '.join(CONTROLLERS)})",
        )
        merged[f"{name}_controller"] = merge(merged[f"{name}_controller"], controllers[name] or {})
    return merged


def control_config_from_mapping(data: Mapping[str, Any], where: str = "") -> ControlConfig:
    """The robot-side sections of a whole config file (others are left to the simulator)."""
    prefix = f"{where}: " if where else ""
    base = merge_controllers(to_mapping(ControlConfig()), data.get("controllers"), prefix)
    ours = {k: v for k, v in data.items() if k in CONTROL_SECTIONS and k != "controllers"}
    try:
        return from_mapping(ControlConfig, merge(base, ours))
    except ValueError as err:
        raise type(err)(f"{prefix}{err}") from err


def load_control_config(path: Optional[Path] = None) -> ControlConfig:
    """Defaults, with the robot-side sections of the YAML file at ``path`` (if any) on top."""
    if path is None:
        return ControlConfig()
    return control_config_from_mapping(read_config_yaml(Path(path)), str(path))
