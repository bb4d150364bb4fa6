"""Precision against predictability across stop-rule and estimator settings (issue: precise and
predictable docking).

For each setting of the default preset (and the legacy preset as a reference) on the same
conditions: the straight-wall noise floor of the docking distance, the p95 final distance and
angle errors and the median docking time of one sweep, printed as a table and drawn as a
figure (noise floor against p95 distance error, one point per setting).

    .venv/bin/python bench/bench_tradeoff.py [--conditions 100] [--repeats 10] [--trials 500]
        [-o tradeoff.png]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any, Dict, List, Tuple

from model.noise_floor import NoiseFloorConfig, noise_floor
from nodes.sim.settings import AgvConfig, config_from_mapping
from nodes.sim.summary import summarise
from nodes.simrun.sweep import run_sweep, sample_sweep

# (label, overrides of controllers.default): the stop rule's tolerances and settle time, the
# estimator's correction times, the approach's capture time
SETTINGS: List[Tuple[str, Dict[str, Any]]] = [
    ("shipped: ±2 mm, ±0.005 rad, settle 0.2 s", {}),
    ("settle 0", {"stop": {"settle_time_s": 0.0}}),
    ("±3 mm, settle 0", {"stop": {"distance_tolerance_mm": 3.0, "settle_time_s": 0.0}}),
    (
        "±3 mm, ±0.008 rad, settle 0",
        {"stop": {"distance_tolerance_mm": 3.0, "angle_tolerance_rad": 0.008, "settle_time_s": 0}},
    ),
    (
        "±4 mm, ±0.01 rad, settle 0",
        {"stop": {"distance_tolerance_mm": 4.0, "angle_tolerance_rad": 0.01, "settle_time_s": 0}},
    ),
    ("distance estimator 1.0 s", {"estimator": {"distance_estimator_time_s": 1.0}}),
    (
        "estimators 1.0 / 0.5 s",
        {"estimator": {"estimator_time_s": 1.0, "distance_estimator_time_s": 0.5}},
    ),
    ("capture 0.6 s", {"steering": {"capture_time_s": 0.6}}),
    ("capture 2.0 s", {"steering": {"capture_time_s": 2.0}}),
]


def measure(config: AgvConfig, controller: str, args: argparse.Namespace) -> Dict[str, float]:
    floor = noise_floor(
        ["straight"], NoiseFloorConfig(args.conditions, args.repeats, args.seed), controller, config
    )["straight"]["floor_mm"]
    sets = sample_sweep(config, ["straight"], args.trials, args.seed)
    summary = summarise(*run_sweep(config, sets, controller=controller))
    return {
        "floor_mm": float(floor),
        "docked": summary["success_rate"],
        "distance_p95_mm": summary["distance_error_mm"]["p95"],
        "angle_p95_rad": summary["angle_error_rad"]["p95"],
        "time_p50_s": summary["docking_time_s"]["p50"],
    }


def draw(rows: List[Tuple[str, Dict[str, float]]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    for label, row in rows:
        legacy = label.startswith("legacy")
        ax.scatter(row["distance_p95_mm"], row["floor_mm"], marker="s" if legacy else "o", zorder=3)
        ax.annotate(
            label,
            (row["distance_p95_mm"], row["floor_mm"]),
            fontsize=7,
            xytext=(4, 3),
            textcoords="offset points",
        )
    ax.axvline(5.0, color="tab:red", lw=0.8, ls="--", label="precision target p95 ≤ 5 mm")
    ax.set_xscale("log")
    from matplotlib.ticker import FormatStrFormatter

    ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.xaxis.set_minor_formatter(FormatStrFormatter("%g"))
    ax.set_xlabel("p95 final |distance error| [mm] (straight wall)")
    ax.set_ylabel("noise floor of the docking distance [mm] (straight wall)")
    ax.set_title("Precision against predictability (lower left is better)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--conditions", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--trials", type=int, default=500, help="sweep trials (straight wall)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("-o", "--out", type=Path, default=Path("tradeoff.png"))
    args = parser.parse_args()
    start = time.perf_counter()
    rows = []
    for label, overrides in SETTINGS:
        config = config_from_mapping({"controllers": {"default": overrides}})
        rows.append((label, measure(config, "default", args)))
    rows.append(("legacy preset", measure(AgvConfig(), "legacy", args)))
    print(f"{'setting':<44}{'floor':>9}{'dist p95':>10}{'angle p95':>11}{'time p50':>10}")
    for label, row in rows:
        print(
            f"{label:<44}{row['floor_mm']:>7.1f}mm{row['distance_p95_mm']:>8.2f}mm"
            f"{row['angle_p95_rad']:>9.4f}rad{row['time_p50_s']:>9.2f}s"
        )
    draw(rows, args.out)
    print(f"wrote {args.out} ({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
