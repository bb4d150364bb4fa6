"""A legacy ride's laser scans beside its CSV rows: the side wall fitted to each scan
(nodes.control.laser, the legacy robot's scanner and mount), matched to the rows.

A ride ``ride_N.csv`` may have ``ride_N.bag`` beside it with topic ``laser_scan`` (one
message per control step in ``rides_500_2``). Row i gets scan i when the counts agree, else
the scan whose record time is nearest the row's time (the CSV's ``time`` column and the bag's
record times are both the robot's wall clock).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, Sequence, Tuple

import numpy as np

from nodes.control.geometry import SideSensorLayout, sensor_ranges
from nodes.control.laser import LaserFitConfig, fit_side_wall

LASER_TOPIC = "laser_scan"
LASER_COLUMNS = ("laser_distance_mm", "laser_angle_rad", "laser_fit_ok")


def read_scans(bag: Path) -> Tuple[np.ndarray, np.ndarray]:
    """(record times [s], ranges [mm] (M, B)) of a bag's ``laser_scan`` messages."""
    from rosbags.highlevel import AnyReader

    times, ranges = [], []
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic.strip("/") == LASER_TOPIC]
        for conn, stamp, raw in reader.messages(connections=connections):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            times.append(stamp / 1e9)
            ranges.append(np.asarray(msg.ranges, dtype=np.float64) * 1000.0)
    if not ranges:
        return np.zeros(0), np.zeros((0, 0))
    return np.array(times), np.array(ranges)


def match(row_times: np.ndarray, scan_times: np.ndarray) -> np.ndarray:
    """The scan index of each CSV row: by order when the counts agree, else nearest time."""
    if len(row_times) == len(scan_times):
        return np.arange(len(row_times))
    if len(scan_times) == 1:
        return np.zeros(len(row_times), dtype=np.int64)
    right = np.clip(np.searchsorted(scan_times, row_times), 1, len(scan_times) - 1)
    left = right - 1
    nearer = np.abs(scan_times[left] - row_times) <= np.abs(scan_times[right] - row_times)
    return np.where(nearer, left, right)


LEGACY_SCANNER = LaserFitConfig()  # the legacy robot's scanner and its mount


def laser_steps(
    bag: Path, row_times: np.ndarray, cfg: LaserFitConfig = LEGACY_SCANNER
) -> Dict[str, np.ndarray]:
    """The LASER_COLUMNS for a ride's rows (NaN / False where no scan or no fit)."""
    times, scans = read_scans(bag)
    n = len(row_times)
    if len(times) == 0:
        return {
            "laser_distance_mm": np.full(n, np.nan),
            "laser_angle_rad": np.full(n, np.nan),
            "laser_fit_ok": np.zeros(n, dtype=bool),
        }
    fit = fit_side_wall(scans, cfg)
    index = match(np.asarray(row_times, dtype=float), times)
    ok = fit.ok[index]
    return {
        "laser_distance_mm": np.where(ok, fit.distance_mm[index], np.nan),
        "laser_angle_rad": np.where(ok, fit.angle_rad[index], np.nan),
        "laser_fit_ok": ok,
    }


TOF_MAX_ANGLE_RAD = 0.15  # rows used against the scanner: near-parallel (the ToF cone's edge)


LEGACY_SIDE_SENSORS = SideSensorLayout()  # the legacy robot's side ToF pair


def tof_samples(
    csv: Path, layout: SideSensorLayout = LEGACY_SIDE_SENSORS
) -> Tuple[np.ndarray, np.ndarray]:
    """One ride's (``ride_N.csv`` with its ``ride_N.bag``) side ToF readings beside what each
    sensor would read at the laser's wall (``sensor_ranges``): (seen, read), each (2, rows)
    [front, rear], over its rows with a laser fit, both side readings and a laser angle
    within TOF_MAX_ANGLE_RAD."""
    from dataset.legacy import parse_ride_csv

    cols = parse_ride_csv(csv)["columns"]
    assert isinstance(cols, dict)
    laser = laser_steps(csv.with_suffix(".bag"), cols["time_s"])
    with np.errstate(invalid="ignore"):
        ok = (
            laser["laser_fit_ok"]
            & (cols["front_mm"] > 0)
            & (cols["rear_mm"] > 0)
            & (np.abs(laser["laser_angle_rad"]) < TOF_MAX_ANGLE_RAD)
        )
    seen = sensor_ranges(laser["laser_distance_mm"][ok], laser["laser_angle_rad"][ok], layout)
    return np.array(seen), np.array([cols["front_mm"][ok], cols["rear_mm"][ok]])


def fit_tof_errors(samples: Sequence[Tuple[np.ndarray, np.ndarray]]) -> Dict[str, Any]:
    """``tof_errors`` of rides' ``tof_samples``."""
    seen = np.concatenate([s for s, _ in samples], axis=1) if samples else np.zeros((2, 0))
    read = np.concatenate([r for _, r in samples], axis=1) if samples else np.zeros((2, 0))
    rows = seen.shape[1]
    if rows < 3:
        raise ValueError(f"tof_errors: {rows} usable rows (a laser fit and both side readings)")
    fits = []
    for x, y in zip(seen, read):
        design = np.column_stack([x, np.ones_like(x)])
        coef, *_ = np.linalg.lstsq(design, y, rcond=None)
        fits.append((float(coef[0]), float(coef[1]), float(np.std(y - design @ coef))))
    return {
        "gain": [f[0] for f in fits],
        "offset_mm": [f[1] for f in fits],
        "residual_mm": [f[2] for f in fits],
        "rows": rows,
    }


def tof_errors(
    csvs: Sequence[Path], layout: SideSensorLayout = LEGACY_SIDE_SENSORS
) -> Dict[str, Any]:
    """Each side ToF sensor's linear error against the scanner: over the rides' rows that
    ``tof_samples`` keeps, the least squares ``reading = gain x seen + offset``. The scanner's
    mount was fitted to agree with the ToF pair on average (LEGACY_SCANNER), so the offsets
    are relative to it; the gains (the range scale, and the front's against the rear's: an
    angle error growing with the distance) are the pair's own. ``{'gain': [front, rear],
    'offset_mm': [...], 'residual_mm': [...], 'rows': n}``."""
    return fit_tof_errors([tof_samples(csv, layout) for csv in csvs])
