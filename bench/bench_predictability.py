"""Benchmark of predictability against precision (issue: precise and predictable docking).

In one run, for both controller presets on the same conditions and noise seeds: the noise
floor of the docking distance per wall type (``agv-model noise-floor``'s estimate) and the
ratio default / legacy; on the same sweep of trials per wall type: success, p95 final
distance and angle errors (L: front error) and the median docking time, with the ratio of the
medians default / legacy.

    .venv/bin/python bench/bench_predictability.py [--conditions 200] [--repeats 10]
        [--trials 1000] [--seed 1] [--config FILE]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any, Dict, Optional

from model.noise_floor import NoiseFloorConfig, noise_floors, side_by_side
from nodes.common.names import CONTROLLERS, WALL_TYPES
from nodes.sim.settings import load_config
from nodes.sim.summary import summarise
from nodes.simrun.sweep import run_sweep, sample_sweep


def precision(config: Any, controller: str, trials: int, seed: int) -> Dict[str, Any]:
    """Per wall type, the sweep summary of one preset (success, p95 errors, median time)."""
    sets = sample_sweep(config, WALL_TYPES, trials, seed)
    results, seconds = run_sweep(config, sets, controller=controller)
    return {res.trials.wall: summarise([res], seconds) for res in results}


def main(argv: Optional[list] = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--conditions", type=int, default=NoiseFloorConfig().conditions)
    parser.add_argument("--repeats", type=int, default=NoiseFloorConfig().repeats)
    parser.add_argument("--trials", type=int, default=1000, help="sweep trials per wall type")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--config", type=Path, help="YAML overrides of config/agv.yaml")
    args = parser.parse_args(argv)
    config = load_config(args.config)
    start = time.perf_counter()
    floor = NoiseFloorConfig(args.conditions, args.repeats, args.seed)
    floors = noise_floors(WALL_TYPES, floor, CONTROLLERS, config)
    print(
        f"noise floor, {args.conditions} conditions x {args.repeats} noise seeds (the same for "
        "both presets) [mm]:"
    )
    print(side_by_side(floors, WALL_TYPES))
    print(f"\nsweep, {args.trials} trials per wall type, seed {args.seed}:")
    rows = {name: precision(config, name, args.trials, args.seed) for name in CONTROLLERS}
    head = f"{'preset':<9}{'wall':<10}{'docked':>8}{'coll.':>7}{'dist p95':>10}{'angle p95':>11}"
    print(head + f"{'front p95':>11}{'time p50':>10}")
    for name, by_wall in rows.items():
        for wall, row in by_wall.items():
            front = f"{'':>11}"
            if "front_error_mm" in row:  # (L only)
                front = f"{row['front_error_mm']['p95']:>9.2f}mm"
            print(
                f"{name:<9}{wall:<10}{100 * row['success_rate']:>7.1f}%{row['collisions']:>7d}"
                f"{row['distance_error_mm']['p95']:>8.2f}mm"
                f"{row['angle_error_rad']['p95']:>9.4f}rad"
                f"{front}{row['docking_time_s']['p50']:>9.2f}s"
            )
    for wall in WALL_TYPES:
        times = [rows[name][wall]["docking_time_s"]["p50"] for name in ("default", "legacy")]
        ratio = times[0] / times[1]
        print(f"median docking time default / legacy, {wall}: {ratio:.2f}")
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
