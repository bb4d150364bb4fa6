"""Walls from a 2D laser scan (batched, pure numpy): a robust line fit of the side wall.

Robot frame: x forward, y to the left, toward the side wall; yaw ``a`` positive when the
heading turns toward the wall (the seed's ``get_angle`` convention). A straight wall at axle
distance ``D`` is then the line ``sin(a) * x + cos(a) * y = D`` in the robot frame, so a
fitted line ``n . p = c`` (unit normal ``n`` toward the wall, ``c >= 0``) gives
``a = atan2(n_x, n_y)`` and ``D = c`` (the distance of the axle centre, the frame's origin).

A beam ``i`` leaves the scanner at ``angle_min + i * increment`` (scanner frame), the scanner
sits at (``mount_x_mm``, ``mount_y_mm``) turned by ``mount_yaw_rad``. Beams outside
(min_range, max_range), or not finite, are invalid. The side wall is sought among the valid
beams within ``side_sector_rad`` of the robot's left (+90 deg) and nearer than
``max_wall_range_mm``: RANSAC (``hypotheses`` lines through two of those points, drawn from a
seeded generator; the one with the most points within ``inlier_mm`` wins), then total least
squares on its inliers. A fit is ``ok`` with at least ``min_inliers`` inliers and an RMS
residual at most ``max_residual_mm``; its distance and angle then come with 1-sigma
uncertainties from that residual and the inliers' spread along the line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from nodes.common.config import check_fields, non_negative, positive, require
from nodes.control.pid import BoolArray, FloatArray


@dataclass(frozen=True)
class LaserFitConfig:
    """Scan geometry, mount pose and fit thresholds (defaults: the legacy robot's scanner,
    ``vc200/lidar_link``: 360 beams of 1 degree from -179 deg, 0.15-12 m)."""

    angle_min_rad: float = -3.1241390705108643
    angle_increment_rad: float = positive(math.radians(1.0))
    min_range_mm: float = non_negative(150.0)
    max_range_mm: float = positive(12000.0)
    # the scanner's pose on the robot, estimated from the 12 shared rides_500_2 rides by
    # bench/bench_laser_rides.py (laser against the legacy script's ToF estimates)
    mount_x_mm: float = -198.5
    mount_y_mm: float = -10.8
    mount_yaw_rad: float = -0.0302
    side_sector_rad: float = positive(math.radians(40.0))  # either side of +90 deg
    max_wall_range_mm: float = positive(3000.0)
    end_sector_rad: float = positive(math.radians(35.0))  # either side of straight ahead
    max_end_range_mm: float = positive(8000.0)
    hypotheses: int = 32
    inlier_mm: float = positive(25.0)
    min_inliers: int = 12
    max_residual_mm: float = positive(15.0)
    # a tracker's gates: a fit that moved more than this since the last accepted one, or a
    # scan older than max_scan_age_s, gives no estimate
    max_jump_mm: float = positive(60.0)
    max_jump_rad: float = positive(0.15)
    max_scan_age_s: float = positive(0.3)

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.hypotheses >= 1, "hypotheses", f"must be >= 1, got {self.hypotheses}")
        require(self.min_inliers >= 3, "min_inliers", f"must be >= 3, got {self.min_inliers}")
        require(self.min_range_mm < self.max_range_mm, "min_range_mm", "must be below max_range_mm")


@dataclass
class WallFit:
    """One fit per robot (arrays of shape (N,)); NaN where no line was found."""

    distance_mm: FloatArray
    angle_rad: FloatArray
    distance_sigma_mm: FloatArray
    angle_sigma_rad: FloatArray
    inliers: np.ndarray
    residual_mm: FloatArray
    ok: BoolArray


def beam_points(ranges_mm: FloatArray, cfg: LaserFitConfig) -> Tuple[FloatArray, BoolArray]:
    """(N, B, 2) beam end points in the robot frame [mm] and (N, B) validity."""
    n_beams = ranges_mm.shape[1]
    return _points(ranges_mm, beam_angles(n_beams, cfg), cfg)


def beam_angles(n_beams: int, cfg: LaserFitConfig) -> FloatArray:
    """Each beam's direction in the robot frame [rad]."""
    steps = np.arange(n_beams, dtype=np.float64)
    result: FloatArray = cfg.angle_min_rad + cfg.angle_increment_rad * steps + cfg.mount_yaw_rad
    return result


def _points(
    ranges_mm: FloatArray, angles: FloatArray, cfg: LaserFitConfig
) -> Tuple[FloatArray, BoolArray]:
    valid = np.isfinite(ranges_mm) & (ranges_mm > cfg.min_range_mm) & (ranges_mm < cfg.max_range_mm)
    r = np.where(valid, ranges_mm, 0.0)
    points = np.stack(
        [cfg.mount_x_mm + r * np.cos(angles), cfg.mount_y_mm + r * np.sin(angles)], axis=-1
    )
    return points, valid


def sector_candidates(
    ranges_mm: FloatArray, cfg: LaserFitConfig, centre_rad: float, half_rad: float, reach: float
) -> Tuple[FloatArray, BoolArray]:
    """The end points of the beams within ``half_rad`` of direction ``centre_rad`` (robot
    frame), (N, S, 2), and the mask of the valid ones nearer than ``reach`` mm; only the
    sector's beams are kept (the fit's cost grows with them)."""
    angles = beam_angles(ranges_mm.shape[1], cfg)
    off = np.angle(np.exp(1j * (angles - centre_rad)))
    sector = np.flatnonzero(np.abs(off) <= half_rad)
    ranges = ranges_mm[:, sector]
    points, valid = _points(ranges, angles[sector], cfg)
    return points, valid & (ranges < reach)


def fit_side_wall(ranges_mm: FloatArray, cfg: LaserFitConfig, seed: int = 0) -> WallFit:
    """The side wall of each of N scans (``ranges_mm`` (N, B) in mm): the line among the
    beams to the left; ``distance_mm`` is the axle's, ``angle_rad`` the robot's to it."""
    ranges_mm = np.asarray(ranges_mm, dtype=float)
    points, cand = sector_candidates(
        ranges_mm, cfg, math.pi / 2, cfg.side_sector_rad, cfg.max_wall_range_mm
    )
    return _fit(points, cand, cfg, seed)


def fit_end_wall(
    ranges_mm: FloatArray, cfg: LaserFitConfig, side: Optional[WallFit] = None, seed: int = 1
) -> WallFit:
    """The end wall of an L corner (the line among the beams ahead that are not on the side
    wall ``side``, fitted here when not given); ``distance_mm`` is the axle's distance to it
    along the heading, ``angle_rad`` the robot's angle to its normal (0: facing it)."""
    ranges_mm = np.asarray(ranges_mm, dtype=float)
    points, cand = sector_candidates(ranges_mm, cfg, 0.0, cfg.end_sector_rad, cfg.max_end_range_mm)
    side = side if side is not None else fit_side_wall(ranges_mm, cfg)
    normal = np.stack([np.sin(side.angle_rad), np.cos(side.angle_rad)], axis=1)
    off_side = np.abs(np.einsum("nd,nbd->nb", normal, points) - side.distance_mm[:, None])
    cand &= ~(side.ok[:, None] & (off_side <= 2.0 * cfg.inlier_mm))
    fit = _fit(points, cand, cfg, seed)
    # the line n . p = c with n pointing ahead: the heading (x axis) meets it at c / n_x, and
    # the normal's angle from the heading is atan2(n_y, n_x); _fit gave atan2(n_x, n_y)
    normal_x = np.sin(fit.angle_rad)
    along = fit.distance_mm / np.where(np.abs(normal_x) > 1e-6, normal_x, np.nan)
    fit.distance_sigma_mm = fit.distance_sigma_mm / np.abs(
        np.where(normal_x != 0, normal_x, np.nan)
    )
    fit.distance_mm = along
    fit.angle_rad = np.pi / 2 - fit.angle_rad
    fit.angle_rad = np.angle(np.exp(1j * fit.angle_rad))
    return fit


def _fit(points: FloatArray, cand: BoolArray, cfg: LaserFitConfig, seed: int) -> WallFit:
    """RANSAC over the candidate points of each scan, then total least squares."""
    n = len(points)
    count = cand.sum(axis=1)
    order = np.argsort(~cand, axis=1, kind="stable")  # each scan's candidates first
    rng = np.random.default_rng(seed)
    u = rng.random((n, cfg.hypotheses, 2))
    pick = np.minimum(
        (u * count[:, None, None]).astype(np.int64), np.maximum(count - 1, 0)[:, None, None]
    )
    second = np.where(
        pick[..., 1] == pick[..., 0],
        (pick[..., 1] + 1) % np.maximum(count, 1)[:, None],
        pick[..., 1],
    )
    rows = np.arange(n)[:, None]
    p1 = points[rows, order[rows, pick[..., 0]]]  # (N, K, 2)
    p2 = points[rows, order[rows, second]]
    normal, offset = _line_through(p1, p2)
    dist = np.abs(np.einsum("nkd,nbd->nkb", normal, points) - offset[..., None])
    inlier = (dist <= cfg.inlier_mm) & cand[:, None, :]
    best = np.argmax(inlier.sum(axis=2), axis=1)
    chosen = inlier[np.arange(n), best]  # (N, B)
    return _total_least_squares(points, chosen, cfg)


def _line_through(p1: FloatArray, p2: FloatArray) -> Tuple[FloatArray, FloatArray]:
    """Unit normals (pointing away from the origin) and offsets of the lines p1-p2."""
    d = p2 - p1
    length = np.hypot(d[..., 0], d[..., 1])
    length = np.where(length > 1e-9, length, np.nan)
    normal = np.stack([-d[..., 1], d[..., 0]], axis=-1) / length[..., None]
    offset = np.einsum("...d,...d->...", normal, p1)
    flip = np.where(offset < 0, -1.0, 1.0)
    return normal * flip[..., None], offset * flip


def _total_least_squares(points: FloatArray, mask: BoolArray, cfg: LaserFitConfig) -> WallFit:
    w = mask.astype(float)
    k = w.sum(axis=1)
    safe = np.maximum(k, 1.0)
    mean = np.einsum("nb,nbd->nd", w, points) / safe[:, None]
    centred = (points - mean[:, None, :]) * w[..., None]
    cov = np.einsum("nbi,nbj->nij", centred, points - mean[:, None, :]) / safe[:, None, None]
    values, vectors = np.linalg.eigh(cov)  # ascending eigenvalues
    normal = vectors[:, :, 0]
    along = vectors[:, :, 1]
    offset = np.einsum("nd,nd->n", normal, mean)
    flip = np.where(offset < 0, -1.0, 1.0)
    normal, offset = normal * flip[:, None], offset * flip
    residual = np.sqrt(np.maximum(values[:, 0], 0.0))
    spread = np.sqrt(np.maximum(values[:, 1], 0.0)) * np.sqrt(safe)  # sqrt(sum t^2)
    foot = np.einsum("nd,nd->n", along, mean)  # the inliers' centre along the line
    angle_sigma = residual / np.maximum(spread, 1e-9)
    distance_sigma = residual * np.sqrt(1.0 / safe + (foot / np.maximum(spread, 1e-9)) ** 2)
    ok = (k >= cfg.min_inliers) & (residual <= cfg.max_residual_mm)
    nan = np.full(len(k), np.nan)
    return WallFit(
        distance_mm=np.where(k >= 2, offset, nan),
        angle_rad=np.where(k >= 2, np.arctan2(normal[:, 0], normal[:, 1]), nan),
        distance_sigma_mm=np.where(k >= 2, distance_sigma, nan),
        angle_sigma_rad=np.where(k >= 2, angle_sigma, nan),
        inliers=k.astype(np.int64),
        residual_mm=np.where(k >= 2, residual, nan),
        ok=ok,
    )


class WallTracker:
    """Gates a stream of side-wall fits for N robots: a fit that is not ``ok``, comes from a
    scan older than ``max_scan_age_s``, or jumps more than ``max_jump_mm`` / ``max_jump_rad``
    from the last accepted one, gives no estimate (NaN: the controller's watchdog then
    applies, as for an invalid reading). The first fit after a reset is accepted if ok, and
    after REACQUIRE jumps in a row the wall is taken where it now is (it really moved: the end
    of a box, a doorway's far side)."""

    REACQUIRE = 5  # jumps in a row after which the wall is taken where it now is

    def __init__(self, cfg: LaserFitConfig, n: int) -> None:
        self.cfg = cfg
        self.last = np.full((n, 2), np.nan)  # accepted distance, angle
        self.jumps = np.zeros(n, dtype=np.int64)

    def reset(self, mask: BoolArray) -> None:
        self.last[mask] = np.nan
        self.jumps[mask] = 0

    def update(self, fit: WallFit, scan_age_s: FloatArray) -> Tuple[FloatArray, FloatArray]:
        """(distance, angle) accepted this step, NaN where gated out."""
        cfg = self.cfg
        fresh = np.asarray(scan_age_s) <= cfg.max_scan_age_s
        known = np.isfinite(self.last[:, 0])
        jump = known & (
            (np.abs(fit.distance_mm - self.last[:, 0]) > cfg.max_jump_mm)
            | (np.abs(fit.angle_rad - self.last[:, 1]) > cfg.max_jump_rad)
        )
        self.jumps = np.where(fit.ok & fresh & jump, self.jumps + 1, 0)
        jump &= self.jumps < self.REACQUIRE
        accept = fit.ok & fresh & ~jump
        value = np.stack([fit.distance_mm, fit.angle_rad], axis=1)
        self.last = np.where(accept[:, None], value, self.last)
        out = np.where(accept[:, None], value, np.nan)
        return out[:, 0], out[:, 1]
