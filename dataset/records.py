"""The trials-table row: one definition, written by every reader (bags, ride logs) and
turned into the table's columns in this order (README "Dataset" defines each)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Dict, Tuple


@dataclass(frozen=True, kw_only=True)
class TrialRow:
    """One trial (units: mm, rad, rad/s, s). ``trial``, ``source`` and ``sha256`` name the
    file it was read from; the builder fills them in."""

    trial: str = ""
    trial_id: int
    source: str = ""
    sha256: str = ""
    driver: str
    wall_type: str
    sensor: str
    controller: str
    config_hash: str
    noise_seed: str
    base_speed: float
    distance_from_wall: float
    rotation_angle: float
    distance_setpoint: float
    front_setpoint: float  # NaN on a straight wall
    # the forward sensors' first valid reading at the start (mean of the two that agree);
    # NaN: none (a straight wall ahead of nothing, or a log without forward sensors)
    initial_front_distance: float = float("nan")
    end_wall_ahead: float = float("nan")  # simulated L corner: side wall ahead of the start
    outcome: str
    docking_time: float
    docking_distance: float
    distance_source: str  # ground_truth | wheel_odometry | measured (typed in by an operator)
    distance_error_mm: float
    angle_error_rad: float
    front_error_mm: float
    steps: int

    def as_dict(self) -> Dict[str, Any]:
        return dataclasses.asdict(self)


TRIAL_COLUMNS: Tuple[str, ...] = tuple(f.name for f in dataclasses.fields(TrialRow))
