"""Do the real wheels' scatter turn the robot, and does a profile's speed noise scatter it as
much? (pipeline.wheel_turns)

1. The witness: on every ride with a bag (``rides_500_2``: laser scans), the heading change the
   scanner's wall fit sees over windows of 0.6 s (a scan to the first scan 0.6 s later, wheels
   moving throughout) is regressed on the turn the motors of PROFILE (default: the identified
   ones, ``config/robots/vc200-identified.yaml``) predict from the script's commands and on the
   turn the logged wheels make beyond it. Both coefficients near 1 (their standard errors
   printed): what the motors miss is real motion, not an encoder's error.
2. For each profile, over windows of 0.1 to 1.0 s: the turn the commands leave unexplained on
   the rides (sd), the one the profile's speed noise makes, their ratio and the turn gain
   (pipeline.wheel_turns.wheel_turns); and the time it took.

    .venv/bin/python bench/bench_wheel_turns.py [PROFILE ...]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import List, Tuple

import numpy as np

from dataset.laser_rides import laser_steps
from nodes.sim.settings import AgvConfig, load_config
from pipeline.rides import load_rides
from pipeline.script_commands import open_loop_batch, wheel_logs
from pipeline.wheel_turns import MOVING_RAD_S, headings, turn_rate, wheel_turns

ROOT = Path(__file__).resolve().parents[1]
RIDES = ROOT.parent / "shared" / "data" / "legacy-robot"
PROFILES = [ROOT / "config" / "robots" / f"vc200{s}.yaml" for s in ("", "-identified")]
WINDOWS_S = (0.1, 0.3, 0.6, 1.0)


def witness(config: AgvConfig, window_s: float = 0.6) -> Tuple[np.ndarray, np.ndarray, int]:
    """(coefficients, standard errors, windows) of the laser's heading change on the predicted
    and the missed turn, over the rides with scans."""
    rides, _ = load_rides([RIDES / "rides_500_2"])
    rides = [r for r in rides if Path(r.source).with_suffix(".bag").is_file()]
    logs = wheel_logs(rides, config)
    robot = config.sim.robot
    rows: List[Tuple[float, float, float]] = []
    for ride, log, model in zip(rides, logs, open_loop_batch(robot, logs)):
        laser = laser_steps(Path(ride.source).with_suffix(".bag"), log.time_s)
        angle = laser["laser_angle_rad"]
        fresh = laser["laser_fit_ok"] & np.concatenate([[True], np.diff(angle) != 0])
        scans = np.flatnonzero(fresh)
        t = log.time_s
        predicted = headings(t, turn_rate(model, robot))
        missed = headings(t, turn_rate(log.speed_rad_s - model, robot))
        moving = (np.abs(log.speed_rad_s) > MOVING_RAD_S).any(axis=1)
        later = np.searchsorted(t[scans], t[scans] + window_s)
        for i, j in zip(scans, later):
            if j >= len(scans) or not moving[i : scans[j] + 1].all():
                continue
            k = scans[j]
            rows.append((angle[k] - angle[i], predicted[k] - predicted[i], missed[k] - missed[i]))
    d = np.array(rows)
    design = d[:, 1:]
    coef, *_ = np.linalg.lstsq(design, d[:, 0], rcond=None)
    residual = d[:, 0] - design @ coef
    cov = np.linalg.inv(design.T @ design) * residual.var()
    return coef, np.sqrt(np.diag(cov)), len(d)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("profiles", nargs="*", type=Path, default=PROFILES)
    args = parser.parse_args()
    if not (RIDES / "rides_500_2").is_dir():
        print(f"no shared rides in {RIDES}")
        return 1
    coef, se, n = witness(load_config(ROOT / "config" / "robots" / "vc200-identified.yaml"))
    print(
        f"laser heading change over 0.6 s ({n} windows) = {coef[0]:.3f} (+- {se[0]:.3f}) x the "
        f"identified motors' predicted turn + {coef[1]:.3f} (+- {se[1]:.3f}) x the turn they miss"
    )
    rides, _ = load_rides([RIDES / "rides_500_2", RIDES / "rides_new_500"])
    for path in args.profiles:
        config = load_config(path)
        logs = wheel_logs(rides, config)
        times = []
        for window in WINDOWS_S:
            started = time.perf_counter()
            turns = wheel_turns(config.sim.robot, logs, window)
            times.append(time.perf_counter() - started)
            assert turns is not None
            print(
                f"{path.name}: {window:g} s: unexplained {turns['real_unexplained_rad']:.4f} rad, "
                f"speed noise {turns['simulated_rad']:.4f} rad (ratio {turns['ratio']}), "
                f"turn gain {turns['turn_gain']:.3f}, {turns['windows']} windows"
            )
        print(f"{path.name}: median {statistics.median(times):.2f} s per call ({len(logs)} logs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
