"""Worlds x sensor sources: where the laser docks and the ToF pair does not, and what the
laser costs.

Table: for each world (ideal straight wall and L corner, a doorway, an uneven wall, a box
against the wall, clutter, L corners of 85 and 95 degrees; README "Worlds") and each source
(pololu, laser, fused), ``--trials`` noisy trials (the same ones per world: one seed), the
default controller: docked share, collisions, p95 of |final distance error| and |angle error|
(from the true pose; the wall's mean line for the uneven one), p95 |front error| at a corner,
and how the others ended.

Throughput: the headless ``--wall both`` sweep with ``--sensor laser`` against the same
sweep with ``--sensor pololu``, in this run, with 1 and with ``--jobs`` processes (medians of
``--repeats``).

    .venv/bin/python bench/bench_laser_worlds.py [--trials 1000] [--seed 0] [--jobs 2]
        [--throughput-trials 2000] [--repeats 3] [--skip-table] [--figures DIR]

``--figures DIR`` also draws each world (docs/worlds/*.png in the README).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path
from typing import Any, Dict, List, Tuple

from nodes.common.names import SOURCES
from nodes.sim.settings import AgvConfig, world_config
from nodes.sim.summary import summarise
from nodes.simrun.sweep import RecordOptions, run_sweep, sample_sweep

# (label, world preset, wall type)
CELLS: List[Tuple[str, str, str]] = [
    ("ideal straight", "ideal", "straight"),
    ("ideal L", "ideal", "L"),
    ("gap (0.9 m doorway)", "gap", "straight"),
    ("uneven (20 mm steps)", "uneven", "straight"),
    ("box (60 mm deep)", "box", "straight"),
    ("clutter", "clutter", "straight"),
    ("L at 85 deg", "corner-85", "L"),
    ("L at 95 deg", "corner-95", "L"),
]
TABLE_SOURCES = ("pololu", "laser", "fused")


def cell(world: str, wall: str, source: str, trials: int, seed: int, jobs: int) -> Dict[str, Any]:
    config = world_config(AgvConfig(), world)
    sets = sample_sweep(config, [wall], trials, seed)
    results, seconds = run_sweep(config, sets, sensor=source, recording=RecordOptions(jobs=jobs))
    return summarise(results, seconds)


def table(trials: int, seed: int, jobs: int) -> List[str]:
    lines = [
        "| world | sensor | docked % | collisions | p95 distance mm | p95 angle rad | "
        "p95 front mm | other outcomes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, world, wall in CELLS:
        for source in TABLE_SOURCES:
            s = cell(world, wall, source, trials, seed, jobs)
            others = {k: v for k, v in s["outcomes"].items() if k != "docked"}
            front = s.get("front_error_mm", {}).get("p95") if wall == "L" else None
            lines.append(
                f"| {label} | {source} | {100 * s['success_rate']:.1f} | {s['collisions']} | "
                f"{s['distance_error_mm']['p95']:.2f} | {s['angle_error_rad']['p95']:.4f} | "
                f"{'' if front is None else f'{front:.2f}'} | "
                f"{', '.join(f'{k} {v}' for k, v in sorted(others.items())) or '-'} |"
            )
            print(lines[-1], flush=True)
    return lines


def throughput(trials: int, seed: int, jobs: int, repeats: int) -> List[str]:
    config = AgvConfig()
    sets = sample_sweep(config, ["straight", "L"], trials, seed)
    rates: Dict[Tuple[str, int], float] = {}
    for n_jobs in sorted({1, jobs}):
        for source in ("pololu", "laser"):
            runs = []
            for _ in range(repeats):
                _, seconds = run_sweep(
                    config, sets, sensor=source, recording=RecordOptions(jobs=n_jobs)
                )
                runs.append(2 * trials / seconds)
            rates[(source, n_jobs)] = statistics.median(runs)
    lines = [
        f"throughput, --wall both, {trials} trials per wall, median of {repeats}:",
        "| processes | pololu trials/s | laser trials/s | laser / pololu |",
        "|---|---|---|---|",
    ]
    for n_jobs in sorted({1, jobs}):
        p, laser = rates[("pololu", n_jobs)], rates[("laser", n_jobs)]
        lines.append(f"| {n_jobs} | {p:.0f} | {laser:.0f} | {laser / p:.2f} |")
    return lines


def draw_worlds(folder: Path) -> None:
    from pipeline.worlds import world_figure

    folder.mkdir(parents=True, exist_ok=True)
    for _, world, wall in CELLS:
        name = f"{world}-{wall}" if world == "ideal" else world
        world_figure(world_config(AgvConfig(), world).sim, wall, name, folder / f"{name}.png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=1000, help="trials per cell")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2, help="processes")
    parser.add_argument("--throughput-trials", type=int, default=2000, help="per wall type")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-table", action="store_true")
    parser.add_argument("--figures", type=Path, help="draw each world into this folder")
    args = parser.parse_args()
    assert set(TABLE_SOURCES) <= set(SOURCES)
    if args.figures is not None:
        draw_worlds(args.figures)
    out: List[str] = []
    if not args.skip_table:
        out += table(args.trials, args.seed, args.jobs) + [""]
    out += throughput(args.throughput_trials, args.seed, args.jobs, args.repeats)
    print("\n".join(out))


if __name__ == "__main__":
    main()
