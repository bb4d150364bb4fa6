"""The noise floor: how much of the docking distance no predictor can know.

Initial conditions are drawn like a sweep's trials; each is run ``repeats`` times with
different noise seeds through the headless engine. The floor is the mean absolute deviation
of the docking distance from each condition's own mean (docked runs only), per wall type.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Optional, Sequence

import numpy as np

from model.errors import ModelError
from nodes.common.config import config_hash
from nodes.sim.engine import Engine
from nodes.sim.settings import AgvConfig
from nodes.sim.trials import sample_trials


@dataclass(frozen=True)
class NoiseFloorConfig:
    """How the noise floor is estimated (the one declaration of its defaults)."""

    conditions: int = 200  # initial conditions, drawn like a sweep's trials
    repeats: int = 10  # noise seeds per condition
    seed: int = 1

    def __post_init__(self) -> None:
        if self.conditions < 2 or self.repeats < 2:
            raise ModelError(
                f"noise floor needs >= 2 conditions and repeats, got {self.conditions}, "
                f"{self.repeats}"
            )


def noise_floor(
    walls: Sequence[str],
    floor: NoiseFloorConfig,
    controller: str = "default",
    config: Optional[AgvConfig] = None,
) -> Dict[str, Any]:
    """The floor per wall type under ``config`` (the data's; default: the defaults)."""
    conditions, repeats, seed = floor.conditions, floor.repeats, floor.seed
    config = config or AgvConfig()
    engine = Engine(config.sim, config.controller(controller), config.wheel_loops(controller))
    out: Dict[str, Any] = {
        "conditions": conditions,
        "repeats": repeats,
        "seed": seed,
        "controller": controller,
        "config_hash": config_hash(config),
    }
    for wall in walls:
        start = time.perf_counter()
        base = sample_trials(
            conditions, seed, wall, config.trials, config.sim.robot, config.sim.world
        )
        runs = base.subset(np.repeat(np.arange(conditions), repeats))
        rng = np.random.default_rng([seed, 7, len(wall)])
        runs = dataclasses.replace(
            runs,
            seed=rng.integers(0, 2**63, len(runs), dtype=np.uint64),
            trial_id=np.arange(len(runs)),
        )
        result = engine.run(runs, batch=2000)
        distance = result.docking_distance_mm.reshape(conditions, repeats)
        docked = result.docked.reshape(conditions, repeats)
        deviations = []
        for row, ok in zip(distance, docked):
            if ok.sum() >= 2:
                deviations.append(np.abs(row[ok] - row[ok].mean()))
        floor_mm = float(np.concatenate(deviations).mean()) if deviations else float("nan")
        out[wall] = {
            "floor_mm": floor_mm,
            "docked_share": float(docked.mean()),
            "conditions_used": len(deviations),
            "seconds": time.perf_counter() - start,
        }
    return out


def noise_floors(
    walls: Sequence[str],
    floor: NoiseFloorConfig,
    controllers: Sequence[str] = ("default",),
    config: Optional[AgvConfig] = None,
) -> Dict[str, Any]:
    """The floor of one preset (its own JSON, as ``noise_floor``) or of several on the same
    conditions and noise seeds: ``{"presets": {name: floor}, ...}``."""
    if len(controllers) == 1:
        return noise_floor(walls, floor, controllers[0], config)
    config = config or AgvConfig()
    presets = {name: noise_floor(walls, floor, name, config) for name in controllers}
    return {
        "conditions": floor.conditions,
        "repeats": floor.repeats,
        "seed": floor.seed,
        "config_hash": config_hash(config),
        "presets": presets,
    }


def floor_for(floors: Dict[str, Any], controller: str, where: str) -> Dict[str, Any]:
    """The floor of ``controller`` from a noise-floor JSON of one preset or of several."""
    if "presets" in floors:
        if controller not in floors["presets"]:
            known = ", ".join(sorted(floors["presets"]))
            raise ModelError(f"{where}: no noise floor of preset {controller!r} (has {known})")
        return dict(floors["presets"][controller])
    made_for = floors.get("controller", controller)
    if made_for != controller:
        raise ModelError(
            f"{where}: computed for preset {made_for!r}, but the trials ran with {controller!r}"
        )
    return floors


def side_by_side(floors: Dict[str, Any], walls: Sequence[str]) -> str:
    """The floors as a table, one column per preset (and their ratio for two)."""
    presets = floors.get("presets") or {floors.get("controller", "default"): floors}
    names = list(presets)
    head = f"{'wall':<10}" + "".join(f"{n + ' [mm]':>16}" for n in names)
    if len(names) == 2:
        head += f"{names[0] + ' / ' + names[1]:>22}"
    lines = [head]
    for wall in walls:
        values = [presets[n][wall]["floor_mm"] for n in names]
        line = f"{wall:<10}" + "".join(f"{v:>16.2f}" for v in values)
        if len(names) == 2:
            ratio = values[0] / values[1] if values[1] > 0 else float("nan")
            line += f"{ratio:>22.2f}"
        lines.append(line)
    return "\n".join(lines)


def write_noise_floor(
    out: Path,
    walls: Sequence[str],
    floor: NoiseFloorConfig,
    controllers: Sequence[str] = ("default",),
    config: Optional[AgvConfig] = None,
) -> Dict[str, Any]:
    """The noise floor of one preset or several, also written as JSON to ``out``
    (atomically)."""
    from nodes.common.outputs import write_text

    result = noise_floors(walls, floor, controllers, config)
    write_text(out, json.dumps(result, indent=2) + "\n")
    return result
