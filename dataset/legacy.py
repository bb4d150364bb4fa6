"""The legacy robot's ride logs (CSV) -> trials-table rows and steps, like a trial bag.

Two forms (``../shared/data/legacy-robot``):

- ``rides_500_2/ride_N.csv``: key rows ``Full Time``, ``Full Distance`` [mm], ``Base Speed``
  [rad/s] (before or after the data), a header row without a name for its leading index
  column, then one row per control step (time is epoch seconds);
- ``rides_new_500/ride_N_base_speed_S_without_rosbag.csv``: header row first, time from the
  ride's start, footer rows ``Full Time`` and ``Full Distance``; the base speed is in the name.

``docking_distance`` is "Full Distance" (measured by the operator), ``docking_time`` is
"Full Time". A legacy ride ends when the legacy controller declares the robot docked.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from dataset import features as ft
from dataset.bagread import TrialData
from dataset.errors import SkipSource
from dataset.records import TrialRow
from dataset.runconfig import legacy_config

KEY_ROWS = {
    "Full Time": "full_time_s",
    "Full Distance": "full_distance_mm",
    "Base Speed": "base_speed",
}
COLUMNS = {  # CSV column -> steps-table column
    "time[s]": "time_s",
    "front[mm]": "front_mm",
    "rear[mm]": "rear_mm",
    "PID Align setpoint": "angle_setpoint_rad",
    "PID Distance setpoint": "distance_setpoint_mm",
    "angle[rad]": "angle_rad",
    "distance[mm]": "distance_mm",
    "rw_speed[rad/s]": "right_speed_rad_s",
    "lw_speeed[rad/s]": "left_speed_rad_s",
}
# The full header of the rides_500_2 form. Some logs carry a damaged header (its first names
# run together, e.g. "int,error[mm],..."); when a header ends like this one it is this one.
RIDES_500_2_HEADER = [
    "time[s]",
    "front[mm]",
    "rear[mm]",
    "PID Align setpoint",
    "PID Distance setpoint",
    "error[mm]",
    "angle[rad]",
    "distance[mm]",
    "rw_speed[rad/s]",
    "lw_speeed[rad/s]",
    "pozyx_x_1",
    "pozyx_y_1",
    "pozyx_rot_y_1",
    "pozyx_x_2",
    "pozyx_y_2",
    "pozyx_rot_2",
]
SPEED_IN_NAME = re.compile(r"base_speed_([0-9.]+)")
RIDE_NUMBER = re.compile(r"ride_(\d+)")


def _number(text: str) -> float:
    try:
        return float(text) if text.strip() else math.nan
    except ValueError:
        return math.nan


def _is_number(text: str) -> bool:
    return not math.isnan(_number(text))


def parse_ride_csv(path: Path) -> Dict[str, object]:
    """{'keys': {...}, 'columns': {steps column: array}} of a ride log."""
    keys: Dict[str, float] = {}
    header: Optional[List[str]] = None
    rows: List[List[str]] = []
    try:
        with open(path, newline="") as handle:
            for row in csv.reader(handle):
                if not row or not any(cell.strip() for cell in row):
                    continue
                if row[0] in KEY_ROWS:
                    keys[KEY_ROWS[row[0]]] = _number(row[1]) if len(row) > 1 else math.nan
                elif header is None and not _is_number(row[0]):
                    header = [cell.strip() for cell in row]
                elif header is not None:
                    rows.append(row)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SkipSource(f"not a readable ride log ({err})") from err
    if header is None:
        raise SkipSource("no header row: not a legacy ride log")
    if len(rows) >= 2 and len(rows[-1]) < max(len(r) for r in rows[:-1]):
        raise SkipSource(
            f"truncated: its last row has {len(rows[-1])} of {max(len(r) for r in rows)} fields"
        )
    return {"keys": keys, "columns": _columns(header, rows)}


# A ride's rows start after the script's start pause (about 2.2 s in rides_500_2, waiting on
# its first network prediction) and end at the stop, so they cover Full Time less that pause;
# rows covering much less than that are what is left of a cut log.
MISSING_TIME_S = 3.0
MISSING_SHARE = 0.2


def check_coverage(time_s: np.ndarray, full_time_s: float) -> None:
    """Refuse a log whose rows cover far less than its Full Time (a truncated file)."""
    finite = time_s[np.isfinite(time_s)]
    span = float(finite[-1] - finite[0]) if len(finite) else 0.0
    if full_time_s - span > MISSING_TIME_S + MISSING_SHARE * full_time_s:
        raise SkipSource(
            f"truncated: its rows cover {span:.2f} s of its Full Time {full_time_s:.2f} s"
        )


def repair_header(header: List[str]) -> List[str]:
    """The header without trailing empty cells; a damaged rides_500_2 header restored."""
    while header and not header[-1]:
        header = header[:-1]
    known = RIDES_500_2_HEADER
    tail = header[1:]
    if header != known and tail and len(header) <= len(known) and known[-len(tail) :] == tail:
        return list(known)
    return header


def _columns(header: List[str], rows: List[List[str]]) -> Dict[str, np.ndarray]:
    header = repair_header(header)
    width = len(header)
    values = []
    for row in rows:
        cells = row[1:] if len(row) == width + 1 else row  # unnamed leading index column
        values.append([_number(c) for c in cells[:width]] + [math.nan] * (width - len(cells)))
    table = np.array(values, dtype=float).reshape(len(values), width)
    return {COLUMNS[name]: table[:, i] for i, name in enumerate(header) if name in COLUMNS}


def read_ride(path: Path) -> TrialData:
    parsed = parse_ride_csv(path)
    keys: Dict[str, float] = parsed["keys"]  # type: ignore[assignment]
    cols: Dict[str, np.ndarray] = parsed["columns"]  # type: ignore[assignment]
    for need in ("front_mm", "rear_mm", "time_s"):
        if need not in cols:
            raise SkipSource(f"no {need} column")
    if len(cols["time_s"]) == 0:
        raise SkipSource("empty log: the robot never moved")
    for key in ("full_time_s", "full_distance_mm"):
        if not math.isfinite(keys.get(key, math.nan)):
            label = next(k for k, v in KEY_ROWS.items() if v == key)
            raise SkipSource(f"no {label!r} row")
    if keys["full_distance_mm"] <= 0:
        raise SkipSource("Full Distance is 0: the robot never moved")
    check_coverage(cols["time_s"], keys["full_time_s"])
    first = ft.first_valid(cols["front_mm"], cols["rear_mm"])
    if first is None:
        raise SkipSource("no row with valid front and rear readings")
    distance, angle = ft.initial_pose(cols["front_mm"][first], cols["rear_mm"][first])
    time = cols["time_s"]
    steps = dict(cols)
    steps["time_s"] = time - time[first]
    bag = path.with_suffix(".bag")
    if bag.is_file():  # the ride's laser scans: the side wall fitted to each (laser_rides)
        from dataset.laser_rides import laser_steps

        steps.update(laser_steps(bag, time))
    digest, config = legacy_config()
    row = TrialRow(
        trial_id=_ride_number(path),
        driver="legacy-robot",
        wall_type="straight",
        sensor="pololu",
        controller="legacy",
        config_hash=digest,
        noise_seed="",
        base_speed=_base_speed(path, keys),
        distance_setpoint=_setpoint(cols, first),
        front_setpoint=math.nan,
        distance_from_wall=distance,
        rotation_angle=angle,
        outcome="docked",
        docking_time=keys["full_time_s"],
        docking_distance=keys["full_distance_mm"],
        distance_source="measured",
        distance_error_mm=math.nan,
        angle_error_rad=math.nan,
        front_error_mm=math.nan,
        steps=len(time),
    )
    return TrialData(row, steps, config)


def _ride_number(path: Path) -> int:
    match = RIDE_NUMBER.search(path.name)
    return int(match.group(1)) if match else 0


def _base_speed(path: Path, keys: Dict[str, float]) -> float:
    if math.isfinite(keys.get("base_speed", math.nan)):
        return keys["base_speed"]
    match = SPEED_IN_NAME.search(path.name)
    if match is None:
        raise SkipSource("no 'Base Speed' row and no base_speed_S in the file name")
    return float(match.group(1).rstrip("."))


def _setpoint(cols: Dict[str, np.ndarray], first: int) -> float:
    values = cols.get("distance_setpoint_mm")
    if values is None or not np.isfinite(values[first]):
        raise SkipSource("no PID Distance setpoint column")
    return float(values[first])
