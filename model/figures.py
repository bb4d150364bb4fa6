"""Evaluation figures (PNG): error histogram, pairplot, predicted vs actual, docking
procedures, controller precision. Each is readable on its own: titles, units, legends."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

PAIRPLOT_VARS = ["distance_from_wall", "rotation_angle", "docking_time", "docking_distance"]
COLORS = {"straight": "tab:blue", "L": "tab:orange"}


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def error_histogram(frame: Any, pred: np.ndarray, floor: Dict[str, float], out: Path) -> Path:
    plt = pyplot()
    walls = sorted(set(frame["wall_type"]))
    fig, axes = plt.subplots(1, len(walls), figsize=(5.5 * len(walls), 4), squeeze=False)
    for ax, wall in zip(axes[0], walls):
        mask = (frame["wall_type"] == wall).to_numpy()
        err = pred[mask] - frame["docking_distance"].to_numpy()[mask]
        mae = np.abs(err).mean()
        ax.hist(err, bins=40, color=COLORS.get(wall, "tab:gray"), alpha=0.8)
        ax.axvline(0, color="k", lw=0.8)
        label = f"{wall} wall: MAE {mae:.1f} mm, n = {mask.sum()}"
        if wall in floor and np.isfinite(floor[wall]):
            label += f"\nnoise floor {floor[wall]:.1f} mm"
        ax.set_title(label, fontsize=10)
        ax.set_xlabel("predicted - actual docking distance [mm]")
        ax.set_ylabel("trials")
    fig.suptitle("Prediction errors on the evaluated trials", fontsize=11)
    return _save(fig, out)


def pairplot(frame: Any, out: Path, max_rows: int = 2000, seed: int = 0) -> Path:
    import seaborn as sns

    plt = pyplot()
    data = frame[PAIRPLOT_VARS + ["wall_type"]]
    if len(data) > max_rows:
        data = data.sample(max_rows, random_state=seed)
    grid = sns.pairplot(
        data,
        hue="wall_type",
        palette=COLORS,
        plot_kws={"s": 8, "alpha": 0.5},
        height=2.2,
        diag_kind="hist",
    )
    grid.figure.suptitle(
        "Data: initial distance [mm], rotation angle [rad], docking time [s], "
        "docking distance [mm]",
        y=1.02,
        fontsize=10,
    )
    grid.figure.savefig(out, dpi=90, bbox_inches="tight")
    plt.close(grid.figure)
    return Path(out)


def predicted_vs_actual(frame: Any, pred: np.ndarray, interval: np.ndarray, out: Path) -> Path:
    plt = pyplot()
    walls = sorted(set(frame["wall_type"]))
    fig, axes = plt.subplots(1, len(walls), figsize=(5.5 * len(walls), 5), squeeze=False)
    actual = frame["docking_distance"].to_numpy()
    for ax, wall in zip(axes[0], walls):
        mask = (frame["wall_type"] == wall).to_numpy()
        a, p, iv = actual[mask], pred[mask], interval[mask]
        ax.errorbar(
            a,
            p,
            yerr=[p - iv[:, 0], iv[:, 1] - p],
            fmt="o",
            ms=2.5,
            alpha=0.35,
            color=COLORS.get(wall, "tab:gray"),
            ecolor="0.7",
            elinewidth=0.6,
            label="prediction with its 90 % interval",
        )
        lo, hi = float(min(a.min(), p.min())), float(max(a.max(), p.max()))
        ax.plot([lo, hi], [lo, hi], color="k", lw=0.8, label="perfect prediction")
        ax.set_xlabel("actual docking distance [mm]")
        ax.set_ylabel("predicted docking distance [mm]")
        ax.set_title(f"{wall} wall (n = {mask.sum()})", fontsize=10)
        ax.legend(fontsize=8, loc="upper left")
    return _save(fig, out)


def controller_precision(frame: Any, out: Path) -> Optional[Path]:
    """Final errors from the true pose, per wall type (simulated trials only)."""
    columns = [
        ("distance_error_mm", "final distance error [mm]"),
        ("angle_error_rad", "final angle error [rad]"),
        ("front_error_mm", "final front error (L) [mm]"),
    ]
    present = [(c, t) for c, t in columns if c in frame and np.isfinite(frame[c]).any()]
    if not present:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(1, len(present), figsize=(4.6 * len(present), 4), squeeze=False)
    for ax, (column, title) in zip(axes[0], present):
        groups: List[np.ndarray] = []
        labels: List[str] = []
        for wall in sorted(set(frame["wall_type"])):
            values = frame.loc[frame["wall_type"] == wall, column].to_numpy(dtype=float)
            values = values[np.isfinite(values)]
            if len(values):
                groups.append(values)
                labels.append(f"{wall}\np95 |e| {np.percentile(np.abs(values), 95):.3g}")
        ax.boxplot(groups, showfliers=True)
        ax.set_xticks(range(1, len(labels) + 1), labels)
        ax.axhline(0, color="k", lw=0.6)
        ax.set_title(title, fontsize=10)
    fig.suptitle(
        "Controller precision: final errors from the true pose, per wall type", fontsize=11
    )
    return _save(fig, out)


def _save(fig: Any, out: Path) -> Path:
    plt = pyplot()
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return Path(out)
