"""Walls as line segments: the straight wall and the L corner, ray casting and contact tests.

World frame [mm]: the side wall lies on ``y = 0`` and the robot starts at ``x = 0`` on the
``y < 0`` side, heading along ``+x`` with the wall on its left. Yaw is counter-clockwise, so a
positive yaw turns the heading toward the side wall (the seed's angle convention). The L
corner closes the side wall with an end wall on ``x = end_wall_x_mm`` facing the robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nodes.common.config import check_fields, positive, require
from nodes.common.names import WALL_TYPES
from nodes.control.pid import BoolArray, FloatArray


@dataclass(frozen=True)
class WorldConfig:
    """Geometry of the docking station (both wall types)."""

    side_wall_start_x_mm: float = -1500.0
    straight_wall_end_x_mm: float = positive(9000.0)
    end_wall_x_mm: float = positive(6500.0)  # L starts lie trials.end_wall_ahead_mm before it
    end_wall_length_mm: float = positive(3000.0)

    def __post_init__(self) -> None:
        require(
            self.side_wall_start_x_mm < 0,
            "side_wall_start_x_mm",
            "must be < 0 (the wall must start behind the robot's start)",
        )
        check_fields(self)


def check_wall_type(wall: str) -> str:
    require(wall in WALL_TYPES, "wall", f"must be one of {', '.join(WALL_TYPES)}, got {wall!r}")
    return wall


def build_segments(config: WorldConfig, wall: str) -> FloatArray:
    """Wall segments (W, 2, 2) [[x0, y0], [x1, y1]] in mm."""
    check_wall_type(wall)
    x0 = config.side_wall_start_x_mm
    if wall == "straight":
        return np.array([[[x0, 0.0], [config.straight_wall_end_x_mm, 0.0]]])
    xe = config.end_wall_x_mm
    return np.array([[[x0, 0.0], [xe, 0.0]], [[xe, 0.0], [xe, -config.end_wall_length_mm]]])


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    result: FloatArray = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return result


def raycast(origins: FloatArray, directions: FloatArray, segments: FloatArray) -> FloatArray:
    """Distance along each unit ray to the nearest wall; ``inf`` where it hits none.

    ``origins`` and ``directions`` are (..., 2); the result has shape (...).
    """
    start = segments[:, 0]  # (W, 2)
    edge = segments[:, 1] - start
    p = origins[..., None, :]
    d = directions[..., None, :]
    denom = _cross(d, edge)
    rel = start - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _cross(rel, edge) / denom
        s = _cross(rel, d) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 0.0) & (s >= 0.0) & (s <= 1.0)
    result: FloatArray = np.where(hit, t, np.inf).min(axis=-1)
    return result


def segments_intersect(a0: FloatArray, a1: FloatArray, segments: FloatArray) -> BoolArray:
    """Whether segments ``a0 -> a1`` (..., 2) cross any wall segment; result (...)."""
    b0 = segments[:, 0]
    b1 = segments[:, 1]
    p0 = a0[..., None, :]
    p1 = a1[..., None, :]
    d1 = _cross(b1 - b0, p0 - b0)
    d2 = _cross(b1 - b0, p1 - b0)
    d3 = _cross(p1 - p0, b0 - p0)
    d4 = _cross(p1 - p0, b1 - p0)
    crossing = (d1 * d2 <= 0.0) & (d3 * d4 <= 0.0)
    return np.asarray(crossing.any(axis=-1))


def polygon_hits_walls(corners: FloatArray, segments: FloatArray) -> BoolArray:
    """Whether a closed polygon (N, K, 2) touches any wall; result (N,).

    A polygon with all its corners on one side of every wall's line cannot touch a wall,
    and is answered without the edge-by-edge test. The side is the same cross product that
    test starts from, kept away from 0 so that their products cannot underflow: the result
    is the edge test's, for a fraction of its cost on a few robots near a wall.
    """
    start = segments[:, 0]
    side = _cross(segments[:, 1] - start, corners[..., None, :] - start)  # (N, K, W)
    clear = (side > _SIDE_MARGIN).all(axis=1) | (side < -_SIDE_MARGIN).all(axis=1)
    maybe = ~clear.all(axis=-1)
    hit = np.zeros(len(corners), dtype=bool)
    if np.count_nonzero(maybe):
        near = corners[maybe]
        following = np.concatenate([near[:, 1:], near[:, :1]], axis=1)  # the next corner
        hit[maybe] = segments_intersect(near, following, segments).any(axis=-1)
    return hit


_SIDE_MARGIN = 1e-9  # [mm^2]: a corner this close to a wall's line gets the exact test


def distance_to_segments(points: FloatArray, segments: FloatArray) -> FloatArray:
    """Distance of each point (N, 2) to the nearest wall segment; result (N,)."""
    start = segments[:, 0]
    edge = segments[:, 1] - start
    rel = points[:, None, :] - start[None]
    t = np.clip((rel * edge).sum(axis=-1) / (edge * edge).sum(axis=-1), 0.0, 1.0)
    gap = rel - t[..., None] * edge
    result: FloatArray = np.sqrt((gap * gap).sum(axis=-1)).min(axis=-1)
    return result
