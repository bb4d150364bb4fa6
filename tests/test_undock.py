"""The undocking law on an ideal robot: perfect side readings from the pose, wheels that
follow their setpoints with a first-order lag, the unicycle kinematics of DESIGN.md."""

from __future__ import annotations

import numpy as np

from nodes.control.docking import DockingConfig
from nodes.control.undock import UndockConfig, Undocking, UndockPhase

DT = 0.02
RADIUS, TRACK = 47.3, 300.0


def readings(distance: np.ndarray, angle: np.ndarray, config: DockingConfig) -> np.ndarray:
    """Side readings [front, rear] of robots at ``distance`` and ``angle`` (the inverse of
    the seed's get_angle / get_distance_from_wall)."""
    lay = config.layout
    front = (distance + lay.behind_mm * np.sin(angle)) / np.cos(angle) - lay.lateral_mm
    return np.stack([front, front + lay.spacing_mm * np.tan(angle)], axis=1)


def undock(
    distance_mm: float,
    angle_rad: float,
    steps: int = 1500,
    lose_after: int = -1,
    loose_angle_rad: float = 0.0,
):
    config = DockingConfig()
    und = Undocking(
        config.undock,
        config.align_pid,
        config.layout,
        1,
        config.failure.wall_lost_time_s,
        config.steering.min_wheel_speed_rad_s,
        loose_angle_rad,
    )
    d, a = np.array([distance_mm]), np.array([angle_rad])
    und.start(und.target_for(d), np.ones(1, dtype=bool), np.array([loose_angle_rad > 0]))
    wheels = np.zeros((1, 2))
    corner = []  # the front wall-side corner's distance from the wall
    for k in range(steps):
        side = readings(d, a, config)
        if 0 <= lose_after <= k:
            side[:] = np.nan
        setpoints = und.step(side, DT)
        wheels += (setpoints - wheels) * DT / 0.1
        speed = RADIUS * wheels.mean(axis=1)
        d = d - speed * np.sin(a) * DT
        a = a + RADIUS * (wheels[:, 1] - wheels[:, 0]) / TRACK * DT
        u = config.undock
        corner.append(
            float(d[0] - u.body_half_width_mm * np.cos(a[0]) - u.body_front_mm * np.sin(a[0]))
        )
        if not und.active[0]:
            break
    return und, d[0], a[0], min(corner), k * DT


def test_it_backs_away_to_the_staging_distance_and_parallel() -> None:
    und, d, a, corner, t = undock(500.0, 0.004)
    assert und.phase[0] == UndockPhase.UNDOCKED
    assert abs(d - 800.0) <= UndockConfig().staging_tolerance_mm
    assert abs(a) <= UndockConfig().staging_angle_tolerance_rad
    # turning toward the wall swings the front corner at most 120 mm x sin(0.3) toward it
    assert corner >= 500.0 - 150.0 - 120.0 * np.sin(0.3) and t < 20.0


def test_close_to_the_wall_the_turn_keeps_the_corner_off_it() -> None:
    und, d, _, corner, _ = undock(185.0, 0.0)
    assert und.phase[0] == UndockPhase.UNDOCKED and abs(d - 485.0) <= 10.0
    assert corner >= UndockConfig().turn_clearance_mm - 5.0, corner


def test_lost_readings_end_it_with_the_wheels_at_zero() -> None:
    und, *_ = undock(500.0, 0.0, lose_after=30)
    assert und.phase[0] == UndockPhase.WALL_LOST
    assert (und.step(np.full((1, 2), np.nan), DT) == 0.0).all()


def test_the_wheels_turn_backwards_and_at_least_at_the_minimum_speed() -> None:
    config = DockingConfig()
    und = Undocking(config.undock, config.align_pid, config.layout, 3, 0.5, 2.5)
    und.start(np.full(3, 800.0), np.ones(3, dtype=bool))
    side = readings(np.array([500.0, 790.0, 900.0]), np.array([0.0, 0.2, -0.2]), config)
    speeds = und.step(side, DT)
    assert (speeds <= -2.5 + 1e-9).all(), speeds


def test_a_loose_backoff_is_done_at_or_beyond_the_target_within_its_angle_band() -> None:
    """A docking retry's back-off: done once it is at or beyond the staging distance with
    the angle within its band, which comes sooner than the undock's pose; the strict one
    still settles on the target and parallel."""
    strict, d_strict, a_strict, _, t_strict = undock(500.0, 0.0)
    loose, d, a, _, t = undock(500.0, 0.0, loose_angle_rad=0.15)
    assert strict.phase[0] == loose.phase[0] == UndockPhase.UNDOCKED
    assert abs(a_strict) <= UndockConfig().staging_angle_tolerance_rad
    assert d >= 800.0 - UndockConfig().staging_tolerance_mm and abs(a) <= 0.15
    assert t < t_strict, (t, t_strict)
    # beyond the target at the start: done there, not driven back toward the wall
    far, d_far, *_ = undock(500.0, 0.0, loose_angle_rad=0.15, steps=1)
    far.start(np.array([400.0]), np.ones(1, dtype=bool), np.ones(1, dtype=bool))
    config = DockingConfig()
    for _ in range(40):
        far.step(readings(np.array([500.0]), np.array([0.0]), config), DT)
    assert far.phase[0] == UndockPhase.UNDOCKED
