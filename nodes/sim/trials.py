"""Sampling docking trials from a seed: initial pose, setpoints, base speed, noise seed."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np

from nodes.common.config import check_fields, non_negative, probability, require, span
from nodes.control.pid import BoolArray, FloatArray
from nodes.sim.noise import CounterNoise
from nodes.sim.robot import RobotConfig, to_world
from nodes.sim.world import WorldConfig, build_segments, check_wall_type, polygon_hits_walls


@dataclass(frozen=True)
class TrialSamplingConfig:
    """Ranges that trials are drawn from (uniformly)."""

    distance_mm: Tuple[float, float] = span((250.0, 850.0))
    angle_rad: Tuple[float, float] = span((-0.3, 0.3))
    wide_angle_share: float = probability(0.1)
    wide_angle_rad: Tuple[float, float] = span((-0.45, 0.45))
    base_speed_rad_s: Tuple[float, float] = span((2.5, 2.8))
    distance_setpoint_mm: Tuple[float, float] = span((300.0, 700.0))
    front_setpoint_mm: Tuple[float, float] = span((150.0, 400.0))
    # L corner: how much side wall lies ahead of the start, up to the end wall (the start's x
    # is world.end_wall_x_mm minus it); a real corner is not always at the same place
    end_wall_ahead_mm: Tuple[float, float] = span((3000.0, 6000.0))
    min_clearance_mm: float = non_negative(30.0)

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.distance_mm[0] > 0, "distance_mm", "must be positive")


@dataclass
class TrialSet:
    """N trials of one wall type (arrays of shape (N,))."""

    wall: str
    trial_id: np.ndarray
    seed: np.ndarray  # uint64 noise seed per trial
    distance_mm: FloatArray
    angle_rad: FloatArray
    base_speed_rad_s: FloatArray
    distance_setpoint_mm: FloatArray
    front_setpoint_mm: FloatArray  # NaN for the straight wall
    start_x_mm: FloatArray  # along the wall, world frame (0 for the straight wall)

    def __len__(self) -> int:
        return len(self.trial_id)

    @property
    def is_l(self) -> BoolArray:
        return np.full(len(self), self.wall == "L")

    def pose(self) -> FloatArray:
        """Initial poses (N, 3): x, the given distance from the wall and yaw."""
        return np.stack([self.start_x_mm, -self.distance_mm, self.angle_rad], axis=1)

    def end_wall_ahead_mm(self, world: WorldConfig) -> FloatArray:
        """Side wall ahead of each start up to the end wall (NaN for the straight wall)."""
        ahead: FloatArray = np.where(self.is_l, world.end_wall_x_mm - self.start_x_mm, np.nan)
        return ahead

    def subset(self, index: np.ndarray) -> TrialSet:
        return TrialSet(
            self.wall,
            *(
                getattr(self, k)[index]
                for k in (
                    "trial_id",
                    "seed",
                    "distance_mm",
                    "angle_rad",
                    "base_speed_rad_s",
                    "distance_setpoint_mm",
                    "front_setpoint_mm",
                    "start_x_mm",
                )
            ),
        )


WALL_CODES = {"straight": 1, "L": 2}


def trial_seeds(seed: int, wall: str, trial_id: np.ndarray) -> np.ndarray:
    """Noise seed of each trial: a hash of (campaign seed, wall type, trial id)."""
    noise = CounterNoise([seed])
    bits = noise.bits(WALL_CODES[wall], 0, 1)[0, 0]
    mixed = CounterNoise(np.asarray(trial_id, dtype=np.uint64) ^ bits).bits(7, 0, 1)[:, 0]
    return mixed


def _clear(
    start_x: FloatArray,
    distance: FloatArray,
    angle: FloatArray,
    robot: RobotConfig,
    world: WorldConfig,
    wall: str,
    clearance: float,
) -> BoolArray:
    pose = np.stack([start_x, -distance + clearance, angle], axis=1)
    corners = to_world(pose, robot.footprint())
    hit: BoolArray = polygon_hits_walls(corners, build_segments(world, wall))
    return ~hit


def sample_trials(
    n: int,
    seed: int,
    wall: str,
    config: TrialSamplingConfig,
    robot: RobotConfig,
    world: WorldConfig,
) -> TrialSet:
    """Draw ``n`` trials; poses closer than ``min_clearance_mm`` to a wall are redrawn."""
    check_wall_type(wall)
    require(n >= 0, "trials", f"must be >= 0, got {n}")
    rng = np.random.default_rng([seed, WALL_CODES[wall]])
    c = config
    distance = rng.uniform(*c.distance_mm, n)
    wide = rng.random(n) < c.wide_angle_share
    angle = np.where(wide, rng.uniform(*c.wide_angle_rad, n), rng.uniform(*c.angle_rad, n))
    # (a separate stream: the other draws stay those of a fixed-corner sweep of this seed)
    ahead_rng = np.random.default_rng([seed, WALL_CODES[wall], 11])
    start_x = (
        world.end_wall_x_mm - ahead_rng.uniform(*c.end_wall_ahead_mm, n)
        if wall == "L"
        else np.zeros(n)
    )
    for _ in range(1000):
        bad = ~_clear(start_x, distance, angle, robot, world, wall, c.min_clearance_mm)
        if not bad.any():
            break
        k = int(bad.sum())
        distance[bad] = rng.uniform(*c.distance_mm, k)
        angle[bad] = rng.uniform(*c.angle_rad, k)
    base = rng.uniform(*c.base_speed_rad_s, n)
    setpoint = rng.uniform(*c.distance_setpoint_mm, n)
    front = rng.uniform(*c.front_setpoint_mm, n) if wall == "L" else np.full(n, np.nan)
    ids = np.arange(n)
    seeds = trial_seeds(seed, wall, ids)
    return TrialSet(wall, ids, seeds, distance, angle, base, setpoint, front, start_x)
