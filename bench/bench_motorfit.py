"""Benchmark of the wheel loops' online motor fit (WheelConfig.identify_motor).

Runs the same sampled trials of a profile whose motors are drawn per trial (by default
config/robots/vc200.yaml, which turns the fit on) with the fit on and off, in one process,
and prints each side's docked count, p95 final distance and angle, and the median wall time
of the runs with its ratio (the fit's cost). Run:

    .venv/bin/python bench/bench_motorfit.py [--config config/robots/vc200.yaml]
        [--wall straight] [--trials 300] [--seed 0] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path
from typing import Dict, List

import numpy as np

from nodes.sim.settings import AgvConfig, load_config
from nodes.simrun.sweep import run_sweep, sample_sweep

PROFILE = Path(__file__).resolve().parent.parent / "config" / "robots" / "vc200.yaml"


def with_fit(config: AgvConfig, on: bool) -> AgvConfig:
    """``config`` with both wheel loops' motor fit ``on`` or off."""
    wheels = config.wheels
    sides = {s: replace(getattr(wheels, s), identify_motor=on) for s in ("left", "right")}
    return replace(config, wheels=replace(wheels, **sides))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=PROFILE)
    parser.add_argument("--wall", default="straight", choices=["straight", "L"])
    parser.add_argument("--trials", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    config = load_config(args.config)
    if not (config.wheels.left.identify_motor or config.wheels.right.identify_motor):
        parser.error(f"--config {args.config}: its wheel loops do not fit their motors")
    trials = sample_sweep(config, [args.wall], args.trials, args.seed)
    times: Dict[bool, List[float]] = {True: [], False: []}
    lines: Dict[bool, str] = {}  # (the same at every repeat: seeded)
    for _ in range(args.repeats):
        for on in (False, True):  # (interleaved: the machine's load falls on both alike)
            start = time.perf_counter()
            (res,), _ = run_sweep(with_fit(config, on), trials, noise=True)
            times[on].append(time.perf_counter() - start)
            docked = np.array(res.outcome) == "docked"
            lines[on] = (
                f"{int(docked.sum())} / {args.trials} docked, "
                f"p95 {np.percentile(np.abs(res.distance_error_mm[docked]), 95):.2f} mm / "
                f"{np.percentile(np.abs(res.angle_error_rad[docked]), 95):.4f} rad"
            )
    for on in (False, True):
        median = statistics.median(times[on])
        print(f"fit {'on ' if on else 'off'}: {lines[on]}, median {median:.2f} s")
    ratio = statistics.median(times[True]) / statistics.median(times[False])
    print(f"fit on / off: {ratio:.3f} x the wall time ({args.repeats} repeats, {args.wall})")


if __name__ == "__main__":
    main()
