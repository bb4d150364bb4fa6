"""A headless sweep: sample trials per wall type and run them through the engine in batches."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from nodes.config import config_hash, require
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
    out_dir: Optional[Path] = None,
    record_batch: int = 100,
    metadata: Optional[Dict[str, Any]] = None,
) -> Tuple[List[TrialResults], float]:
    """Run every TrialSet (``batch`` trials at once); returns results and wall seconds.

    With ``out_dir`` every trial is also written as a ROS 1 bag there (``record_batch``
    trials at once); an interruption removes the unfinished bags of the current batch.
    """
    require(batch >= 1, "batch", f"must be >= 1, got {batch}")
    sim_config = config.sim if noise else config.sim.without_noise()
    engine = Engine(
        sim_config, config.controller(controller), config.wheel_loops(controller), sensor
    )
    total = sum(len(s) for s in sets)
    done = 0
    results: List[TrialResults] = []
    start = time.perf_counter()
    extra = dict(
        metadata or {},
        controller=controller,
        sensor=sensor,
        driver="agv-sim",
        config_hash=config_hash(config),
        noise=noise,
    )
    for trial_set in sets:

        def report(finished: int, n: int, offset: int = done) -> None:
            if progress is not None:
                progress(offset + finished, total)

        if out_dir is None:
            results.append(engine.run(trial_set, progress=report, batch=batch))
        else:
            results.append(_record(engine, trial_set, Path(out_dir), record_batch, extra, report))
        done += len(trial_set)
    return results, time.perf_counter() - start


def _record(
    engine: Engine,
    trials: TrialSet,
    out_dir: Path,
    batch: int,
    metadata: Dict[str, Any],
    progress: Callable[[int, int], None],
) -> TrialResults:
    from nodes.sim.recording import BagRecorder

    parts = []
    for first in range(0, len(trials), batch):
        chunk = trials.subset(np.arange(first, min(first + batch, len(trials))))
        recorder = BagRecorder(out_dir, chunk, engine.sim_config, metadata)
        try:
            result = engine.run(chunk, recorder=recorder, record_sensors=True)
            recorder.finish(result)
        except BaseException:
            recorder.abort()
            raise
        parts.append(result)
        progress(first + len(chunk), len(trials))
    return concat_results(trials, parts)


def concat_results(trials: TrialSet, parts: List[TrialResults]) -> TrialResults:
    """Results of consecutive chunks of ``trials``, in order."""
    if len(parts) == 1:
        return parts[0]

    def cat(name: str) -> np.ndarray:
        return np.concatenate([getattr(p, name) for p in parts]) if parts else np.zeros(0)

    return TrialResults(
        trials=trials,
        outcome=[o for p in parts for o in p.outcome],
        docking_time_s=cat("docking_time_s"),
        docking_distance_mm=cat("docking_distance_mm"),
        distance_error_mm=cat("distance_error_mm"),
        angle_error_rad=cat("angle_error_rad"),
        front_error_mm=cat("front_error_mm"),
        collided=cat("collided").astype(bool),
    )
