"""The whole configuration in one place: simulator, wheel loops, controllers, trial sampling.

``config/agv.yaml`` holds every number with its default; ``load_config`` reads a YAML file of
overrides (any subset of that file) onto the defaults, and names the field at fault on error.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Mapping, Optional

from nodes.config import from_mapping, merge, read_yaml, require, to_mapping
from nodes.control.docking import PRESETS, DockingConfig
from nodes.control.wheels import WheelControlConfig, legacy_wheels
from nodes.sim.simulator import SimConfig
from nodes.sim.trials import TrialSamplingConfig


def _legacy() -> DockingConfig:
    return PRESETS["legacy"]()


@dataclass(frozen=True)
class AgvConfig:
    """Everything a docking run needs."""

    sim: SimConfig = field(default_factory=SimConfig)
    wheels: WheelControlConfig = field(default_factory=WheelControlConfig)
    legacy_wheels: WheelControlConfig = field(default_factory=legacy_wheels)
    trials: TrialSamplingConfig = field(default_factory=TrialSamplingConfig)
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


def config_from_mapping(data: Mapping[str, Any], where: str = "") -> AgvConfig:
    """Overrides (a subset of config/agv.yaml) onto the defaults."""
    prefix = f"{where}: " if where else ""
    data = dict(data)
    controllers = data.pop("controllers", None) or {}
    base = to_mapping(AgvConfig())
    for key in data:
        require(
            key in base,
            f"{prefix}{key}",
            f"unknown section (known: {', '.join(sorted(base))}, controllers)",
        )
    require(isinstance(controllers, dict), f"{prefix}controllers", "must be a mapping")
    for name in controllers:
        require(
            name in PRESETS,
            f"{prefix}controllers.{name}",
            f"unknown controller (known: {', '.join(PRESETS)})",
        )
        base[f"{name}_controller"] = merge(base[f"{name}_controller"], controllers[name] or {})
    merged = merge(base, data)
    try:
        return from_mapping(AgvConfig, merged)
    except ValueError as err:
        raise type(err)(f"{prefix}{err}") from err


def load_config(path: Optional[Path] = None) -> AgvConfig:
    """Defaults, with the YAML file at ``path`` (if any) applied on top."""
    if path is None:
        return AgvConfig()
    return config_from_mapping(read_yaml(Path(path)), str(path))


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
