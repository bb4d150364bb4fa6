"""Undocking: from a docked pose, drive backwards away from the side wall to a staging distance
and stop there parallel to it (batched, pure; the docking node's Undock action runs it).

Reversing with the heading turned toward the wall (positive angle) takes the axle away from
it: the distance grows at ``speed * sin(angle)``. So a staging law turns the distance still
to go into an angle setpoint, ``staging_gain * (target - distance)``, within ``max_turn_rad``
and within what keeps the body's front corner on the wall side ``turn_clearance_mm`` off the
wall (it swings toward the wall as the robot turns); the docking's alignment PID follows it with
a wheel speed difference around ``-reverse_speed``, both wheels kept at or above the motors'
minimum speed. An L corner's end wall falls behind as the robot reverses.

The side readings' distance and angle are averaged over ``smoothing_s`` (the readings are
raw). Outcomes: ``UNDOCKED`` once the distance is within ``staging_tolerance_mm`` of the target
and the angle within ``staging_angle_tolerance_rad`` for ``staging_settle_s``; ``WALL_LOST`` when
the side readings stay invalid ``wall_lost_time_s``; ``TIMEOUT`` after ``undock_timeout_s``.
A docking retry's back-off (``start``'s ``loose``) is done anywhere at or beyond its staging
distance (less the tolerance) with the angle within ``loose_angle_rad``: it needs room to
approach again, not a pose.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass
from typing import Optional

import numpy as np

from nodes.common.config import check_fields, non_negative, positive
from nodes.control.geometry import SideSensorLayout, side_pose
from nodes.control.pid import PID, BoolArray, FloatArray, PIDConfig, clamp


class UndockPhase(enum.IntEnum):
    IDLE = 0
    UNDOCKING = 1
    UNDOCKED = 2
    WALL_LOST = 3
    TIMEOUT = 4
    CANCELLED = 5
    FAULT = 6  # set by a driver (no joint states)

    @property
    def outcome(self) -> str:
        return self.name.lower()


@dataclass(frozen=True)
class UndockConfig:
    """How the robot leaves a dock (``controllers.<preset>.undock``)."""

    staging_offset_mm: float = positive(300.0)  # target: the distance at the start plus this
    max_staging_distance_mm: float = positive(1500.0)  # within the side sensors' reach
    reverse_speed_rad_s: float = positive(2.5)  # the legacy motors' minimum speed
    staging_gain_rad_per_mm: float = positive(0.004)  # 75 mm to go: 0.3 rad
    max_turn_rad: float = positive(0.3)
    staging_tolerance_mm: float = positive(15.0)
    staging_angle_tolerance_rad: float = positive(0.03)
    smoothing_s: float = non_negative(0.3)  # distance and angle averaged (readings are raw)
    staging_settle_s: float = non_negative(0.2)
    undock_timeout_s: float = positive(30.0)
    # the body's front corner on the wall side (the legacy robot's footprint, sim.robot)
    body_front_mm: float = positive(120.0)
    body_half_width_mm: float = positive(150.0)
    turn_clearance_mm: float = positive(20.0)

    def __post_init__(self) -> None:
        check_fields(self)


class Undocking:
    """N undocking robots in lockstep."""

    def __init__(
        self,
        config: UndockConfig,
        align_pid: PIDConfig,
        layout: SideSensorLayout,
        n: int,
        wall_lost_time_s: float,
        min_wheel_speed_rad_s: float,
        loose_angle_rad: float = 0.0,
    ) -> None:
        self.config = config
        self.loose_angle_rad = loose_angle_rad
        self.layout = layout
        self.n = n
        self.wall_lost_time_s = wall_lost_time_s
        self.min_wheel_speed_rad_s = min_wheel_speed_rad_s
        # the docking's alignment gains without the integral: a turn from far off the
        # setpoint would wind it up and swing the robot past it (0.3 rad setpoint, 0.7 seen)
        self.align_pid = PID(dataclasses.replace(align_pid, ki=0.0), n)
        self.phase = np.full(n, UndockPhase.IDLE, dtype=np.int64)
        self.target_mm = np.full(n, np.nan)
        self.elapsed_s = np.zeros(n)
        self.invalid_s = np.zeros(n)
        self.settled_s = np.zeros(n)
        self.distance_mm = np.full(n, np.nan)
        self.angle_rad = np.full(n, np.nan)
        self.loose = np.zeros(n, dtype=bool)  # per robot: done at or beyond the target

    @property
    def active(self) -> BoolArray:
        result: BoolArray = self.phase == UndockPhase.UNDOCKING
        return result

    def target_for(self, distance_mm: FloatArray) -> FloatArray:
        """The default staging distance from the distance at the start."""
        result: FloatArray = distance_mm + self.config.staging_offset_mm
        return result

    def start(
        self, target_mm: FloatArray, mask: BoolArray, loose: Optional[BoolArray] = None
    ) -> None:
        """Undock the robots of ``mask`` to ``target_mm``; those of ``loose`` are done at or
        beyond it with the angle within ``loose_angle_rad`` (module doc)."""
        self.phase = np.where(mask, UndockPhase.UNDOCKING, self.phase)
        self.loose = np.where(mask, False if loose is None else loose, self.loose)
        self.target_mm = np.where(mask, target_mm, self.target_mm)
        for name in ("elapsed_s", "invalid_s", "settled_s"):
            setattr(self, name, np.where(mask, 0.0, getattr(self, name)))
        for name in ("distance_mm", "angle_rad"):  # the averages start at the next reading
            setattr(self, name, np.where(mask, np.nan, getattr(self, name)))
        self.align_pid.reset(mask)

    def take(self, index: np.ndarray) -> None:
        """Keep only the robots at ``index`` (in that order)."""
        self.align_pid.take(index)
        for name in (
            "phase",
            "target_mm",
            "elapsed_s",
            "invalid_s",
            "settled_s",
            "distance_mm",
            "angle_rad",
            "loose",
        ):
            setattr(self, name, getattr(self, name)[index])
        self.n = len(index)

    def stop(self, phase: UndockPhase, mask: BoolArray) -> None:
        self.phase = np.where(mask & self.active, phase, self.phase)

    def step(self, side_mm: FloatArray, dt_s: float) -> FloatArray:
        """(N, 2) side readings [front, rear] mm (NaN: invalid) -> (N, 2) wheel speed
        setpoints [left, right] rad/s (0 where not undocking or the readings are invalid)."""
        cfg = self.config
        active = self.active
        distance, angle = side_pose(side_mm, self.layout)
        valid = np.isfinite(distance) & np.isfinite(angle)
        gain = dt_s / (cfg.smoothing_s + dt_s)
        first = valid & ~np.isfinite(self.distance_mm)
        for name, value in (("distance_mm", distance), ("angle_rad", angle)):
            old = getattr(self, name)
            smooth = np.where(first, value, old + gain * (value - old))
            setattr(self, name, np.where(valid, smooth, old))
        distance, angle = self.distance_mm, self.angle_rad
        run = active & valid
        to_go = self.target_mm - np.where(valid, distance, 0.0)
        turn = clamp(cfg.staging_gain_rad_per_mm * to_go, -cfg.max_turn_rad, cfg.max_turn_rad)
        turn = np.minimum(turn, self._safe_turn(np.where(valid, distance, 0.0)))
        u = self.align_pid(turn, np.where(valid, angle, 0.0), dt_s, active=run)
        speeds = self._allocate(u)
        self._advance(active, valid, to_go, angle, dt_s)
        moving = self.active & valid
        result: FloatArray = np.where(moving[:, None], speeds, 0.0)
        return result

    def _safe_turn(self, distance: FloatArray) -> FloatArray:
        """The largest angle toward the wall that keeps the front corner off it: the corner
        is about half_width + front * sin(angle) from the axle toward the wall."""
        cfg = self.config
        room = (distance - cfg.body_half_width_mm - cfg.turn_clearance_mm) / cfg.body_front_mm
        result: FloatArray = np.arcsin(clamp(room, -1.0, 1.0))
        return result

    def _allocate(self, u: FloatArray) -> FloatArray:
        """Both wheels backwards around -reverse_speed, each at least the minimum speed."""
        base = -self.config.reverse_speed_rad_s
        left, right = base - u, base + u
        deficit = np.maximum(self.min_wheel_speed_rad_s + np.maximum(left, right), 0.0)
        return np.stack([left - deficit, right - deficit], axis=1)

    def _advance(
        self, active: BoolArray, valid: BoolArray, to_go: FloatArray, angle: FloatArray, dt: float
    ) -> None:
        cfg = self.config
        self.elapsed_s = np.where(active, self.elapsed_s + dt, self.elapsed_s)
        self.invalid_s = np.where(active & ~valid, self.invalid_s + dt, 0.0)
        reached = (to_go <= cfg.staging_tolerance_mm) & (
            self.loose | (to_go >= -cfg.staging_tolerance_mm)
        )
        band = np.where(self.loose, self.loose_angle_rad, cfg.staging_angle_tolerance_rad)
        there = active & valid & reached & (np.abs(angle) <= band)
        self.settled_s = np.where(there, self.settled_s + dt, 0.0)
        spare = 0.5 * dt
        self.stop(UndockPhase.UNDOCKED, there & (self.settled_s >= cfg.staging_settle_s - spare))
        self.stop(UndockPhase.WALL_LOST, self.invalid_s >= self.wall_lost_time_s - spare)
        self.stop(UndockPhase.TIMEOUT, self.elapsed_s > cfg.undock_timeout_s)
