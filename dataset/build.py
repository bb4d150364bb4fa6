"""Build a dataset folder from sources: find them, read each (in parallel), keep the usable
ones, record every skip with its reason, write the tables atomically."""

from __future__ import annotations

import hashlib
import multiprocessing
import sys
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Tuple

from dataset import runconfig, tables
from dataset.bagread import TrialData, read_trial_bag
from dataset.errors import DatasetError, SkipSource
from dataset.profiles import get_profile
from nodes.bags.bagfile import typestore
from nodes.common.provenance import git_commit, versions

Progress = Callable[[int, int], None]
Warn = Callable[[str], None]
KINDS = {"bags": "*.bag", "legacy": "*.csv"}


@dataclass(frozen=True)
class BuildConfig:
    """What ``agv-dataset build`` / ``import-legacy`` was asked to do."""

    sources: Tuple[Path, ...]
    out: Path
    kind: str = "bags"  # bags | legacy
    profile: str = "agv"
    jobs: int = 1
    strict: bool = False
    force: bool = False
    command: Tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise DatasetError(f"unknown source kind {self.kind!r}")
        if self.jobs < 1:
            raise DatasetError(f"--jobs must be >= 1, got {self.jobs}")
        if not self.sources:
            raise DatasetError("no sources given")
        get_profile(self.profile)


def discover(sources: Sequence[Path], pattern: str) -> List[Path]:
    """Files named by ``sources``: files as given, folders searched recursively (sorted),
    except inside hidden folders (an unfinished run's staging, ``.agv-sim.partial``)."""
    found: Dict[Path, None] = {}
    for source in sources:
        path = Path(source)
        if path.is_dir():
            for hit in sorted(path.rglob(pattern)):
                if not any(part.startswith(".") for part in hit.relative_to(path).parts[:-1]):
                    found.setdefault(hit, None)
        elif path.exists():
            found.setdefault(path, None)
        else:
            raise DatasetError(f"{path}: no such file or folder")
    return list(found)


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


_STORE: Any = None


def read_source(task: Tuple[str, str, str]) -> Tuple[str, str, Optional[TrialData], str]:
    """(path, sha256, trial or None, skip reason) of one source; runs in a worker."""
    global _STORE
    path_text, kind, profile = task
    path = Path(path_text)
    try:
        digest = sha256(path)
    except OSError as err:
        return path_text, "", None, f"cannot read ({err.strerror})"
    try:
        if kind == "legacy":
            from dataset.legacy import read_ride

            data = read_ride(path)
        else:
            if _STORE is None:
                _STORE = typestore()
            data = read_trial_bag(path, get_profile(profile), _STORE)
    except SkipSource as err:
        return path_text, digest, None, str(err)
    named = replace(
        data.trial, trial=f"{path.parent.name}/{path.stem}", source=path_text, sha256=digest
    )
    return path_text, digest, replace(data, trial=named), ""


def read_all(
    paths: Sequence[Path], config: BuildConfig, progress: Optional[Progress]
) -> Iterator[Tuple[str, str, Optional[TrialData], str]]:
    tasks = [(str(p), config.kind, config.profile) for p in paths]
    if config.jobs == 1 or len(tasks) < 2:
        results: Any = map(read_source, tasks)
        pool = None
    else:
        pool = multiprocessing.get_context("fork").Pool(config.jobs)
        results = pool.imap(
            read_source, tasks, chunksize=max(1, min(32, len(tasks) // (8 * config.jobs)))
        )
    try:
        for done, item in enumerate(results, start=1):
            if progress is not None:
                progress(done, len(tasks))
            yield item
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()


def build(
    config: BuildConfig, progress: Optional[Progress] = None, warn: Warn = print
) -> Dict[str, Any]:
    """Read every source and write the dataset folder; returns its manifest."""
    tables.prepare_output(config.out, config.force)
    paths = discover(config.sources, KINDS[config.kind])
    if not paths:
        raise DatasetError("no sources found: " + ", ".join(str(s) for s in config.sources))
    kept: List[TrialData] = []
    used: List[Dict[str, Any]] = []
    skipped: List[Dict[str, str]] = []
    for path, digest, data, reason in read_all(paths, config, progress):
        if data is None:
            warn(f"skipped {path}: {reason}")
            skipped.append({"path": path, "sha256": digest, "reason": reason})
            if config.strict:
                raise DatasetError(f"{path}: {reason} (--strict)")
            continue
        kept.append(data)
        used.append(
            {
                "path": path,
                "sha256": digest,
                "trial": data.trial.trial,
                "config_hash": data.trial.config_hash,
            }
        )
        if config.kind == "legacy":
            used += _companions(Path(path))
    if not kept:
        raise DatasetError(f"nothing usable read: all {len(paths)} sources were skipped")
    configs = runconfig.pool(
        (t.trial.source, t.trial.config_hash, t.config, t.trial.controller) for t in kept
    )
    trials = tables.trials_frame([t.trial for t in kept])
    steps = tables.steps_frame(kept)
    manifest = _manifest(config, trials, used, skipped)
    manifest["configs"] = configs
    if config.kind == "legacy" or set(trials["driver"]) == {"legacy-robot"}:
        manifest["config_note"] = runconfig.LEGACY_NOTE
    tables.write_dataset(config.out, trials, steps, manifest)
    return manifest


def _companions(csv_path: Path) -> List[Dict[str, Any]]:
    """The LaserScan bag recorded beside a rides_500_2 log, listed with its hash."""
    bag = csv_path.with_suffix(".bag")
    if not bag.is_file():
        return []
    return [{"path": str(bag), "sha256": sha256(bag), "trial": f"companion of {csv_path.name}"}]


def _manifest(
    config: BuildConfig, trials: Any, used: List[Dict[str, Any]], skipped: List[Dict[str, str]]
) -> Dict[str, Any]:
    counts: Dict[str, Dict[str, int]] = {}
    for (wall, outcome), n in Counter(zip(trials["wall_type"], trials["outcome"])).items():
        counts.setdefault(str(wall), {})[str(outcome)] = int(n)
    return {
        "schema_version": tables.SCHEMA_VERSION,
        "kind": config.kind,
        "profile": config.profile if config.kind == "bags" else None,
        "trials": int(len(trials)),
        "counts": counts,
        "sources": used,
        "skipped": skipped,
        "command": list(config.command) or list(sys.argv),
        "git_commit": git_commit(),
        "versions": versions(("agv-docking", "numpy", "pandas", "pyarrow", "rosbags")),
    }
