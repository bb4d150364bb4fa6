"""Where the docking controller's four range channels come from (batched, pure numpy).

The controller reads four channels (forward left, forward right, side front, side rear; mm,
NaN = no valid reading). A *source* fills them:

- ``pololu``, ``tfmini``: that kind of range sensor, each channel through the running median.
- ``laser``: the 2D laser scanner. Each scan's tracked wall fits (``LaserWalls``) become the
  readings the range sensors would give from that line in a perfect world: the side wall's
  distance and angle as the side pair's readings (the inverse of the seed's ``get_angle`` /
  ``get_distance_from_wall``, so the controller recovers exactly the fitted distance and
  angle), the L corner's end wall as the forward pair's. No median: the fit is robust already.
- ``fused``: the pololu sensors and the laser. Where both see the side wall and agree (within
  ``gate_mm`` / ``gate_rad``), distance and angle are their inverse-variance weighted mean
  (the ToF's sigmas from the config, the laser's from its fit, floored at the config's); where
  they disagree (a doorway, a box, a bump seen by one beam) or one has nothing, the one that
  still sees a wall counts, the laser first. The forward pair: the laser's end wall, else the
  ToF. Both then go through the controller's estimator like any reading.

Everything downstream (estimator, fault monitor, retries) sees four channels either way; the
channel ``arrived`` when a reading or a scan came, and ``misses`` counts scans (or readings)
in a row without a valid value, as the median filter does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from nodes.common.config import check_fields, linear_identity, positive, require_linear_errors
from nodes.common.names import LASER_SOURCES, SOURCES
from nodes.common.topics import FORWARD_CHANNELS as FORWARD
from nodes.common.topics import SIDE_CHANNELS as SIDE
from nodes.control.filters import MedianFilter
from nodes.control.geometry import SideSensorLayout, side_pose
from nodes.control.laser import LaserFitConfig, LaserWalls
from nodes.control.pid import ArrayLike, BoolArray, FloatArray


@dataclass(frozen=True)
class RangeCorrection:
    """What the range sensors' readings stand for: channel k's reading r is taken as
    ``(r - offset_mm[k]) / gain[k]``, the inverse of a sensor that reads ``gain x range +
    offset`` (the simulator's ``sim.<kind>.gain`` / ``offset_mm``; measured against the laser
    scanner by bench/bench_laser_rides.py); identity (the default): as read."""

    gain: Tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    offset_mm: Tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        require_linear_errors(self.gain, self.offset_mm)

    @property
    def identity(self) -> bool:
        return linear_identity(self.gain, self.offset_mm)

    def apply(self, samples: FloatArray) -> FloatArray:
        """``samples`` (N, 4) corrected (NaN stays NaN)."""
        corrected: FloatArray = (samples - np.asarray(self.offset_mm)) / np.asarray(self.gain)
        return corrected

    def apply_one(self, channel: int, sample: Optional[float]) -> Optional[float]:
        if sample is None:
            return None
        return (sample - self.offset_mm[channel]) / self.gain[channel]


AS_READ = RangeCorrection()


@dataclass(frozen=True)
class FusionConfig:
    """How ``fused`` weighs the ToF pair against the laser (1-sigma errors of each estimate;
    the laser's own fit sigma counts where it is larger than its floor here)."""

    # the pololu pair after its 5-sample median (3.6 mm raw per sensor, 195 mm apart)
    tof_distance_sigma_mm: float = positive(1.5)
    tof_angle_sigma_rad: float = positive(0.012)
    # what a line fit cannot average away: mount and wall flatness (the real scanner's angle
    # scatters 0.0030 rad about a smoothed trace, bench/bench_laser_rides.py)
    laser_distance_sigma_mm: float = positive(1.0)
    laser_angle_sigma_rad: float = positive(0.003)
    # the two agree when they differ by less than about four sigmas of their difference
    gate_mm: float = positive(8.0)
    gate_rad: float = positive(0.05)

    def __post_init__(self) -> None:
        check_fields(self)


def range_kind(source: str) -> Optional[str]:
    """The range sensor kind a source reads (None: the laser alone)."""
    if source not in SOURCES:
        raise ValueError(f"sensor: must be one of {', '.join(SOURCES)}, got {source!r}")
    return {"laser": None, "fused": "pololu"}.get(source, source)


def side_readings(
    distance_mm: FloatArray, angle_rad: FloatArray, layout: SideSensorLayout
) -> FloatArray:
    """(N, 2) [front, rear] readings of the side pair from a straight wall at axle distance
    ``distance_mm`` and angle ``angle_rad``: each beam, perpendicular to the heading from
    (-behind, lateral) (front) or spacing further back (rear), meets the wall line
    ``sin(a) x + cos(a) y = D``."""
    sin, cos = np.sin(angle_rad), np.cos(angle_rad)
    front = (distance_mm + layout.behind_mm * sin) / cos - layout.lateral_mm
    rear = front + layout.spacing_mm * sin / cos
    result: FloatArray = np.stack([front, rear], axis=-1)
    return result


def forward_readings(
    distance_mm: FloatArray, normal_rad: FloatArray, sensor_x_mm: float, sensor_y_mm: float
) -> FloatArray:
    """(N, 2) [left, right] readings of the forward pair (at ``sensor_x_mm`` ahead of the
    axle, ``sensor_y_mm`` to each side, beams along the heading) from an end wall met by the
    heading at ``distance_mm``, its normal ``normal_rad`` from the heading."""
    lean = np.tan(normal_rad) * sensor_y_mm
    base = distance_mm - sensor_x_mm
    result: FloatArray = np.stack([base - lean, base + lean], axis=-1)
    return result


class ReadingSource:
    """The four channels of N robots from one source (module docstring)."""

    def __init__(
        self,
        source: str,
        n: int,
        median_window: int,
        layout: SideSensorLayout,
        forward_sensor_mm: Tuple[float, float],
        laser: LaserFitConfig,
        fusion: FusionConfig,
        correction: RangeCorrection = AS_READ,
    ) -> None:
        self.source = source
        # None: read as is (no work per reading)
        self.correction = None if correction.identity else correction
        self.kind = range_kind(source)
        self.uses_laser = source in LASER_SOURCES
        self.layout = layout
        self.forward_sensor_mm = forward_sensor_mm
        self.fusion = fusion
        self.tof = MedianFilter(n, 4, median_window) if self.kind is not None else None
        self.walls = LaserWalls(laser, n) if self.uses_laser else None
        self.laser_value = np.full((n, 4), np.nan)
        self.laser_misses = np.zeros((n, 4), dtype=np.int64)
        self.arrived = np.zeros((n, 4), dtype=bool)  # since ``begin_step``
        self.scan_age_s = np.zeros(n)  # since the last scan (the laser's readings' age)
        self._value: Optional[FloatArray] = None

    def reset(self, mask: BoolArray) -> None:
        if self.tof is not None:
            self.tof.reset(mask)
        if self.walls is not None:
            self.walls.reset(mask)
        self.laser_value[mask] = np.nan
        self.laser_misses[mask] = 0
        self.arrived[mask] = False
        self.scan_age_s[mask] = 0.0
        self._value = None

    def take(self, index: np.ndarray) -> None:
        if self.tof is not None:
            self.tof.take(index)
        if self.walls is not None:
            self.walls.take(index)
        self.laser_value, self.laser_misses = self.laser_value[index], self.laser_misses[index]
        self.arrived = self.arrived[index]
        self.scan_age_s = self.scan_age_s[index]
        self._value = None

    def begin_step(self, dt_s: ArrayLike) -> None:
        """A new control step of ``dt_s`` after the last: ``arrived`` starts empty, the last
        scan is that much older."""
        self.arrived[:] = False
        self.scan_age_s += dt_s
        if self.uses_laser:  # a scan may have grown too old to count
            self._value = None

    @property
    def reading_age_s(self) -> Optional[FloatArray]:
        """How old the laser source's readings are (the controller's ``reading_age_s``);
        None for a range sensor kind (its lag is the median's, in the config)."""
        return self.scan_age_s if self.uses_laser else None

    def push_ranges(self, samples: FloatArray, accept: BoolArray, arrived: BoolArray) -> None:
        """Range readings (N, 4) as ``MedianFilter.push`` takes them."""
        assert self.tof is not None, f"source {self.source} reads no range sensors"
        if self.correction is not None:
            samples = self.correction.apply(samples)
        self.tof.push(samples, accept, arrived)
        self.arrived |= arrived
        self._value = None

    def push_one(self, channel: int, sample: Optional[float]) -> None:
        """One range reading of a one-robot source (``MedianFilter.push_one``)."""
        assert self.tof is not None, f"source {self.source} reads no range sensors"
        if self.correction is not None:
            sample = self.correction.apply_one(channel, sample)
        self.tof.push_one(channel, sample)
        self.arrived[0, channel] = True
        self._value = None

    def push_scan(self, ranges_mm: FloatArray, rows: np.ndarray, corner: BoolArray) -> None:
        """Scans (k, beams) of the robots ``rows``; ``corner`` (k,): seek the end wall."""
        assert self.walls is not None, f"source {self.source} reads no laser"
        walls = self.walls
        walls.update(ranges_mm, rows, corner)
        value = np.empty((len(rows), 4))
        value[:, SIDE] = side_readings(walls.side[rows, 0], walls.side[rows, 1], self.layout)
        value[:, FORWARD] = forward_readings(
            walls.end[rows, 0], walls.end[rows, 1], *self.forward_sensor_mm
        )
        self.laser_value[rows] = value
        ok = np.isfinite(value)
        self.laser_misses[rows] = np.where(ok, 0, self.laser_misses[rows] + 1)
        self.arrived[rows] = True
        self.scan_age_s[rows] = 0.0
        self._value = None

    @property
    def misses(self) -> np.ndarray:
        """(N, 4) invalid readings in a row per channel (both sources' for ``fused``)."""
        if self.tof is None:
            return self.laser_misses
        if self.walls is None:
            return self.tof.misses
        result: np.ndarray = np.minimum(self.tof.misses, self.laser_misses)
        return result

    def value(self) -> FloatArray:
        """(N, 4) the channels now; NaN where there is no valid value."""
        if self._value is not None:
            return self._value
        if self.tof is None:
            self._value = self._laser_now()
        elif self.walls is None:
            self._value = self.tof.value()
        else:
            self._value = self._fuse(self.tof.value())
        return self._value

    def _fresh_scan(self) -> BoolArray:
        """Robots whose last scan is recent enough to count (``max_scan_age_s``): a laser
        that fell silent leaves no readings behind."""
        assert self.walls is not None
        result: BoolArray = self.scan_age_s <= self.walls.cfg.max_scan_age_s + 1e-9
        return result

    def _laser_now(self) -> FloatArray:
        result: FloatArray = np.where(self._fresh_scan()[:, None], self.laser_value, np.nan)
        return result

    def _fuse(self, tof: FloatArray) -> FloatArray:
        cfg, walls = self.fusion, self.walls
        assert walls is not None
        layout = self.layout
        tof_distance, tof_angle = side_pose(tof[:, SIDE], layout)
        fresh = self._fresh_scan()
        laser_distance = np.where(fresh, walls.side[:, 0], np.nan)
        laser_angle = walls.side[:, 1]
        var_d = np.maximum(walls.side[:, 2], cfg.laser_distance_sigma_mm) ** 2
        var_a = np.maximum(walls.side[:, 3], cfg.laser_angle_sigma_rad) ** 2
        has_tof = np.isfinite(tof_distance)
        has_laser = np.isfinite(laser_distance)
        agree = (
            has_tof
            & has_laser
            & (np.abs(tof_distance - laser_distance) <= cfg.gate_mm)
            & (np.abs(tof_angle - laser_angle) <= cfg.gate_rad)
        )
        w_d = np.where(
            agree, cfg.tof_distance_sigma_mm**2 / (cfg.tof_distance_sigma_mm**2 + var_d), 1.0
        )
        w_a = np.where(
            agree, cfg.tof_angle_sigma_rad**2 / (cfg.tof_angle_sigma_rad**2 + var_a), 1.0
        )
        distance = np.where(
            has_laser, w_d * laser_distance + (1 - w_d) * np.nan_to_num(tof_distance), tof_distance
        )
        angle = np.where(
            has_laser, w_a * laser_angle + (1 - w_a) * np.nan_to_num(tof_angle), tof_angle
        )
        out = tof.copy()
        out[:, SIDE] = side_readings(distance, angle, layout)
        laser_forward = self._laser_now()[:, FORWARD]
        seen = np.asarray(np.isfinite(laser_forward).all(axis=1))
        out[:, FORWARD] = np.where(seen[:, None], laser_forward, tof[:, FORWARD])
        return out
