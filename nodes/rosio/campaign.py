"""A ROS docking campaign, without ROS: which trials, which remain, and the summary (pure).

Trials are sampled exactly as ``agv-sim run`` samples them (same seed, same trials), named like
its bags, and a campaign resumes by skipping every trial whose bag is already complete.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

from nodes.control.pid import FloatArray
from nodes.sim.engine import TrialResults
from nodes.sim.settings import AgvConfig
from nodes.sim.simulator import true_distance_mm, true_front_mm
from nodes.sim.trials import TrialSet
from nodes.simrun.recording import bag_name
from nodes.simrun.sweep import sample_sweep, walls_for


def plan(config: AgvConfig, wall: str, trials: int, seed: int) -> List[TrialSet]:
    return sample_sweep(config, walls_for(wall), trials, seed)


def remaining(trial_set: TrialSet, out_dir: Path) -> List[int]:
    """Indices of the trials whose bag is not yet complete in ``out_dir``."""
    return [
        i
        for i, tid in enumerate(trial_set.trial_id)
        if not (out_dir / bag_name(trial_set.wall, int(tid))).exists()
    ]


def result_dict(
    config: AgvConfig,
    trial_set: TrialSet,
    i: int,
    outcome: str,
    time_s: float,
    path_mm: float,
    pose: Tuple[float, float, float],
    collided: bool,
) -> Dict[str, Any]:
    """The /trial/result object (the schema of ``recording.trial_result``) of an observed
    trial; final errors from the ground-truth pose at rest."""
    p = np.array([pose], dtype=float)
    front = float(true_front_mm(p, config.sim)[0] - trial_set.front_setpoint_mm[i])
    return {
        "outcome": outcome,
        "docking_time_s": float(time_s),
        "docking_distance_mm": float(path_mm),
        "distance_error_mm": float(true_distance_mm(p)[0] - trial_set.distance_setpoint_mm[i]),
        "angle_error_rad": float(pose[2]),
        "front_error_mm": front if trial_set.wall == "L" else None,
        "collided": bool(collided),
    }


def results_from_dicts(trial_set: TrialSet, dicts: Sequence[Dict[str, Any]]) -> TrialResults:
    """Engine-style results of a whole trial set from its /trial/result objects (in order)."""

    def column(key: str) -> FloatArray:
        return np.array([np.nan if d[key] is None else d[key] for d in dicts], dtype=float)

    return TrialResults(
        trials=trial_set,
        outcome=[d["outcome"] for d in dicts],
        docking_time_s=column("docking_time_s"),
        docking_distance_mm=column("docking_distance_mm"),
        distance_error_mm=column("distance_error_mm"),
        angle_error_rad=column("angle_error_rad"),
        front_error_mm=column("front_error_mm"),
        collided=np.array([d["collided"] for d in dicts], dtype=bool),
    )
