"""What retries buy: success and collisions without retries and with ``--max-retries 3``,
nominally and under the recoverable faults (bursty dropouts, spikes, a short sensor silence,
a wheel slip that passes), per wall type, on the same trials (one seed), with the nominal
precision and median docking time of both.

    .venv/bin/python bench/bench_retries.py [--trials 1000] [--seed 0] [--retries 3]
        [--config config/robots/vc200.yaml] [--nominal-only]

``--config``: a robot profile instead of the built-in robot (README "Retries": the calibrated
robots); ``--nominal-only``: the nominal rows alone.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any, Dict, List, Tuple

from nodes.sim.faults import FaultConfig
from nodes.sim.settings import AgvConfig, load_config
from nodes.simrun.job import SweepJob, run_job


def spiky(config: AgvConfig) -> AgvConfig:
    """Side readings that jump 20-80 mm in 10 % of samples (the default: 5-10 mm in 3 %)."""
    pololu = dataclasses.replace(
        config.sim.pololu, spike_probability=0.1, spike_min_mm=20.0, spike_max_mm=80.0
    )
    return dataclasses.replace(config, sim=dataclasses.replace(config.sim, pololu=pololu))


def with_fault(name: str) -> Any:
    def apply(config: AgvConfig) -> AgvConfig:
        sim = dataclasses.replace(config.sim, faults=(FaultConfig(name),))
        return dataclasses.replace(config, sim=sim)

    return apply


CONDITIONS: List[Tuple[str, Any]] = [
    ("nominal", lambda c: c),
    ("side-dropout-burst", with_fault("side-dropout-burst")),
    ("spikes 20-80 mm, 10 %", spiky),
    ("side-silent-short", with_fault("side-silent-short")),
    ("wheel-slip-burst", with_fault("wheel-slip-burst")),
]


def run(config: AgvConfig, wall: str, trials: int, seed: int, retries: int) -> Dict[str, Any]:
    job = SweepJob(config=config, wall=wall, trials=trials, seed=seed, max_retries=retries)
    return run_job(job)


def cell(summary: Dict[str, Any]) -> str:
    n = summary["trials"]
    return f"{100.0 * summary['docked'] / n:.1f} % ({summary['collisions']} coll.)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=1000, help="per wall type and cell")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--retries", type=int, default=3)
    parser.add_argument("--config", help="a robot profile (default: the built-in robot)")
    parser.add_argument("--nominal-only", action="store_true", help="no fault rows")
    args = parser.parse_args()
    base = load_config(Path(args.config)) if args.config else AgvConfig()
    conditions = CONDITIONS[:1] if args.nominal_only else CONDITIONS
    where = f", --config {args.config}" if args.config else ""
    print(f"{args.trials} trials per wall and cell, seed {args.seed}{where}")
    print("| condition | wall | docked, 0 retries | docked, " + f"{args.retries} retries |")
    print("|---|---|---|---|")
    nominal: Dict[Tuple[str, int], Dict[str, Any]] = {}
    for name, make in conditions:
        config = make(base)
        for wall in ("straight", "L"):
            none = run(config, wall, args.trials, args.seed, 0)
            some = run(config, wall, args.trials, args.seed, args.retries)
            print(f"| {name} | {wall} | {cell(none)} | {cell(some)} |", flush=True)
            if name == "nominal":
                nominal[(wall, 0)], nominal[(wall, args.retries)] = none, some
    print()
    print("nominal precision and time (docked trials):")
    for (wall, retries), s in nominal.items():
        time_ratio = s["docking_time_s"]["p50"] / nominal[(wall, 0)]["docking_time_s"]["p50"]
        front = f", front {s['front_error_mm']['p95']:.2f} mm" if "front_error_mm" in s else ""
        print(
            f"  {wall:8s} retries {retries}: p95 {s['distance_error_mm']['p95']:.2f} mm, "
            f"{s['angle_error_rad']['p95']:.4f} rad{front}; median time "
            f"{s['docking_time_s']['p50']:.2f} s ({time_ratio:.3f} x no retries); "
            f"retried {s['retries']['trials_retried']}"
        )


if __name__ == "__main__":
    main()
