"""A headless sweep: sample trials per wall type and run them through the engine in batches."""

from __future__ import annotations

import multiprocessing
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from nodes.bags.bagfile import PART_SUFFIX
from nodes.common.config import require
from nodes.common.names import WALL_TYPES
from nodes.sim.engine import Engine, TrialResults
from nodes.sim.settings import AgvConfig, resolve_noise
from nodes.sim.trials import TrialSet, sample_trials
from nodes.sim.world import check_wall_type
from nodes.simrun.recording import run_metadata

Progress = Callable[[int, int], None]


def walls_for(name: str) -> Tuple[str, ...]:
    """``both`` -> straight and L; otherwise the one wall type (validated)."""
    if name == "both":
        return WALL_TYPES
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
    record_batch: int = 250,
    metadata: Optional[Dict[str, Any]] = None,
    recording: Optional[RecordOptions] = None,
    max_retries: int = 0,
) -> Tuple[List[TrialResults], float]:
    """Run every TrialSet (``batch`` trials at once); returns results and wall seconds.

    With ``out_dir`` every trial is also written as a ROS 1 bag there (``record_batch``
    trials at once); an interruption removes the unfinished bags. Either way the trials run
    in ``recording.jobs`` processes (each trial's result is the same in any of them).
    """
    require(batch >= 1, "batch", f"must be >= 1, got {batch}")
    recording = recording or RecordOptions()
    config = resolve_noise(config, noise)
    engine = Engine(
        config.sim,
        config.controller(controller),
        config.wheel_loops(controller),
        sensor,
        max_retries,
    )
    total = sum(len(s) for s in sets)
    done = 0
    results: List[TrialResults] = []
    start = time.perf_counter()
    extra = dict(metadata or {}, **run_metadata(config, controller, sensor, "agv-sim"))
    extra["max_retries"] = max_retries
    for trial_set in sets:

        def report(finished: int, n: int, offset: int = done) -> None:
            if progress is not None:
                progress(offset + finished, total)

        if out_dir is None and recording.jobs == 1:
            results.append(engine.run(trial_set, progress=report, batch=batch))
        elif out_dir is None:
            size = min(batch, -(-len(trial_set) // recording.jobs))
            work = _HeadlessJob(engine, batch)
            results.append(run_chunks(work.chunk, trial_set, size, recording.jobs, report))
        else:
            Path(out_dir).mkdir(parents=True, exist_ok=True)
            job = _RecordJob(engine, Path(out_dir), extra, recording)
            results.append(job.run(trial_set, record_batch, report))
        done += len(trial_set)
    return results, time.perf_counter() - start


@dataclass(frozen=True)
class RecordOptions:
    """How a sweep writes its bags: every K-th control step, /scan or not, processes."""

    every: int = 1
    scan: bool = True
    jobs: int = 1

    def __post_init__(self) -> None:
        require(self.every >= 1, "record_every", f"must be >= 1, got {self.every}")
        require(self.jobs >= 1, "jobs", f"must be >= 1, got {self.jobs}")


@dataclass
class _RecordJob:
    """Records chunks of a TrialSet as bags, in this process or in a pool of ``jobs``."""

    engine: Engine
    out_dir: Path
    metadata: Dict[str, Any]
    options: RecordOptions

    def chunk(self, trials: TrialSet) -> TrialResults:
        from nodes.simrun.recording import BagRecorder

        opts = self.options
        recorder = BagRecorder(
            self.out_dir,
            trials,
            self.engine.sim_config,
            self.metadata,
            record_every=opts.every,
            scan=opts.scan,
        )
        try:
            result = self.engine.run(trials, recorder=recorder, record_sensors=True, scan=opts.scan)
            recorder.finish(result)
        except BaseException:
            recorder.abort()
            raise
        return result

    def run(self, trials: TrialSet, batch: int, progress: Progress) -> TrialResults:
        return run_chunks(self.chunk, trials, batch, self.options.jobs, progress, self._clean)

    def _clean(self) -> None:
        for leftover in self.out_dir.glob("*" + PART_SUFFIX):
            leftover.unlink(missing_ok=True)


@dataclass
class _HeadlessJob:
    """Runs chunks of a TrialSet without recording (in a pool's processes)."""

    engine: Engine
    batch: int

    def chunk(self, trials: TrialSet) -> TrialResults:
        return self.engine.run(trials, batch=self.batch)


def run_chunks(
    work: Callable[[TrialSet], TrialResults],
    trials: TrialSet,
    size: int,
    jobs: int,
    progress: Progress,
    on_error: Optional[Callable[[], None]] = None,
) -> TrialResults:
    """``work`` on consecutive chunks of ``size`` trials, in ``jobs`` processes (forked);
    progress after each chunk; on an error or an interruption the pool is ended and
    ``on_error`` cleans up."""
    chunks = [
        trials.subset(np.arange(first, min(first + size, len(trials))))
        for first in range(0, len(trials), size)
    ]
    parts: List[TrialResults] = []
    if jobs == 1 or len(chunks) <= 1:
        for chunk in chunks:
            parts.append(work(chunk))
            progress(sum(len(p.trials) for p in parts), len(trials))
        return concat_results(trials, parts)
    pool = multiprocessing.get_context("fork").Pool(jobs)
    try:
        for part in pool.imap(work, chunks):
            parts.append(part)
            progress(sum(len(p.trials) for p in parts), len(trials))
    except BaseException:
        pool.terminate()
        pool.join()
        if on_error is not None:
            on_error()
        raise
    pool.close()
    pool.join()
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
        retries=cat("retries") if all(p.retries is not None for p in parts) else None,
        fault_onset_s=cat("fault_onset_s"),
        detection_latency_s=cat("detection_latency_s"),
        travel_after_fault_mm=cat("travel_after_fault_mm"),
        overshoot_mm=cat("overshoot_mm"),
    )
