"""The figures of ``agv-sim calibrate``'s report (``ROBOT.report/``): the fitted profile's
replays beside the real rides.

- ``distance.png``, ``angle.png``: each ride's logged distance and angle over time (black)
  and its replays under the profile (one thin line per repeat), the stop band shaded;
- ``wheels.png``: the mean wheel speed over time, real against replayed, for the rides that
  log wheel speeds;
- ``docking_distance.png``: each held-out ride's real docking distance against the simulated
  median and 5-95 % range of the motors fitted without it (cross-validation; with the folds'
  spread on the right);
- ``time_overshoot.png``: the distributions of docking time and overshoot past the setpoint,
  the rides' against every replay's;
- ``wheels_open_loop.png``: each wheel's logged speed against the profile's motors driven by
  the script's own commands, rebuilt from the log (pipeline.script_commands), for the rides
  that log wheel speeds: the motors alone, without the rest of the loop.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

from model.figures import pyplot
from nodes.sim.engine import StepRecord, TimeGrid
from pipeline.rides import Ride
from pipeline.script_commands import WheelLog, open_loop_speeds

TRACE_EVERY_S = 0.1  # a replay's trace: one sample this often


class Traces:
    """Engine recorder: each trial's distance and angle (the controller's) and mean wheel
    speed every TRACE_EVERY_S until it stops (NaN after)."""

    def __init__(self, n: int, max_time_s: float) -> None:
        self.times = np.arange(0.0, max_time_s + TRACE_EVERY_S, TRACE_EVERY_S)
        self.values = np.full((n, len(self.times), 3), np.nan)
        self.grid = TimeGrid(n, self.times)

    def __call__(self, rec: StepRecord) -> None:
        now = None
        for rows, k in self.grid.due(rec.clocks_s()):
            if now is None:
                mean_speed = rec.encoders.mean(axis=1)
                now = np.stack([rec.telemetry.distance_mm, rec.telemetry.angle_rad, mean_speed], 1)
                now = np.where(rec.running[:, None], now, np.nan)
            self.values[rows, k] = now[rows]


def _real_steps(ride: Ride) -> Dict[str, np.ndarray]:
    """The ride's logged time series (empty where its log cannot be read again)."""
    from dataset.errors import DatasetError
    from dataset.legacy import read_ride

    if not ride.source:
        return {}
    try:
        steps = read_ride(Path(ride.source)).steps
    except (DatasetError, OSError):
        return {}
    return {k: np.asarray(v, dtype=float) for k, v in steps.items()}


def _grid(n: int) -> Tuple[int, int]:
    cols = max(1, math.ceil(math.sqrt(n)))
    return math.ceil(n / cols), cols


def _series_figure(
    rides: Sequence[Ride],
    real: List[Dict[str, np.ndarray]],
    traces: Traces,
    repeats: int,
    k: int,
    out: Path,
    band_fraction: float,
) -> None:
    plt = pyplot()

    label = ("distance from wall [mm]", "angle to wall [rad]", "mean wheel speed [rad/s]")[k]
    shown = [i for i, steps in enumerate(real) if k < 2 or "left_speed_rad_s" in steps]
    if not shown:
        return
    rows, cols = _grid(len(shown))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows), squeeze=False)
    for ax in axes.flat[len(shown) :]:
        ax.set_visible(False)
    for ax, i in zip(axes.flat, shown):
        ride, steps = rides[i], real[i]
        for r in range(repeats):
            ax.plot(
                traces.times,
                traces.values[i * repeats + r, :, k],
                color="tab:blue",
                lw=0.6,
                alpha=0.5,
            )
        if k == 2:
            values = 0.5 * (steps["left_speed_rad_s"] + steps["right_speed_rad_s"])
        else:
            column = ("distance_mm", "angle_rad")[k]
            values = steps.get(column, np.full(len(steps.get("time_s", [])), np.nan))
        if "time_s" in steps:
            ax.plot(steps["time_s"], values, color="black", lw=1.1)
        if k == 0:
            band = band_fraction * ride.setpoint_mm
            ax.axhspan(
                ride.setpoint_mm - band, ride.setpoint_mm + band, color="tab:red", alpha=0.12
            )
        ax.set_title(ride.name.replace("_without_rosbag", ""), fontsize=7)
        ax.tick_params(labelsize=6)
    fig.supxlabel(
        "time since the first logged row [s]  (black: the ride; blue: its replays)", fontsize=8
    )
    fig.supylabel(label, fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def _docking_distance_figure(cross_validation: Dict[str, Any], out: Path) -> None:
    plt = pyplot()

    panels = [("fold's fitted motors", cross_validation)]
    if "with_spread" in cross_validation:
        panels.append(("drawn with the folds' spread", cross_validation["with_spread"]))
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.6), squeeze=False)
    for ax, (title, summary) in zip(axes.flat, panels):
        rows = summary["per_ride"]
        real = np.array([row["real_docking_distance_mm"] for row in rows], dtype=float)
        q = [row["docking_distance_mm"] for row in rows]
        mid = np.array([np.nan if x["p50"] is None else x["p50"] for x in q], dtype=float)
        low = np.array([np.nan if x["p05"] is None else x["p05"] for x in q], dtype=float)
        high = np.array([np.nan if x["p95"] is None else x["p95"] for x in q], dtype=float)
        ax.errorbar(
            real,
            mid,
            yerr=[mid - low, high - mid],
            fmt="o",
            ms=4,
            capsize=2,
            color="tab:blue",
            label="simulated median, 5-95 %",
        )
        top = float(np.nanmax(np.concatenate([real, high]))) * 1.05
        ax.plot([0, top], [0, top], color="0.5", lw=0.8, ls="--", label="simulated = real")
        ratio = summary.get("ratio")
        ax.set_title(
            f"held out, {title}: MAE {summary['docking_distance_mae_mm']:.0f} mm"
            + (f" ({ratio:.2f} x the mean predictor)" if ratio else ""),
            fontsize=8,
        )
        ax.set_xlabel("real docking distance [mm]")
        ax.set_ylabel("simulated docking distance [mm]")
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _time_overshoot_figure(
    rides: Sequence[Ride], results: Any, band_fraction: float, out: Path
) -> None:
    plt = pyplot()

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    docked = np.asarray(results.docked)
    sim_time = np.asarray(results.docking_time_s)[docked]
    real_time = np.array([r.motion_time_s for r in rides])
    bins = np.linspace(
        0.0, max(float(np.max(real_time)), float(np.max(sim_time, initial=0))) + 1, 25
    )
    left.hist(sim_time, bins=bins, density=True, alpha=0.5, color="tab:blue", label="replays")
    left.hist(
        real_time, bins=bins, density=True, histtype="step", lw=1.5, color="black", label="rides"
    )
    left.set_xlabel("docking time [s] (real: the logged motion)")
    left.set_ylabel("density")
    left.legend(fontsize=7)
    sim_over = np.asarray(results.overshoot_mm)
    real_over = np.array([r.overshoot_mm for r in rides])
    both = np.concatenate([sim_over[np.isfinite(sim_over)], real_over])
    bins = np.linspace(float(np.min(both)), float(np.max(both)) + 1, 25)
    right.hist(
        sim_over[np.isfinite(sim_over)],
        bins=bins,
        density=True,
        alpha=0.5,
        color="tab:blue",
        label="replays",
    )
    right.hist(
        real_over, bins=bins, density=True, histtype="step", lw=1.5, color="black", label="rides"
    )
    band = band_fraction * float(np.median([r.setpoint_mm for r in rides]))
    right.axvline(band, color="tab:red", lw=1, label=f"stop band ({band:.0f} mm): overshoot")
    right.set_xlabel("past the setpoint, away from the start [mm]")
    right.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _open_loop_figure(robot: Any, logs: Sequence[WheelLog], out: Path) -> None:
    if not logs:
        return
    plt = pyplot()
    rows, cols = _grid(len(logs))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows), squeeze=False)
    for ax in axes.flat[len(logs) :]:
        ax.set_visible(False)
    for ax, log in zip(axes.flat, logs):
        model = open_loop_speeds(robot, log)
        for j, color in ((0, "tab:blue"), (1, "tab:red")):
            ax.plot(log.time_s, log.speed_rad_s[:, j], color=color, lw=1.0)
            ax.plot(log.time_s, model[:, j], color=color, lw=0.8, ls="--")
        ax.set_title(log.name, fontsize=7)
        ax.tick_params(labelsize=6)
    fig.supxlabel(
        "time since the first valid row [s]  (solid: logged; dashed: the profile's motors "
        "driven by the script's commands; blue left, red right)",
        fontsize=8,
    )
    fig.supylabel("wheel speed [rad/s]", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def write_figures(
    rides: Sequence[Ride],
    results: Any,
    traces: Traces,
    repeats: int,
    cross_validation: Dict[str, Any],
    band_fraction: float,
    folder: Path,
    robot: Any = None,
    logs: Sequence[WheelLog] = (),
) -> List[str]:
    """The report's figures (module doc) into ``folder``; their file names (the open-loop
    one with ``robot``, the profile's sim.robot, and the rides' ``logs``)."""
    real = [_real_steps(r) for r in rides]
    folder.mkdir(parents=True, exist_ok=True)
    for k, name in enumerate(("distance.png", "angle.png", "wheels.png")):
        _series_figure(rides, real, traces, repeats, k, folder / name, band_fraction)
    _docking_distance_figure(cross_validation, folder / "docking_distance.png")
    _time_overshoot_figure(rides, results, band_fraction, folder / "time_overshoot.png")
    if robot is not None:
        _open_loop_figure(robot, logs, folder / "wheels_open_loop.png")
    return sorted(p.name for p in folder.glob("*.png"))


def merge_traces(parts: Sequence[Traces]) -> Traces:
    """One Traces of the trials of ``parts`` (the same time grid), in their order."""
    merged = Traces(0, float(parts[0].times[-1]))
    merged.times = parts[0].times
    merged.values = np.concatenate([p.values for p in parts], axis=0)
    return merged
