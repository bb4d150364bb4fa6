"""A legacy ride's laser scans beside its CSV rows: the side wall fitted to each scan
(nodes.control.laser, the legacy robot's scanner and mount), matched to the rows.

A ride ``ride_N.csv`` may have ``ride_N.bag`` beside it with topic ``laser_scan`` (one
message per control step in ``rides_500_2``). Row i gets scan i when the counts agree, else
the scan whose record time is nearest the row's time (the CSV's ``time`` column and the bag's
record times are both the robot's wall clock).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, Tuple

import numpy as np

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
