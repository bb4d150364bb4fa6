"""Laser against ToF on real rides: the side wall fitted to each recorded scan
(nodes.control.laser) beside the legacy script's own ToF distance and angle, per step.

For every ``ride_N.csv`` with a ``ride_N.bag`` beside it (topic ``laser_scan``): each CSV row
gets the scan recorded with it (by order when the counts agree, else the scan whose record
time is nearest the row's time). One scanner mount pose (x, y, yaw in the robot frame) is then
estimated from all rides together (yaw: the median angle difference; x, y: least squares of
the distance difference on sin/cos of the angle), and the script prints, over all rows with a
valid fit and valid ToF readings: median and p95 of |laser - ToF| distance and angle, and the
noise of each estimate around its smooth course (``noise``: from the second differences of
its new values, robustly), the median over rides. Last, each side ToF sensor's linear
error against the scanner's wall (dataset.laser_rides.tof_errors: reading = gain x range +
offset, on the rows within 0.15 rad of parallel) with its jackknife over the rides, the
angle the pair then reads beside a parallel wall at 250 / 500 / 850 mm, and the lines a
profile takes them in (``sim.pololu``).

    .venv/bin/python bench/bench_laser_rides.py [FOLDER ...]   # default: the shared rides
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

from dataset.laser_rides import TOF_MAX_ANGLE_RAD, fit_tof_errors, match, read_scans, tof_samples
from dataset.legacy import parse_ride_csv
from nodes.control.geometry import SideSensorLayout, get_angle, sensor_ranges
from nodes.control.laser import LaserFitConfig, fit_side_wall, sector_candidates

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "legacy-robot" / "rides_500_2"


def ride_rows(csv: Path, cfg: LaserFitConfig) -> Dict[str, np.ndarray]:
    cols = parse_ride_csv(csv)["columns"]
    assert isinstance(cols, dict)
    times, scans = read_scans(csv.with_suffix(".bag"))
    fit = fit_side_wall(scans, cfg)
    index = match(cols["time_s"], times)
    valid_tof = (cols["front_mm"] > 0) & (cols["rear_mm"] > 0) & np.isfinite(cols["distance_mm"])
    # the scanner itself: distinct scans (a scan repeats until the next one comes), the
    # beams' scatter about the fitted wall, and the invalid share of the side sector's beams
    distinct = np.concatenate([[True], np.any(scans[1:] != scans[:-1], axis=1)])
    _, candidates = sector_candidates(scans, cfg, np.pi / 2, cfg.side_sector_rad, np.inf)
    return {
        "laser_distance": fit.distance_mm[index],
        "laser_angle": fit.angle_rad[index],
        "ok": fit.ok[index] & valid_tof,
        "tof_distance": cols["distance_mm"],
        "tof_angle": cols["angle_rad"],
        "scan_rate_hz": np.array([distinct.sum() / max(times[-1] - times[0], 1e-9)]),
        "residual_mm": fit.residual_mm[distinct],
        "invalid_share": np.array([1.0 - candidates.mean()]),
    }


def noise(values: np.ndarray) -> float:
    """Noise of a trace around its smooth course: from the second differences of its new
    values (a smooth trend cancels in them; white noise of sigma gives sigma * sqrt(6)),
    robustly (1.4826 x their median absolute deviation)."""
    new = values[np.concatenate([[True], np.diff(values) != 0])]
    if len(new) < 9:
        return float("nan")
    second = new[2:] - 2.0 * new[1:-1] + new[:-2]
    mad = np.median(np.abs(second - np.median(second)))
    return float(1.4826 * mad / np.sqrt(6.0))


def plot_rides(
    rides: Dict[str, Dict[str, np.ndarray]], mount: np.ndarray, yaw: float, out: Path
) -> None:
    """One figure per ride: distance and angle per step, laser (with the estimated mount)
    against ToF."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    for name, r in rides.items():
        angle = r["laser_angle"] - yaw
        distance = r["laser_distance"] + mount[0] * np.sin(angle) + mount[1] * np.cos(angle)
        steps = np.arange(len(angle))
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        top.plot(steps, r["tof_distance"], lw=0.8, label="ToF (legacy script)")
        top.plot(steps, distance, lw=0.8, label="laser fit")
        top.set_ylabel("distance [mm]")
        top.legend(loc="best", fontsize=8)
        bottom.plot(steps, r["tof_angle"], lw=0.8, label="ToF")
        bottom.plot(steps, angle, lw=0.8, label="laser fit")
        bottom.set_ylabel("angle [rad]")
        bottom.set_xlabel("control step (CSV row)")
        top.set_title(f"{name}: side wall from the laser and from the ToF pair")
        fig.tight_layout()
        fig.savefig(out / f"{Path(name).stem}_laser.png", dpi=110)
        plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="*", type=Path, default=[DEFAULT])
    parser.add_argument("--figures", type=Path, help="write one PNG per ride into this folder")
    args = parser.parse_args()
    csvs = sorted(
        c for f in args.folders for c in f.glob("*.csv") if c.with_suffix(".bag").is_file()
    )
    if not csvs:
        print("no ride CSV with a bag beside it in " + ", ".join(map(str, args.folders)))
        return 1
    base = LaserFitConfig(mount_x_mm=0.0, mount_y_mm=0.0, mount_yaw_rad=0.0)
    rides = {c.name: ride_rows(c, base) for c in csvs}
    ok = np.concatenate([r["ok"] for r in rides.values()])

    def joined(name: str) -> np.ndarray:
        return np.concatenate([r[name] for r in rides.values()])[ok]

    ls, la, td, ta = (
        joined(k) for k in ("laser_distance", "laser_angle", "tof_distance", "tof_angle")
    )
    yaw = float(np.median(la - ta))
    angle = la - yaw
    design = np.column_stack([np.sin(angle), np.cos(angle)])
    (mx, my), *_ = np.linalg.lstsq(design, td - ls, rcond=None)
    print(f"{len(csvs)} rides, {int(ok.sum())} of {len(ok)} rows with a laser fit and ToF readings")
    print(f"mount estimated from them: x {mx:.1f} mm, y {my:.1f} mm, yaw {yaw:.4f} rad")
    dd = np.abs(ls + design @ np.array([mx, my]) - td)
    da = np.abs(angle - ta)
    print(
        f"|laser - ToF| distance: median {np.median(dd):.1f} mm, p95 {np.quantile(dd, 0.95):.1f} mm"
    )
    p95 = np.quantile(da, 0.95)
    print(f"|laser - ToF| angle:    median {np.median(da):.4f} rad, p95 {p95:.4f} rad")
    sigmas: List[Tuple[float, float, float, float]] = []
    for r in rides.values():
        m = r["ok"]
        sigmas.append(
            (
                noise(r["laser_distance"][m]),
                noise(r["tof_distance"][m]),
                noise(r["laser_angle"][m]),
                noise(r["tof_angle"][m]),
            )
        )
    if args.figures is not None:
        plot_rides(rides, np.array([mx, my]), yaw, args.figures)
    rate = np.median([r["scan_rate_hz"][0] for r in rides.values()])
    residual = np.nanmedian(np.concatenate([r["residual_mm"] for r in rides.values()]))
    invalid = np.median([r["invalid_share"][0] for r in rides.values()])
    print(
        f"scanner: {rate:.2f} distinct scans per second, beams {residual:.2f} mm RMS about the "
        f"fitted side wall, {100 * invalid:.1f} % of the side sector's beams invalid (medians)"
    )
    s = np.nanmedian(np.array(sigmas), axis=0)
    print("noise around a smoothed trace (median over rides of the robust sigma):")
    print(f"  distance: laser {s[0]:.2f} mm, ToF {s[1]:.2f} mm")
    print(f"  angle:    laser {s[2]:.4f} rad, ToF {s[3]:.4f} rad (laser / ToF {s[2] / s[3]:.2f})")
    print_tof_errors(csvs)
    return 0


def print_tof_errors(csvs: List[Path]) -> None:
    """Each side sensor's range error against the scanner (dataset.laser_rides.tof_errors),
    with its jackknife over the rides, the angle error it makes and the profile's lines."""
    samples = [tof_samples(csv) for csv in csvs]  # each ride's bag read once
    found = fit_tof_errors(samples)
    n = len(csvs)
    drop_one = np.array([fit_tof_errors(samples[:k] + samples[k + 1 :])["gain"] for k in range(n)])
    spread = np.sqrt((n - 1) / n * ((drop_one - drop_one.mean(axis=0)) ** 2).sum(axis=0))
    differences = drop_one[:, 1] - drop_one[:, 0]
    difference_sd = np.sqrt((n - 1) / n * ((differences - differences.mean()) ** 2).sum())
    (gf, gr), (of, orr) = found["gain"], found["offset_mm"]
    print(f"side ToF against the scanner ({found['rows']} rows within {TOF_MAX_ANGLE_RAD} rad):")
    for name, g, o, sd, res in zip(
        ("front", "rear"), found["gain"], found["offset_mm"], spread, found["residual_mm"]
    ):
        print(
            f"  {name} reads {g:.4f} (+- {sd:.4f}) x range + {o:.1f} mm, {res:.1f} mm RMS about it"
        )
    print(
        f"  rear gain less front gain: {gr - gf:.4f} +- {difference_sd:.4f} (jackknife over rides)"
    )
    layout = SideSensorLayout()
    for distance in (250.0, 500.0, 850.0):
        front, rear = sensor_ranges(np.array(distance), np.array(0.0), layout)
        read = get_angle((gr * rear + orr) - (gf * front + of), layout.spacing_mm)
        print(f"  parallel at {distance:.0f} mm the pair reads {float(read):+.4f} rad")
    print("  as a profile (sim.pololu, sensors 0..3; 2 front side, 3 rear side):")
    print(f"    gain: [1.0, 1.0, {gf:.4f}, {gr:.4f}]")
    print(f"    offset_mm: [0.0, 0.0, {of:.2f}, {orr:.2f}]")


if __name__ == "__main__":
    sys.exit(main())
