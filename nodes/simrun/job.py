"""One ``agv-sim run``: what it was asked (``SweepJob``, the CLI's flags as one object) and
running it (``run_job``); the CLI and the main job both call this."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional

from nodes.common.errors import DockingError
from nodes.common.outputs import process_alive
from nodes.sim.settings import AgvConfig
from nodes.sim.summary import summarise
from nodes.simrun.sweep import Progress, RecordOptions, run_sweep, sample_sweep, walls_for


@dataclass(frozen=True)
class SweepJob:
    """A headless sweep; with ``out`` every trial is also written as a bag there."""

    config: AgvConfig = field(default_factory=AgvConfig)
    wall: str = "both"
    trials: int = 200  # per wall type
    seed: int = 0
    controller: str = "default"
    sensor: str = "pololu"
    batch: int = 1000
    noise: bool = True
    out: Optional[Path] = None
    force: bool = False
    record_hz: Optional[float] = None  # None: every control step
    scan: bool = True
    jobs: int = 1
    trials_file: Optional[Path] = None  # starts from a table instead of sampled ones
    repeats: int = 1  # with trials_file: noise seeds per row
    max_retries: int = 0  # approaches after a failed one (controllers.<preset>.retry)

    def recording(self) -> RecordOptions:
        """--record-hz / --no-scan / --jobs as RecordOptions (the rate must divide the
        control rate)."""
        every = 1
        if self.record_hz is not None:
            rate = self.config.sim.control_rate_hz
            ratio = rate / self.record_hz if self.record_hz > 0 else 0.0
            every = int(round(ratio))
            if every < 1 or abs(ratio - every) > 1e-6:
                raise DockingError(
                    f"--record-hz {self.record_hz:g}: must divide the control rate "
                    f"{rate:g} Hz (e.g. {rate / 5:g})"
                )
        return RecordOptions(every=every, scan=self.scan, jobs=self.jobs)


LOCK_NAME = ".agv-sim.lock"
STAGING_NAME = ".agv-sim.partial"  # the run's bags until it is complete


def _old_run(out: Path) -> List[Path]:
    """What a previous run left in ``out``: its bags, unfinished bags and summary.json."""
    found = sorted(out.glob("*.bag")) + sorted(out.glob("*.bag.part"))
    return [*found, out / "summary.json"] if found or (out / "summary.json").exists() else []


def prepare_out(out: Optional[Path], force: bool) -> None:
    """``out`` may take a new run: a folder (made if missing) that holds no bags, or, with
    ``force``, one whose old run is replaced once the new one is complete."""
    if out is None:
        return
    if out.exists() and not out.is_dir():
        raise DockingError(f"--out {out}: exists and is not a folder")
    if out.is_dir() and any(p.suffix != ".json" for p in _old_run(out)) and not force:
        raise DockingError(f"--out {out}: already holds bags (use a new folder or --force)")
    out.mkdir(parents=True, exist_ok=True)


@contextlib.contextmanager
def staged_run(out: Path) -> Iterator[Path]:
    """The hidden folder ``out/.agv-sim.partial`` to write the run into (the lock is held; a
    staging folder left by a killed run is removed first). When the block ends normally
    the old run in ``out`` is removed and the new bags, then summary.json, are moved in; when
    it raises (Ctrl-C, a full disk) the staging folder goes and ``out`` is as it was."""
    staging = out / STAGING_NAME
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    try:
        yield staging
        for path in _old_run(out):
            path.unlink(missing_ok=True)
        summary = staging / "summary.json"
        for path in sorted(staging.iterdir()):
            if path != summary:
                path.rename(out / path.name)
        if summary.exists():
            summary.rename(out / summary.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextlib.contextmanager
def locked(out: Optional[Path]) -> Iterator[None]:
    """Hold ``out/.agv-sim.lock`` while writing: a second agv-sim into the same folder is
    refused (naming the process holding it); a lock left by a process that is gone is
    taken over."""
    if out is None:
        yield
        return
    out.mkdir(parents=True, exist_ok=True)
    lock = out / LOCK_NAME
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            break
        except FileExistsError:
            holder = _holder(lock)
            if holder is not None and process_alive(holder):
                raise DockingError(
                    f"--out {out}: another agv-sim (pid {holder}) is writing into it"
                ) from None
            lock.unlink(missing_ok=True)  # left behind by a process that is gone
    else:
        raise DockingError(f"--out {out}: cannot take its lock {lock}")
    try:
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        yield
    finally:
        lock.unlink(missing_ok=True)


def _holder(lock: Path) -> Optional[int]:
    try:
        return int(lock.read_text().strip() or "0") or None
    except (OSError, ValueError):
        return None


def run_job(job: SweepJob, progress: Optional[Progress] = None) -> Dict[str, Any]:
    """Run the sweep; its summary (also written to ``out/summary.json`` with ``out``)."""
    from_file = None
    if job.trials_file is not None:
        from nodes.simrun.trials_file import read_trials_file

        from_file = read_trials_file(
            job.trials_file, job.config, job.seed, job.repeats, job.controller
        )
        sets = from_file.sets
    else:
        sets = sample_sweep(job.config, walls_for(job.wall), job.trials, job.seed)
    recording = job.recording()
    if job.out is None:
        return _run_locked(job, sets, recording, progress, None, from_file)
    made = not job.out.exists()
    try:
        with locked(job.out):
            prepare_out(job.out, job.force)
            with staged_run(job.out) as staging:
                return _run_locked(job, sets, recording, progress, staging, from_file)
    except BaseException:
        if made and job.out.is_dir() and not any(job.out.iterdir()):
            job.out.rmdir()  # a failed run leaves no trace, not even the folder it made
        raise


def _run_locked(
    job: SweepJob,
    sets: Any,
    recording: RecordOptions,
    progress: Optional[Progress],
    staging: Optional[Path],
    from_file: Any = None,
) -> Dict[str, Any]:
    results, seconds = run_sweep(
        job.config,
        sets,
        job.controller,
        job.sensor,
        job.batch,
        noise=job.noise,
        progress=progress,
        out_dir=staging,
        metadata={"campaign_seed": job.seed},
        recording=recording,
        max_retries=job.max_retries,
    )
    summary = summarise(results, seconds)
    summary.update(controller=job.controller, sensor=job.sensor, seed=job.seed)
    summary["max_retries"] = job.max_retries
    if from_file is not None:
        from nodes.simrun.trials_file import per_trial

        summary.update(
            trials_file=str(job.trials_file),
            repeats=job.repeats,
            per_trial=per_trial(from_file, results),
        )
    if job.out is not None and staging is not None:
        summary["out"] = str(job.out)
        (staging / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
