"""Walls as line segments: the straight wall and the L corner, ray casting and contact tests.

World frame [mm]: the side wall lies on ``y = 0`` and the robot starts at ``x = 0`` on the
``y < 0`` side, heading along ``+x`` with the wall on its left. Yaw is counter-clockwise, so a
positive yaw turns the heading toward the side wall (the seed's angle convention). The L
corner closes the side wall with an end wall from ``(end_wall_x_mm, 0)``, square to it
(``corner_angle_deg`` 90) or leaning toward the robot (< 90) or away (> 90).

Imperfect worlds (README "Worlds"; ``agv-sim run --world NAME`` picks a preset of these
fields): a doorway in the side wall (``gap_*``), an uneven side wall (``uneven_*``: pieces
of ``uneven_step_mm``, each standing off the line by up to half ``uneven_amplitude_mm``
either way, joined by steps of up to ``uneven_amplitude_mm``), a box standing against it
(``box_*``), clutter out of the robot's way but in the laser's view (``clutter_count`` boxes
on the far side of the robot). Their random parts come from ``world_seed``: every trial of a
run sees the same world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Dict, List, Tuple

import numpy as np

from nodes.common.config import at_least_one, check_fields, non_negative, positive, require
from nodes.common.names import WALL_TYPES
from nodes.control.pid import BoolArray, FloatArray


@dataclass(frozen=True)
class WorldConfig:
    """Geometry of the docking station (both wall types)."""

    side_wall_start_x_mm: float = -1500.0
    straight_wall_end_x_mm: float = positive(9000.0)
    end_wall_x_mm: float = positive(6500.0)  # L starts lie trials.end_wall_ahead_mm before it
    end_wall_length_mm: float = positive(3000.0)
    corner_angle_deg: float = 90.0  # between the side wall and the end wall, inside
    gap_start_x_mm: float = 0.0
    gap_width_mm: float = non_negative(0.0)  # 0: no doorway
    uneven_amplitude_mm: float = non_negative(0.0)  # peak to peak; 0: a flat wall
    uneven_step_mm: float = positive(400.0)
    uneven_start_x_mm: float = -500.0
    uneven_end_x_mm: float = 6500.0
    box_start_x_mm: float = 0.0
    box_length_mm: float = non_negative(0.0)  # 0: no box
    box_depth_mm: float = non_negative(0.0)
    clutter_count: int = 0
    clutter_x_mm: Tuple[float, float] = (-1000.0, 8000.0)
    clutter_y_mm: Tuple[float, float] = (-4500.0, -2500.0)  # beyond the robots' path
    clutter_size_mm: Tuple[float, float] = (200.0, 700.0)
    world_seed: int = at_least_one(1)

    def __post_init__(self) -> None:
        require(
            self.side_wall_start_x_mm < 0,
            "side_wall_start_x_mm",
            "must be < 0 (the wall must start behind the robot's start)",
        )
        check_fields(self)
        require(
            80.0 <= self.corner_angle_deg <= 100.0,
            "corner_angle_deg",
            f"must be in [80, 100], got {self.corner_angle_deg!r}",
        )
        require(self.clutter_count >= 0, "clutter_count", "must be >= 0")
        require(
            self.uneven_end_x_mm > self.uneven_start_x_mm,
            "uneven_end_x_mm",
            "must exceed uneven_start_x_mm",
        )
        for name in ("clutter_x_mm", "clutter_y_mm", "clutter_size_mm"):
            low, high = getattr(self, name)
            require(low <= high, name, f"must be [low, high] with low <= high, got {[low, high]}")
        require(
            self.clutter_y_mm[1] + self.clutter_size_mm[1] < 0,
            "clutter_y_mm",
            "clutter must stay on the robot's side of the side wall (y + size < 0)",
        )

    @property
    def end_wall_direction(self) -> FloatArray:
        """Unit vector along the end wall, from the corner away from the side wall."""
        theta = math.radians(self.corner_angle_deg)
        return np.array([-math.cos(theta), -math.sin(theta)])

    def end_wall_x_at(self, y_mm: FloatArray) -> FloatArray:
        """Where the end wall is along ``x`` at height ``y_mm`` (world frame)."""
        theta = math.radians(self.corner_angle_deg)
        result: FloatArray = self.end_wall_x_mm + np.asarray(y_mm) * (
            math.cos(theta) / math.sin(theta)
        )
        return result


# ``agv-sim run --world NAME``: each a set of WorldConfig fields (README "Worlds")
WORLDS: Dict[str, Dict[str, Any]] = {
    "ideal": {},
    "gap": {"gap_start_x_mm": 1200.0, "gap_width_mm": 900.0},
    "uneven": {"uneven_amplitude_mm": 20.0},
    "box": {"box_start_x_mm": 1400.0, "box_length_mm": 600.0, "box_depth_mm": 60.0},
    "clutter": {"clutter_count": 14},
    "corner-85": {"corner_angle_deg": 85.0},
    "corner-95": {"corner_angle_deg": 95.0},
}


def with_world(config: WorldConfig, name: str) -> WorldConfig:
    """``config`` with the fields of world preset ``name`` (the others kept)."""
    require(name in WORLDS, "world", f"must be one of {', '.join(WORLDS)}, got {name!r}")
    return replace(config, **WORLDS[name])


def check_wall_type(wall: str) -> str:
    require(wall in WALL_TYPES, "wall", f"must be one of {', '.join(WALL_TYPES)}, got {wall!r}")
    return wall


def build_segments(config: WorldConfig, wall: str) -> FloatArray:
    """Wall segments (W, 2, 2) [[x0, y0], [x1, y1]] in mm."""
    check_wall_type(wall)
    x0 = config.side_wall_start_x_mm
    x1 = config.straight_wall_end_x_mm if wall == "straight" else config.end_wall_x_mm
    segments = _side_wall(config, x0, x1) + _box(config) + _clutter(config)
    if wall == "L":
        corner = np.array([x1, 0.0])
        segments.append((corner, corner + config.end_wall_length_mm * config.end_wall_direction))
    return np.array([[a, b] for a, b in segments], dtype=float)


Segment = Tuple[FloatArray, FloatArray]


def _pt(x: float, y: float) -> FloatArray:
    return np.array([x, y], dtype=float)


def _side_wall(config: WorldConfig, x0: float, x1: float) -> List[Segment]:
    """The side wall from x0 to x1: flat, or uneven between uneven_start/end_x_mm; less the
    doorway."""
    # pieces (x_from, x_to, y) of the wall line
    pieces: List[Tuple[float, float, float]] = []
    a = config.uneven_amplitude_mm
    if a > 0:
        lo, hi = max(x0, config.uneven_start_x_mm), min(x1, config.uneven_end_x_mm)
        edges = np.arange(lo, hi, config.uneven_step_mm).tolist() + [hi]
        rng = np.random.default_rng(config.world_seed)
        offsets = rng.uniform(-a / 2, a / 2, len(edges) - 1)
        pieces.append((x0, lo, 0.0))
        pieces += [(edges[i], edges[i + 1], float(offsets[i])) for i in range(len(edges) - 1)]
        pieces.append((hi, x1, 0.0))
    else:
        pieces.append((x0, x1, 0.0))
    gap_lo = config.gap_start_x_mm
    gap_hi = gap_lo + config.gap_width_mm if config.gap_width_mm > 0 else gap_lo
    segments: List[Segment] = []
    last_y = None
    for lo, hi, y in pieces:
        if hi <= lo:
            continue
        if last_y is not None and last_y != y and not gap_lo < lo < gap_hi:
            segments.append((_pt(lo, last_y), _pt(lo, y)))  # the step between two pieces
        last_y = y
        for a_, b_ in (
            ((lo, min(hi, gap_lo)), (max(lo, gap_hi), hi)) if gap_hi > gap_lo else ((lo, hi),)
        ):
            if b_ > a_:
                segments.append((_pt(a_, y), _pt(b_, y)))
    return segments


def _rectangle(x0: float, y0: float, x1: float, y1: float) -> List[Segment]:
    c = [_pt(x0, y0), _pt(x1, y0), _pt(x1, y1), _pt(x0, y1)]
    return [(c[i], c[(i + 1) % 4]) for i in range(4)]


def _box(config: WorldConfig) -> List[Segment]:
    if config.box_length_mm <= 0 or config.box_depth_mm <= 0:
        return []
    x0, x1 = config.box_start_x_mm, config.box_start_x_mm + config.box_length_mm
    front, right, _, left = _rectangle(x0, -config.box_depth_mm, x1, 0.0)
    return [front, right, left]  # its back stands against the wall


def _clutter(config: WorldConfig) -> List[Segment]:
    rng = np.random.default_rng(config.world_seed + 1)
    segments: List[Segment] = []
    for _ in range(config.clutter_count):
        x = rng.uniform(*config.clutter_x_mm)
        y = rng.uniform(*config.clutter_y_mm)
        w, h = rng.uniform(*config.clutter_size_mm, size=2)
        segments += _rectangle(x, y, x + w, y + h)
    return segments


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


def raycast_fan(
    origins: FloatArray, yaw: FloatArray, beam_rad: FloatArray, segments: FloatArray
) -> FloatArray:
    """``raycast`` for a fan of beams from one origin per robot (a laser scanner): origins
    (N, 2), headings (N,), beam directions (B,) relative to them; result (N, B).

    The same intersection as ``raycast``, one wall at a time, with the terms that do not
    depend on the beam computed per robot: a fraction of the broadcast version's work."""
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    cb, sb = np.cos(beam_rad)[None, :], np.sin(beam_rad)[None, :]
    dx = c * cb - s * sb  # (N, B)
    dy = s * cb + c * sb
    best = np.full(dx.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for (x0, y0), (x1, y1) in segments:
            ex, ey = x1 - x0, y1 - y0
            rx = x0 - origins[:, 0:1]  # (N, 1)
            ry = y0 - origins[:, 1:2]
            denom = dx * ey - dy * ex
            t = (rx * ey - ry * ex) / denom
            u = (rx * dy - ry * dx) / denom
            hit = (t > 0.0) & (u >= 0.0) & (u <= 1.0) & (t < best) & (np.abs(denom) > 1e-12)
            np.copyto(best, t, where=hit)
    return best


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
