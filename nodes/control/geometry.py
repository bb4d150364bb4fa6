"""The seed's wall geometry: robot angle and axle-centre distance from two side readings.

``get_angle(e) = asin(e / sqrt(D^2 + e^2))`` with ``e = rear - front`` and
``get_distance_from_wall(front, rear) = front cos a + X0 cos a - Y0 sin a``.

Both are exact for an infinite straight wall and noise-free readings with this layout
(``SideSensorLayout``): yaw ``a`` positive when the heading turns toward the wall; the front
side sensor ``X0`` toward the wall from the axle centre and ``Y0`` behind it; the rear side
sensor ``D`` behind the front one; both beams perpendicular to the heading. The distance is
that of the axle centre, the point the robot turns about.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np

from nodes.common.config import check_fields, positive
from nodes.control.pid import ArrayLike, FloatArray


@dataclass(frozen=True)
class SideSensorLayout:
    """Where the two side sensors sit, relative to the axle centre [mm]."""

    spacing_mm: float = positive(
        195.0
    )  # D: front side sensor to rear side sensor, along the heading
    lateral_mm: float = positive(150.0)  # X0: axle centre to the sensors, toward the wall
    behind_mm: float = 87.0  # Y0: axle centre to the front side sensor, backwards

    def __post_init__(self) -> None:
        check_fields(self)


DEFAULT_LAYOUT = SideSensorLayout()


def get_angle(error_mm: ArrayLike, spacing_mm: float = DEFAULT_LAYOUT.spacing_mm) -> FloatArray:
    """Robot angle to the wall [rad] from ``error = rear - front`` [mm]."""
    error = np.asarray(error_mm, dtype=float)
    result: FloatArray = np.arcsin(error / np.sqrt(spacing_mm**2 + error**2))
    return result


def get_distance_from_wall(
    front_mm: ArrayLike, rear_mm: ArrayLike, layout: SideSensorLayout = DEFAULT_LAYOUT
) -> FloatArray:
    """Axle-centre distance from the wall [mm] from the front and rear side readings [mm]."""
    front = np.asarray(front_mm, dtype=float)
    angle = get_angle(np.asarray(rear_mm, dtype=float) - front, layout.spacing_mm)
    return distance_at_angle(front, angle, layout)


def distance_at_angle(
    front_mm: FloatArray, angle_rad: FloatArray, layout: SideSensorLayout = DEFAULT_LAYOUT
) -> FloatArray:
    """``get_distance_from_wall`` for an angle already computed with ``get_angle``."""
    cos = np.cos(angle_rad)
    result: FloatArray = (
        front_mm * cos + layout.lateral_mm * cos - layout.behind_mm * np.sin(angle_rad)
    )
    return result


def sensor_ranges(
    distance_mm: ArrayLike, angle_rad: ArrayLike, layout: SideSensorLayout = DEFAULT_LAYOUT
) -> Tuple[FloatArray, FloatArray]:
    """The front and rear side readings [mm] at an axle distance and angle: the inverse of
    ``get_angle`` / ``distance_at_angle`` (each sensor's beam to the wall)."""
    distance = np.asarray(distance_mm, dtype=float)
    angle = np.asarray(angle_rad, dtype=float)
    cos, sin = np.cos(angle), np.sin(angle)
    front: FloatArray = (distance + layout.behind_mm * sin) / cos - layout.lateral_mm
    rear: FloatArray = front + layout.spacing_mm * np.tan(angle)
    return front, rear


def side_pose(side_mm: FloatArray, layout: SideSensorLayout) -> Tuple[FloatArray, FloatArray]:
    """(axle distance [mm], angle [rad]) from (N, 2) side readings; NaN where invalid."""
    front, rear = side_mm[:, 0], side_mm[:, 1]
    angle = get_angle(rear - front, layout.spacing_mm)
    return distance_at_angle(front, angle, layout), angle
