"""Precision against predictability across landing and stop-rule settings (issue: precise and
predictable docking).

For each setting of the default preset (the previous default and the legacy preset as
references) on the same conditions: the straight-wall noise floor of the docking distance,
the p95 final distance and angle errors and the median docking time of one sweep, printed as a
table and drawn as a figure (noise floor against the p95 distance error and against the p95
angle error, one numbered point per setting; the star is the shipped setting).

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

# (label, overrides of controllers.default): the landing time, the stop rule's tolerances and
# settle time, and the controller the landing replaced (the previous default)
PREVIOUS_DEFAULT: Dict[str, Any] = {
    "align_pid": {"kp": 3.0, "ki": 0.5},
    "estimator": {
        "estimator_time_s": 3.5,
        "distance_estimator_time_s": 2.5,
        "startup_averaging": False,
        "angle_from_distance_gain": 0.0,
        "pair_distance": False,
    },
    "stop": {"landing_time_s": 0.0, "angle_tolerance_rad": 0.005},
}
SETTINGS: List[Tuple[str, Dict[str, Any]]] = [
    ("shipped: landing 6 s, ±2 mm, ±0.012 rad", {}),
    ("no landing (first settle)", {"stop": {"landing_time_s": 0.0}}),
    ("landing 4 s", {"stop": {"landing_time_s": 4.0}}),
    ("landing 8 s", {"stop": {"landing_time_s": 8.0}}),
    ("±0.005 rad", {"stop": {"angle_tolerance_rad": 0.005}}),
    ("±0.008 rad", {"stop": {"angle_tolerance_rad": 0.008}}),
    ("±0.016 rad", {"stop": {"angle_tolerance_rad": 0.016}}),
    ("±4 mm", {"stop": {"distance_tolerance_mm": 4.0}}),
    ("settle 0", {"stop": {"settle_time_s": 0.0}}),
    ("previous default (no landing, ±0.005 rad)", PREVIOUS_DEFAULT),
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
    """Two panels (p95 distance and angle error against the noise floor), log axes, one
    numbered point per setting with the numbers explained in the legend below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter

    fig, axes = plt.subplots(1, 2, figsize=(11, 6.5))
    panels = (
        ("distance_p95_mm", 5.0, "p95 final |distance error| [mm]", "target ≤ 5 mm"),
        ("angle_p95_rad", 0.01, "p95 final |angle error| [rad]", "target ≤ 0.01 rad"),
    )
    for ax, (key, target, xlabel, target_label) in zip(axes, panels):
        for number, (label, row) in enumerate(rows, 1):
            shipped, legacy = label.startswith("shipped"), label.startswith("legacy")
            marker = "*" if shipped else "s" if legacy else "o"
            ax.scatter(
                row[key],
                row["floor_mm"],
                marker=marker,
                s=220 if shipped else 40,
                zorder=3,
                label=f"{number}: {label}",
            )
            ax.annotate(
                str(number),
                (row[key], row["floor_mm"]),
                fontsize=8,
                xytext=(5, 3),
                textcoords="offset points",
            )
        ax.axvline(target, color="tab:red", lw=0.8, ls="--")
        ax.text(target, ax.get_ylim()[1], f" {target_label}", color="tab:red", fontsize=8, va="top")
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(FormatStrFormatter("%g"))
            # minor labels where they fit: not between the angle panel's crowded decades
            minor = "" if axis is ax.xaxis and key == "angle_p95_rad" else "%g"
            axis.set_minor_formatter(FormatStrFormatter(minor))
        ax.tick_params(axis="both", which="minor", labelsize=7)
        ax.set_xlabel(f"{xlabel} (straight wall)")
        ax.set_ylabel("noise floor of the docking distance [mm] (straight wall)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("Precision against predictability (lower left is better; ★ shipped)")
    fig.tight_layout(rect=(0, 0.14, 1, 0.96))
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
