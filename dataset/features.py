"""Trial features from the raw signals of one trial (pure numpy)."""

from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from nodes.control.geometry import get_angle, get_distance_from_wall


def first_valid(front_mm: np.ndarray, rear_mm: np.ndarray) -> Optional[int]:
    """Index of the first sample where both side readings are valid (finite, > 0), or None."""
    ok = np.isfinite(front_mm) & np.isfinite(rear_mm) & (front_mm > 0) & (rear_mm > 0)
    hits = np.flatnonzero(ok)
    return int(hits[0]) if len(hits) else None


def initial_pose(front_mm: float, rear_mm: float) -> Tuple[float, float]:
    """(distance_from_wall [mm], rotation_angle [rad]) by the seed's formulas."""
    angle = float(get_angle(rear_mm - front_mm))
    return float(get_distance_from_wall(front_mm, rear_mm)), angle


def path_length_mm(x_mm: np.ndarray, y_mm: np.ndarray) -> float:
    """Length of the polyline through the ground-truth positions."""
    if len(x_mm) < 2:
        return 0.0
    return float(np.hypot(np.diff(x_mm), np.diff(y_mm)).sum())


def wheel_path_mm(left_rad: np.ndarray, right_rad: np.ndarray, radius_mm: float) -> float:
    """Axle-centre path from integrated wheel angles: radius * sum |mean wheel rotation|."""
    if len(left_rad) < 2:
        return 0.0
    centre = 0.5 * (np.diff(left_rad) + np.diff(right_rad))
    return float(radius_mm * np.abs(centre).sum())


def asof(
    stamps: np.ndarray, values: np.ndarray, at: np.ndarray, fill: float = np.nan
) -> np.ndarray:
    """The latest value at or before each time in ``at`` (``fill`` before the first)."""
    if len(stamps) == 0:
        return np.full(len(at), fill)
    idx = np.searchsorted(stamps, at, side="right") - 1
    out = np.asarray(values, dtype=float)[np.clip(idx, 0, None)]
    return np.where(idx >= 0, out, fill)
