"""How long does ``agv-sim identify``'s least squares take, with the finite differences of each
Jacobian stepped in one open-loop batch (``pipeline.calibrate.identify`` hands least_squares a
``workers`` map that runs them together: ``pipeline.script_commands.open_loop_many``) against
scipy's own step-by-step differences (the baseline, measured in the same run)? Both fit the
shared rides' wheel logs from the built-in motors and every IDENTIFY_STARTS start; the bench
checks that they end at the same fit and prints each one's median wall time and the ratio.

    .venv/bin/python bench/bench_identify.py [--repeats 3] [--logs 12]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple

import scipy.optimize  # type: ignore[import-untyped]

import pipeline.calibrate as calibrate
from nodes.sim.settings import AgvConfig
from pipeline.rides import in_campaign_order, load_rides
from pipeline.script_commands import WheelLog, wheel_logs

RIDES = Path(__file__).resolve().parents[2] / "shared" / "data" / "legacy-robot" / "rides_500_2"


def step_by_step(batched: Callable[..., Any]) -> Callable[..., Any]:
    """least_squares without identify's ``workers`` map: scipy steps each difference alone."""

    def plain(*args: Any, **kwargs: Any) -> Any:
        kwargs.pop("workers", None)
        return batched(*args, **kwargs)

    return plain


def timed(config: AgvConfig, logs: List[WheelLog]) -> Tuple[float, calibrate.Identified]:
    started = time.perf_counter()
    found = calibrate.identify(config, logs)
    return time.perf_counter() - started, found


def main(argv: List[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs of each (median)")
    parser.add_argument("--logs", type=int, default=12, help="how many wheel logs to fit")
    args = parser.parse_args(argv)
    config = AgvConfig()
    rides, _ = load_rides([RIDES])
    logs = wheel_logs(in_campaign_order(rides), config)[: args.logs]
    print(f"identify on {len(logs)} wheel logs, {len(calibrate.IDENTIFY_STARTS) + 1} starts")
    batched_fit = scipy.optimize.least_squares
    times: Dict[str, List[float]] = {"batched": [], "step by step": []}
    fits: Dict[str, calibrate.Identified] = {}
    for _ in range(args.repeats):
        for name in times:
            scipy.optimize.least_squares = (
                batched_fit if name == "batched" else step_by_step(batched_fit)
            )
            try:
                seconds, fits[name] = timed(config, logs)
            finally:
                scipy.optimize.least_squares = batched_fit
            times[name].append(seconds)
            print(f"  {name}: {seconds:.1f} s", flush=True)
    if fits["batched"] != fits["step by step"]:
        print("the two fits differ", file=sys.stderr)
        return 1
    medians = {name: statistics.median(t) for name, t in times.items()}
    for name, median in medians.items():
        print(f"{name:>13}: median {median:.1f} s over {args.repeats}")
    print(f"step by step / batched: {medians['step by step'] / medians['batched']:.2f} x")
    best = min(s["rms_rad_s"] for s in fits["batched"].starts)
    print(f"same fit: yes (miss {best:.4f} rad/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
