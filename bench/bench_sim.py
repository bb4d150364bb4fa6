"""Benchmark of the headless core (issue: docking core and batched simulator).

Prints, for the same sampled trials, the default and the legacy controller side by side
(success, final errors from the true pose, docking time and its ratio to legacy), and the
headless throughput at batch N (>= 1000) beside N = 1. Run:

    .venv/bin/python bench/bench_sim.py [--trials 1000] [--seed 1] [--repeats 3]
        [--throughput-trials 10000] [--batches 1000 4000]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any, Dict, Sequence

import numpy as np

from nodes.common.names import CONTROLLERS, WALL_TYPES
from nodes.sim.engine import Engine
from nodes.sim.settings import AgvConfig
from nodes.sim.summary import summarise
from nodes.simrun.sweep import run_sweep, sample_sweep


def compare(config: AgvConfig, trials: int, seed: int) -> Dict[str, Any]:
    table: Dict[str, Any] = {}
    for wall in WALL_TYPES:
        sets = sample_sweep(config, [wall], trials, seed)
        row = {}
        for name in CONTROLLERS:
            results, seconds = run_sweep(config, sets, name)
            row[name] = summarise(results, seconds)
        row["time_ratio_default_over_legacy"] = (
            row["default"]["docking_time_s"]["p50"] / row["legacy"]["docking_time_s"]["p50"]
        )
        table[wall] = row
    return table


def throughput(
    config: AgvConfig, trials: int, batches: Sequence[int], seed: int, repeats: int
) -> Dict[str, Any]:
    """Straight-wall trials per second of wall time for each batch size (medians of
    ``repeats``), beside the same engine running trials one at a time (N = 1)."""
    sets = sample_sweep(config, ["straight"], trials, seed)
    rates: Dict[str, float] = {}
    for batch in batches:
        runs = []
        for _ in range(repeats):
            _, seconds = run_sweep(config, sets, batch=batch)
            runs.append(trials / seconds)
        rates[str(batch)] = statistics.median(runs)
    engine = Engine(config.sim, config.default_controller, config.wheels)
    singles = min(20, trials)
    single_rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for i in range(singles):
            engine.run(sets[0].subset(np.array([i])))
        single_rates.append(singles / (time.perf_counter() - start))
    single = statistics.median(single_rates)
    return {
        "trials": trials,
        "trials_per_second_by_batch": rates,
        "single_trials_per_second": single,
        "speedup_by_batch": {k: v / single for k, v in rates.items()},
        "repeats": repeats,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--throughput-trials",
        type=int,
        default=10000,
        help="straight-wall trials of the throughput run (default: 10000)",
    )
    parser.add_argument(
        "--batches",
        type=int,
        nargs="+",
        default=[1000, 4000],
        help="batch sizes of the throughput run (default: 1000 4000)",
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    config = AgvConfig()
    report = {
        "controllers": compare(config, args.trials, args.seed),
        "throughput": throughput(
            config, args.throughput_trials, args.batches, args.seed, args.repeats
        ),
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(
        f"{'':28s}{'straight default':>18s}{'straight legacy':>18s}"
        f"{'L default':>14s}{'L legacy':>14s}"
    )
    rows = [
        ("success rate", lambda s: f"{100 * s['success_rate']:.1f} %"),
        ("collisions", lambda s: str(s["collisions"])),
        ("|distance err| p95 [mm]", lambda s: f"{s['distance_error_mm']['p95']:.2f}"),
        ("|angle err| p95 [rad]", lambda s: f"{s['angle_error_rad']['p95']:.4f}"),
        (
            "|front err| p95 [mm]",
            lambda s: f"{s.get('front_error_mm', {}).get('p95', float('nan')):.2f}",
        ),
        ("docking time p50 [s]", lambda s: f"{s['docking_time_s']['p50']:.2f}"),
        ("docking distance p50 [mm]", lambda s: f"{s['docking_distance_mm']['p50']:.0f}"),
    ]
    c = report["controllers"]
    for label, cell in rows:
        cells = [cell(c[w][k]) for w in WALL_TYPES for k in CONTROLLERS]
        print(f"{label:28s}{cells[0]:>18s}{cells[1]:>18s}{cells[2]:>14s}{cells[3]:>14s}")
    for w in WALL_TYPES:
        print(
            f"median docking time default / legacy ({w}): "
            f"{c[w]['time_ratio_default_over_legacy']:.3f}"
        )
    t = report["throughput"]
    for batch, rate in t["trials_per_second_by_batch"].items():
        print(
            f"throughput, {t['trials']} straight-wall trials, batch {batch}: {rate:.0f} trials/s "
            f"(x{t['speedup_by_batch'][batch]:.0f} over N = 1)"
        )
    print(
        f"throughput, N = 1 (one trial at a time): {t['single_trials_per_second']:.1f} trials/s "
        f"(medians of {t['repeats']})"
    )


if __name__ == "__main__":
    main()
