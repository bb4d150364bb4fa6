"""A ROS docking campaign, without ROS: which trials, which remain, and the summary (pure).

Trials are sampled exactly as ``agv-sim run`` samples them (same seed, same trials), named like
its bags, and a campaign resumes by skipping every trial whose bag is already complete.
"""

from __future__ import annotations

from pathlib import Path
from typing import List, Tuple

import numpy as np

from nodes.common.records import TrialResult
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


def observed_result(
    config: AgvConfig,
    trial_set: TrialSet,
    i: int,
    outcome: str,
    time_s: float,
    path_mm: float,
    pose: Tuple[float, float, float],
    collided: bool,
) -> TrialResult:
    """The result record of an observed trial; final errors from the ground-truth pose at
    rest."""
    p = np.array([pose], dtype=float)
    front = float(true_front_mm(p, config.sim)[0] - trial_set.front_setpoint_mm[i])
    return TrialResult.of(
        outcome,
        collided,
        docking_time_s=time_s,
        docking_distance_mm=path_mm,
        distance_error_mm=float(true_distance_mm(p)[0] - trial_set.distance_setpoint_mm[i]),
        angle_error_rad=pose[2],
        front_error_mm=front if trial_set.wall == "L" else None,
    )
