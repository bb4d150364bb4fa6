"""A headless sweep: sample trials per wall type and run them through the engine in batches."""

from __future__ import annotations

import time
from typing import Callable, List, Optional, Sequence, Tuple

from nodes.config import require
from nodes.settings import AgvConfig
from nodes.sim.engine import Engine, TrialResults
from nodes.sim.trials import TrialSet, sample_trials
from nodes.sim.world import check_wall_type

Progress = Callable[[int, int], None]


def walls_for(name: str) -> Tuple[str, ...]:
    """``both`` -> straight and L; otherwise the one wall type (validated)."""
    if name == "both":
        return ("straight", "L")
    return (check_wall_type(name),)


def sample_sweep(config: AgvConfig, walls: Sequence[str], trials: int, seed: int) -> List[TrialSet]:
    """``trials`` trials of each wall type, drawn from ``seed``."""
    require(trials >= 0, "trials", f"must be >= 0, got {trials}")
    sim = config.sim
    return [sample_trials(trials, seed, w, config.trials, sim.robot, sim.world) for w in walls]


def run_sweep(
    config: AgvConfig,
    sets: Sequence[TrialSet],
    controller: str = "default",
    sensor: str = "pololu",
    batch: int = 1000,
    noise: bool = True,
    progress: Optional[Progress] = None,
) -> Tuple[List[TrialResults], float]:
    """Run every TrialSet in batches of ``batch``; returns results and wall seconds."""
    require(batch >= 1, "batch", f"must be >= 1, got {batch}")
    sim_config = config.sim if noise else config.sim.without_noise()
    engine = Engine(
        sim_config, config.controller(controller), config.wheel_loops(controller), sensor
    )
    total = sum(len(s) for s in sets)
    done = 0
    results: List[TrialResults] = []
    start = time.perf_counter()
    for trial_set in sets:

        def report(finished: int, n: int, offset: int = done) -> None:
            if progress is not None:
                progress(offset + finished, total)

        results.append(engine.run(trial_set, progress=report, batch=batch))
        done += len(trial_set)
    return results, time.perf_counter() - start
