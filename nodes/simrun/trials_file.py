"""``agv-sim run --trials-file FILE``: trials whose starts come from a table (a dataset's
trials.parquet as it is, or a CSV with the same column names), each row run ``repeats``
times with its own noise seeds, and the per-row summary of their results."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Sequence

import numpy as np

from nodes.common.errors import DockingError
from nodes.common.names import WALL_TYPES
from nodes.sim.engine import TrialResults
from nodes.sim.settings import AgvConfig
from nodes.sim.trials import TrialSet, trial_seeds

# the columns a row needs (trials-table names; README "Dataset"), front_setpoint on L rows
NEEDED = ("wall_type", "distance_from_wall", "rotation_angle", "base_speed", "distance_setpoint")


@dataclass
class FileTrials:
    """The trial sets of a trials file and, per set, the row name of each trial."""

    sets: List[TrialSet]
    rows: List[List[str]]  # rows[k][i]: the row's ``trial`` of trial i of sets[k]
    order: List[str]  # every row's name, in the file's order


def _table(path: Path) -> Any:
    import pandas as pd

    if not path.is_file():
        raise DockingError(f"--trials-file {path}: no such file")
    try:
        if path.suffix == ".parquet":
            return pd.read_parquet(path)
        return pd.read_csv(path)
    except Exception as err:  # pandas/pyarrow raise many types for a file it cannot parse
        raise DockingError(
            f"--trials-file {path}: not a readable CSV or Parquet table ({err})"
        ) from err


def _number(frame: Any, column: str, row: int, where: str) -> float:
    value = frame[column].iloc[row]
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise DockingError(f"{where}: column {column}: not a number ({value!r})") from None
    return number


def _end_wall_ahead(frame: Any, row: int, where: str) -> float:
    """An L row's side wall ahead of the start: ``end_wall_ahead`` (a simulated trial's
    truth), else ``initial_front_distance`` (what the robot measured)."""
    for column in ("end_wall_ahead", "initial_front_distance"):
        if column in frame.columns:
            value = _number(frame, column, row, where)
            if math.isfinite(value) and value > 0:
                return value
    raise DockingError(
        f"{where}: an L row needs end_wall_ahead or initial_front_distance (where the end wall is)"
    )


def read_trials_file(
    path: Path, config: AgvConfig, seed: int, repeats: int, controller: str = "default"
) -> FileTrials:
    """The rows of ``path`` as trial sets (one per wall type, in the file's order), each row
    ``repeats`` times; every value is checked against the robot's and ``controller``'s
    limits, naming its row."""
    frame = _table(Path(path))
    missing = [c for c in NEEDED if c not in frame.columns]
    if missing:
        raise DockingError(f"--trials-file {path}: missing columns {', '.join(missing)}")
    if len(frame) == 0:
        raise DockingError(f"--trials-file {path}: no rows")
    if "trial" in frame.columns:
        names = [str(v) for v in frame["trial"]]
    else:
        names = [str(i) for i in range(len(frame))]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})[:3]
        raise DockingError(f"--trials-file {path}: trial names repeat ({', '.join(twice)})")
    robot, safety = config.sim.robot, config.controller(controller).safety
    clear = robot.footprint_half_width_mm + config.trials.min_clearance_mm
    by_wall: Dict[str, Dict[str, List[Any]]] = {}
    for row in range(len(frame)):
        where = f"--trials-file {path}: row {row} ({names[row]})"
        wall = str(frame["wall_type"].iloc[row])
        if wall not in WALL_TYPES:
            raise DockingError(f"{where}: wall_type {wall!r} (known: {', '.join(WALL_TYPES)})")
        values = {c: _number(frame, c, row, where) for c in NEEDED[1:]}
        if not all(math.isfinite(v) for v in values.values()):
            raise DockingError(f"{where}: a start needs finite values ({values})")
        if values["distance_from_wall"] < clear:
            raise DockingError(
                f"{where}: distance_from_wall {values['distance_from_wall']:g} mm is within the "
                f"robot's half-width + clearance ({clear:g} mm) of the wall"
            )
        problem = safety.goal_problem(values["distance_setpoint"], values["base_speed"])
        if problem is not None:
            raise DockingError(f"{where}: {problem}")
        front, start_x = math.nan, 0.0
        if wall == "L":
            front = 250.0
            if "front_setpoint" in frame.columns:
                front = _number(frame, "front_setpoint", row, where)
            start_x = config.sim.world.end_wall_x_mm - _end_wall_ahead(frame, row, where)
        group = by_wall.setdefault(wall, {k: [] for k in ("row", "start", "front", "x")})
        for _ in range(repeats):
            group["row"].append(names[row])
            group["start"].append(values)
            group["front"].append(front)
            group["x"].append(start_x)
    sets, rows = [], []
    for wall, group in by_wall.items():
        n = len(group["row"])
        ids = np.arange(n)
        starts = group["start"]
        sets.append(
            TrialSet(
                wall,
                ids,
                trial_seeds(seed, wall, ids),
                np.array([s["distance_from_wall"] for s in starts]),
                np.array([s["rotation_angle"] for s in starts]),
                np.array([s["base_speed"] for s in starts]),
                np.array([s["distance_setpoint"] for s in starts]),
                np.array(group["front"], dtype=float),
                np.array(group["x"], dtype=float),
            )
        )
        rows.append(group["row"])
    return FileTrials(sets, rows, names)


def _quantiles(values: Sequence[float]) -> Dict[str, Any]:
    if not len(values):
        return {"p05": None, "p50": None, "p95": None}
    arr = np.asarray(values, dtype=float)
    return {f"p{q:02d}": float(np.percentile(arr, q)) for q in (5, 50, 95)}


def per_trial(trials: FileTrials, results: List[TrialResults]) -> List[Dict[str, Any]]:
    """Per row of the file (in its order): its trial name, the outcomes of its repeats and
    the p05/p50/p95 of docking distance and time over its docked repeats."""
    gathered: Dict[str, Dict[str, Any]] = {
        name: {"outcomes": {}, "distance": [], "time": []} for name in trials.order
    }
    for names, res in zip(trials.rows, results):
        for i, name in enumerate(names):
            entry = gathered[name]
            outcome = res.outcome[i]
            entry["outcomes"][outcome] = entry["outcomes"].get(outcome, 0) + 1
            if outcome == "docked":
                entry["distance"].append(res.docking_distance_mm[i])
                entry["time"].append(res.docking_time_s[i])
    return [
        {
            "trial": name,
            "outcomes": entry["outcomes"],
            "docking_distance_mm": _quantiles(entry["distance"]),
            "docking_time_s": _quantiles(entry["time"]),
        }
        for name, entry in gathered.items()
    ]
