"""Differential-drive kinematics, written once for every part (pure, batched).

Wheel speeds come as (N, 2) arrays, column 0 left and column 1 right [rad/s]; the wall is on
the robot's left, so a faster right wheel turns the heading toward it (positive yaw rate).
"""

from __future__ import annotations

from typing import Tuple

import numpy as np

from nodes.control.pid import BoolArray, FloatArray


def body_twist(
    wheel_rad_s: FloatArray, wheel_radius_mm: float, track_width_mm: float
) -> Tuple[FloatArray, FloatArray]:
    """(forward speed of the axle centre [mm/s], yaw rate [rad/s]) from wheel speeds."""
    left, right = wheel_rad_s[..., 0], wheel_rad_s[..., 1]
    speed: FloatArray = wheel_radius_mm * 0.5 * (left + right)
    yaw_rate: FloatArray = wheel_radius_mm * (right - left) / track_width_mm
    return speed, yaw_rate


def wheel_difference(
    yaw_rate_rad_s: FloatArray, wheel_radius_mm: float, track_width_mm: float
) -> FloatArray:
    """Right minus left wheel speed [rad/s] that turns at ``yaw_rate_rad_s`` (the inverse)."""
    result: FloatArray = yaw_rate_rad_s * track_width_mm / wheel_radius_mm
    return result


def wheel_speeds(
    speed_mm_s: FloatArray,
    yaw_rate_rad_s: FloatArray,
    wheel_radius_mm: float,
    track_width_mm: float,
) -> FloatArray:
    """(…, 2) wheel speeds (left, right) [rad/s] of a body twist (the inverse of body_twist)."""
    half = 0.5 * wheel_difference(yaw_rate_rad_s, wheel_radius_mm, track_width_mm)
    mean = np.asarray(speed_mm_s) / wheel_radius_mm
    result: FloatArray = np.stack([mean - half, mean + half], axis=-1)
    return result


# Both wheels slower than this [rad/s]: the robot is at rest (≈ 2.4 mm/s at the rim of the
# legacy robot's 47.3 mm wheels; a trial's path ends there).
REST_SPEED_RAD_S = 0.05


def at_rest(wheel_rad_s: FloatArray) -> BoolArray:
    """Per robot: both wheels turn slower than REST_SPEED_RAD_S."""
    result: BoolArray = np.abs(wheel_rad_s).max(axis=-1) < REST_SPEED_RAD_S
    return result
