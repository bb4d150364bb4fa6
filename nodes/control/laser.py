"""Walls from a 2D laser scan (batched, pure numpy): a robust line fit of the side wall.

Robot frame: x forward, y to the left, toward the side wall; yaw ``a`` positive when the
heading turns toward the wall (the seed's ``get_angle`` convention). A straight wall at axle
distance ``D`` is then the line ``sin(a) * x + cos(a) * y = D`` in the robot frame, so a
fitted line ``n . p = c`` (unit normal ``n`` toward the wall, ``c >= 0``) gives
``a = atan2(n_x, n_y)`` and ``D = c`` (the distance of the axle centre, the frame's origin).

A beam ``i`` leaves the scanner at ``angle_min + i * increment`` (scanner frame), the
scanner sits at (``mount_x_mm``, ``mount_y_mm``) turned by ``mount_yaw_rad``. Beams outside
(min_range, max_range), or not finite, are invalid. The side wall is sought among the valid
beams within ``side_sector_rad`` of the robot's left (+90 deg) and nearer than
``max_wall_range_mm``: RANSAC (``hypotheses`` lines through two of those points, drawn from
a seeded generator; the one with the most points within ``inlier_mm`` wins), then total
least squares on its inliers, refined on the points within three residuals of that line. A
fit is ``ok`` with at least ``min_inliers`` inliers and an RMS residual at most
``max_residual_mm``; its distance and angle then come with 1-sigma uncertainties from that
residual and the inliers' spread along the line.
"""

from __future__ import annotations

import functools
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
    # the scanner reports whole millimetres: a LaserScan's float32 metres are rounded back
    # to them (0: taken as they are)
    range_resolution_mm: float = non_negative(1.0)
    # the scanner's pose on the robot, estimated from the 12 shared rides_500_2 rides by
    # bench/bench_laser_rides.py (laser against the legacy script's ToF estimates)
    mount_x_mm: float = -199.8
    mount_y_mm: float = -12.8
    mount_yaw_rad: float = -0.0302
    # either side of +90 deg: wide enough that the wall either side of a 0.9 m doorway stays
    # in view (beams 56-75 deg off the normal at 0.3 m) of a robot beside it
    side_sector_rad: float = positive(math.radians(75.0))
    # the fits use every beam_stride-th beam of a sector (2: half the work of a batched
    # sweep; a side wall at 0.5 m still gets 60 beams, 17 mm apart)
    beam_stride: int = 2
    max_wall_range_mm: float = positive(3000.0)
    end_sector_rad: float = positive(math.radians(35.0))  # either side of straight ahead
    # the end wall is sought within this reach (twice the forward ToF sensors' 2 m: far
    # enough to stop by, and a far corner costs no fit)
    max_end_range_mm: float = positive(4000.0)
    hypotheses: int = 32
    inlier_mm: float = positive(25.0)
    refine_floor_mm: float = positive(4.0)
    min_inliers: int = 12
    max_residual_mm: float = positive(15.0)
    # a tracker's gates: a fit that moved more than this since the last accepted one, or a
    # scan older than max_scan_age_s, gives no estimate
    max_jump_mm: float = positive(60.0)
    max_jump_rad: float = positive(0.15)
    max_scan_age_s: float = positive(0.3)
    # tracking: once a wall is accepted, the next scan's line is sought only among the beams
    # within track_gate_mm of it (a box or a bump standing off the wall stays out; the robot
    # moves less than that between two scans), fitted by total least squares and refined as
    # the first fit is, without RANSAC; after lost_after_scans scans in a row without an
    # estimate the wall is sought afresh
    track_gate_mm: float = positive(40.0)
    lost_after_scans: int = 3

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.hypotheses >= 1, "hypotheses", f"must be >= 1, got {self.hypotheses}")
        require(self.min_inliers >= 3, "min_inliers", f"must be >= 3, got {self.min_inliers}")
        require(self.lost_after_scans >= 1, "lost_after_scans", "must be >= 1")
        require(self.beam_stride >= 1, "beam_stride", f"must be >= 1, got {self.beam_stride}")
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
    return _points_at(ranges_mm, np.cos(angles), np.sin(angles), cfg)


def _points_at(
    ranges_mm: FloatArray, cos: FloatArray, sin: FloatArray, cfg: LaserFitConfig
) -> Tuple[FloatArray, BoolArray]:
    valid = np.isfinite(ranges_mm) & (ranges_mm > cfg.min_range_mm) & (ranges_mm < cfg.max_range_mm)
    r = np.where(valid, ranges_mm, 0.0)
    points = np.empty((*r.shape, 2))
    np.multiply(r, cos, out=points[..., 0])
    np.multiply(r, sin, out=points[..., 1])
    points[..., 0] += cfg.mount_x_mm
    points[..., 1] += cfg.mount_y_mm
    return points, valid


def sector_beams(
    n_beams: int, cfg: LaserFitConfig, centre_rad: float, half_rad: float
) -> np.ndarray:
    """Indices of the beams within ``half_rad`` of direction ``centre_rad`` (robot frame)
    that the fits use (every ``beam_stride``-th beam of the scan)."""
    angles = beam_angles(n_beams, cfg)
    off = np.angle(np.exp(1j * (angles - centre_rad)))
    index = np.arange(n_beams)
    return np.flatnonzero((np.abs(off) <= half_rad) & (index % cfg.beam_stride == 0))


def scan_beams(cfg: LaserFitConfig, n_beams: int, corner: bool) -> np.ndarray:
    """Indices of the beams the side-wall fit (and, at a ``corner``, the end-wall fit) look
    at: what a simulator has to cast for them."""
    side = sector_beams(n_beams, cfg, math.pi / 2, cfg.side_sector_rad)
    if not corner:
        return side
    return np.union1d(side, sector_beams(n_beams, cfg, 0.0, cfg.end_sector_rad))


def sector_candidates(
    ranges_mm: FloatArray, cfg: LaserFitConfig, centre_rad: float, half_rad: float, reach: float
) -> Tuple[FloatArray, BoolArray]:
    """The end points of the sector's beams (``sector_beams``), (N, S, 2), and the mask of
    the valid ones nearer than ``reach`` mm; only those beams are kept (the fit's cost grows
    with them)."""
    sector, cos, sin = _sector(ranges_mm.shape[1], cfg, centre_rad, half_rad)
    ranges = ranges_mm[:, sector]
    points, valid = _points_at(ranges, cos, sin, cfg)
    return points, valid & (ranges < reach)


@functools.lru_cache(maxsize=32)
def _sector(
    n_beams: int, cfg: LaserFitConfig, centre_rad: float, half_rad: float
) -> Tuple[np.ndarray, FloatArray, FloatArray]:
    """A sector's beam indices and the cosines and sines of their directions (the same for
    every scan of one scanner: computed once)."""
    index = sector_beams(n_beams, cfg, centre_rad, half_rad)
    angles = beam_angles(n_beams, cfg)[index]
    return index, np.cos(angles), np.sin(angles)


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
    points, cand = end_candidates(ranges_mm, cfg, side)
    return as_end_wall(_fit(points, cand, cfg, seed))


def end_candidates(
    ranges_mm: FloatArray, cfg: LaserFitConfig, side: Optional[WallFit] = None
) -> Tuple[FloatArray, BoolArray]:
    """The beams ahead that may be on the end wall: not within 2 inlier_mm of ``side``."""
    points, cand = sector_candidates(ranges_mm, cfg, 0.0, cfg.end_sector_rad, cfg.max_end_range_mm)
    side = side if side is not None else fit_side_wall(ranges_mm, cfg)
    normal, offset = side_line(side.distance_mm, side.angle_rad)
    off_side = np.abs(_project(points, normal) - offset[:, None])
    cand &= ~(side.ok[:, None] & (off_side <= 2.0 * cfg.inlier_mm))
    return points, cand


def as_end_wall(fit: WallFit) -> WallFit:
    """A line fit (``distance_mm`` its offset c, ``angle_rad`` atan2(n_x, n_y)) as an end
    wall: the heading (x axis) meets the line n . p = c at c / n_x, and the normal's angle
    from the heading is atan2(n_y, n_x)."""
    normal_x = np.sin(fit.angle_rad)
    safe = np.where(np.abs(normal_x) > 1e-6, normal_x, np.nan)
    return WallFit(
        distance_mm=fit.distance_mm / safe,
        angle_rad=np.angle(np.exp(1j * (np.pi / 2 - fit.angle_rad))),
        distance_sigma_mm=fit.distance_sigma_mm / np.abs(safe),
        angle_sigma_rad=fit.angle_sigma_rad,
        inliers=fit.inliers,
        residual_mm=fit.residual_mm,
        ok=fit.ok,
    )


def side_line(distance_mm: FloatArray, angle_rad: FloatArray) -> Tuple[FloatArray, FloatArray]:
    """A side wall (or any line fit before ``as_end_wall``) as ``n . p = c`` in the robot
    frame: (N, 2) unit normals, (N,) offsets."""
    normal = np.stack([np.sin(angle_rad), np.cos(angle_rad)], axis=-1)
    return normal, np.asarray(distance_mm, dtype=float)


def end_line(distance_mm: FloatArray, angle_rad: FloatArray) -> Tuple[FloatArray, FloatArray]:
    """An end wall (distance along the heading, normal's angle from it) as ``n . p = c``."""
    normal = np.stack([np.cos(angle_rad), np.sin(angle_rad)], axis=-1)
    return normal, np.asarray(distance_mm, dtype=float) * np.cos(angle_rad)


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
    dist = np.abs(np.matmul(normal, points.transpose(0, 2, 1)) - offset[..., None])
    inlier = (dist <= cfg.inlier_mm) & cand[:, None, :]
    best = np.argmax(inlier.sum(axis=2), axis=1)
    chosen = inlier[np.arange(n), best]  # (N, B)
    moments = _moments(points)
    return _refine(points, cand, _total_least_squares(points, chosen, cfg, moments), cfg, moments)


def _refine(
    points: FloatArray, cand: BoolArray, fit: WallFit, cfg: LaserFitConfig, moments: FloatArray
) -> WallFit:
    """The fit again on the candidates within three residuals of its line (at least
    ``refine_floor_mm``, at most inlier_mm): what lies off the wall by more than its own
    scatter (the first centimetres of an L's end wall at the corner) stays out."""
    normal, offset = side_line(fit.distance_mm, fit.angle_rad)
    off = np.abs(_project(points, normal) - offset[:, None])
    reach = np.clip(3.0 * np.nan_to_num(fit.residual_mm), cfg.refine_floor_mm, cfg.inlier_mm)
    near = off <= reach[:, None]
    keep = cand & near & np.isfinite(offset)[:, None]
    return _total_least_squares(points, keep, cfg, moments)


def _line_through(p1: FloatArray, p2: FloatArray) -> Tuple[FloatArray, FloatArray]:
    """Unit normals (pointing away from the origin) and offsets of the lines p1-p2."""
    d = p2 - p1
    length = np.hypot(d[..., 0], d[..., 1])
    length = np.where(length > 1e-9, length, np.nan)
    normal = np.stack([-d[..., 1], d[..., 0]], axis=-1) / length[..., None]
    offset = np.einsum("...d,...d->...", normal, p1)
    flip = np.where(offset < 0, -1.0, 1.0)
    return normal * flip[..., None], offset * flip


def _project(points: FloatArray, normal: FloatArray) -> FloatArray:
    """(N, B) ``normal . point`` of each scan's points ((N, B, 2) and (N, 2)); matmul, which
    is several times faster than the same einsum on these shapes."""
    result: FloatArray = np.matmul(points, normal[:, :, None])[..., 0]
    return result


def _moments(points: FloatArray) -> FloatArray:
    """(N, B, 6) [1, x, y, x^2, xy, y^2] of each point: the fits on one set of points share
    it."""
    x, y = points[..., 0], points[..., 1]
    result: FloatArray = np.empty((*x.shape, 6))
    result[..., 0] = 1.0
    result[..., 1:3] = points
    np.multiply(x, x, out=result[..., 3])
    np.multiply(x, y, out=result[..., 4])
    np.multiply(y, y, out=result[..., 5])
    return result


def _total_least_squares(
    points: FloatArray, mask: BoolArray, cfg: LaserFitConfig, moments: Optional[FloatArray] = None
) -> WallFit:
    """The line through the masked points of each scan that minimises the perpendicular
    residuals: the principal axes of their 2x2 scatter matrix, in closed form."""
    # the masked sums of 1, x, y, x^2, xy, y^2 in one product (the scatter matrix's parts)
    moments = _moments(points) if moments is None else moments
    sums = np.matmul(mask.astype(float)[:, None, :], moments)[:, 0]
    k = sums[:, 0]
    safe = np.maximum(k, 1.0)
    mx, my = sums[:, 1] / safe, sums[:, 2] / safe
    cxx = sums[:, 3] / safe - mx * mx
    cxy = sums[:, 4] / safe - mx * my
    cyy = sums[:, 5] / safe - my * my
    half_sum, half_diff = 0.5 * (cxx + cyy), 0.5 * (cxx - cyy)
    root = np.sqrt(half_diff * half_diff + cxy * cxy)
    minor, major = half_sum - root, half_sum + root
    theta = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy)  # the major axis: along the line
    along = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    normal = np.stack([-along[:, 1], along[:, 0]], axis=1)
    offset = normal[:, 0] * mx + normal[:, 1] * my
    flip = np.where(offset < 0, -1.0, 1.0)
    normal, offset = normal * flip[:, None], offset * flip
    residual = np.sqrt(np.maximum(minor, 0.0))
    spread = np.sqrt(np.maximum(major, 0.0)) * np.sqrt(safe)  # sqrt(sum t^2)
    foot = along[:, 0] * mx + along[:, 1] * my  # the inliers' centre along the line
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

    def take(self, index: np.ndarray) -> None:
        """Keep only the robots at ``index`` (in that order)."""
        self.last, self.jumps = self.last[index], self.jumps[index]

    def update(self, fit: WallFit, scan_age_s: FloatArray) -> Tuple[FloatArray, FloatArray]:
        """(distance, angle) accepted this step, NaN where gated out."""
        fresh = np.asarray(scan_age_s) <= self.cfg.max_scan_age_s
        return self.update_rows(fit, np.arange(len(self.last)), fresh)

    def update_rows(
        self, fit: WallFit, rows: np.ndarray, fresh: Optional[BoolArray] = None
    ) -> Tuple[FloatArray, FloatArray]:
        """``update`` for the robots ``rows`` only (``fit`` has one entry per row; scans
        fresh unless ``fresh`` says otherwise)."""
        cfg = self.cfg
        ok = fit.ok if fresh is None else fit.ok & fresh
        last = self.last[rows]
        known = np.isfinite(last[:, 0])
        jump = known & (
            (np.abs(fit.distance_mm - last[:, 0]) > cfg.max_jump_mm)
            | (np.abs(fit.angle_rad - last[:, 1]) > cfg.max_jump_rad)
        )
        jumps = np.where(ok & jump, self.jumps[rows] + 1, 0)
        self.jumps[rows] = jumps
        jump &= jumps < self.REACQUIRE
        accept = ok & ~jump
        value = np.stack([fit.distance_mm, fit.angle_rad], axis=1)
        self.last[rows] = np.where(accept[:, None], value, last)
        out = np.where(accept[:, None], value, np.nan)
        return out[:, 0], out[:, 1]


def _refit_near(
    points: FloatArray, cand: BoolArray, normal: FloatArray, offset: FloatArray, cfg: LaserFitConfig
) -> WallFit:
    """Total least squares on the candidates within track_gate_mm of the line (normal,
    offset), then refined (``_refine``; a line fit as ``_fit`` gives it)."""
    off = np.abs(_project(points, normal) - offset[:, None])
    moments = _moments(points)
    first = _total_least_squares(points, cand & (off <= cfg.track_gate_mm), cfg, moments)
    return _refine(points, cand, first, cfg, moments)


def _merge(full: WallFit, part: WallFit, where: BoolArray) -> WallFit:
    """``full`` with the entries at ``where`` taken from ``part`` (one per True)."""
    for name in _FIT_FIELDS:
        getattr(full, name)[where] = getattr(part, name)
    return full


_FIT_FIELDS = (
    "distance_mm",
    "angle_rad",
    "distance_sigma_mm",
    "angle_sigma_rad",
    "inliers",
    "residual_mm",
    "ok",
)


class LaserWalls:
    """Tracked side-wall and (L) end-wall estimates of N robots from their scans.

    A robot's first scan, and any after ``lost_after_scans`` scans without an estimate, gets
    the full search (``fit_side_wall`` / ``fit_end_wall``: RANSAC, then total least squares);
    after an accepted fit the next scan's wall is sought near where it was (``track_gate_mm``,
    ``_refit_near``), which is cheaper and keeps a box face or a doorway's far side out.
    ``WallTracker`` gates either way. ``side`` (N, 4) holds [distance, angle, distance sigma,
    angle sigma] of the side wall from the robot's last scan, ``end`` (N, 2) [distance along
    the heading, normal angle] of the end wall; NaN where that scan gave none."""

    def __init__(self, cfg: LaserFitConfig, n: int) -> None:
        self.cfg = cfg
        self.side_tracker = WallTracker(cfg, n)
        self.end_tracker = WallTracker(cfg, n)
        self.side = np.full((n, 4), np.nan)
        self.end = np.full((n, 2), np.nan)
        self.misses = np.zeros((n, 2), dtype=np.int64)  # scans in a row without [side, end]

    def reset(self, mask: BoolArray) -> None:
        self.side_tracker.reset(mask)
        self.end_tracker.reset(mask)
        self.side[mask] = np.nan
        self.end[mask] = np.nan
        self.misses[mask] = 0

    def take(self, index: np.ndarray) -> None:
        self.side_tracker.take(index)
        self.end_tracker.take(index)
        self.side, self.end, self.misses = self.side[index], self.end[index], self.misses[index]

    def update(self, ranges_mm: FloatArray, rows: np.ndarray, corner: BoolArray) -> None:
        """New scans (k, B) of the robots ``rows`` (k indices); the end wall is sought where
        ``corner`` (k,) is set."""
        if len(rows) == 0:
            return
        cfg = self.cfg
        points, cand = sector_candidates(
            ranges_mm, cfg, math.pi / 2, cfg.side_sector_rad, cfg.max_wall_range_mm
        )
        fit = self._search(points, cand, self.side_tracker.last[rows], end=False)
        distance, angle = self.side_tracker.update_rows(fit, rows)
        got = np.isfinite(distance)
        self.side[rows] = np.where(
            got[:, None],
            np.stack([distance, angle, fit.distance_sigma_mm, fit.angle_sigma_rad], axis=1),
            np.nan,
        )
        self.misses[rows, 0] = np.where(got, 0, self.misses[rows, 0] + 1)
        if corner.any():
            self._update_end(ranges_mm[corner], rows[corner], _pick(fit, corner))
        self.side_tracker.reset(self.misses[:, 0] >= cfg.lost_after_scans)
        self.end_tracker.reset(self.misses[:, 1] >= cfg.lost_after_scans)

    def _update_end(self, ranges_mm: FloatArray, rows: np.ndarray, side: WallFit) -> None:
        cfg = self.cfg
        points, cand = end_candidates(ranges_mm, cfg, side)
        fit = self._search(points, cand, self.end_tracker.last[rows], end=True)
        d, phi = self.end_tracker.update_rows(fit, rows)
        self.end[rows] = np.stack([d, phi], axis=1)
        self.misses[rows, 1] = np.where(np.isfinite(d), 0, self.misses[rows, 1] + 1)

    def _search(
        self,
        points: FloatArray,
        cand: BoolArray,
        prior: FloatArray,
        end: bool,
    ) -> WallFit:
        """The side (or ``end``) wall's fit per scan: near the ``prior`` (the last accepted
        [distance, angle]) where there is one, else the full search."""
        cfg = self.cfg
        line = end_line if end else side_line
        seed = 1 if end else 0  # fit_side_wall's and fit_end_wall's RANSAC seeds

        def convert(fit: WallFit) -> WallFit:
            return as_end_wall(fit) if end else fit

        # a scan with too few candidate beams has no wall to find (an end wall out of reach)
        enough = cand.sum(axis=1) >= cfg.min_inliers
        tracked = np.isfinite(prior[:, 0]) & enough
        search = ~np.isfinite(prior[:, 0]) & enough
        nan = np.full(len(prior), np.nan)
        out = WallFit(
            nan,
            nan.copy(),
            nan.copy(),
            nan.copy(),
            np.zeros(len(prior), np.int64),
            nan.copy(),
            np.zeros(len(prior), bool),
        )
        if search.any():
            found = _fit(points[search], cand[search], cfg, seed)
            _merge(out, convert(found), search)
        if tracked.any():
            normal, offset = line(prior[tracked, 0], prior[tracked, 1])
            near = _refit_near(points[tracked], cand[tracked], normal, offset, cfg)
            _merge(out, convert(near), tracked)
        return out


def _pick(fit: WallFit, mask: BoolArray) -> WallFit:
    return WallFit(*(getattr(fit, name)[mask] for name in _FIT_FIELDS))
