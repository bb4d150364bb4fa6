"""The docking-procedure figure: distance and angle over time with setpoints and bands."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, Tuple

import numpy as np

from nodes.common.names import CONTROLLERS
from nodes.control.docking import DockingConfig
from nodes.sim.settings import AgvConfig


def tolerance_bands(trial: Dict[str, Any], config: AgvConfig) -> Tuple[float, float, str]:
    """(distance band [mm], angle band [rad], label) of the stop rule the trial ran under
    (``config``: the one it ran with, from its bag or dataset)."""
    preset = str(trial.get("controller", "default"))
    docking: DockingConfig = config.controller(preset if preset in CONTROLLERS else "legacy")
    stop = docking.stop
    if trial.get("driver") == "legacy-robot" or stop.stop_rule == "legacy":
        band = stop.legacy_band_fraction * float(trial["distance_setpoint"])
        angle = math.atan(stop.legacy_side_difference_mm / docking.layout.spacing_mm)
        return band, angle, "legacy stop rule"
    return stop.distance_tolerance_mm, stop.angle_tolerance_rad, "stop tolerance"


def plot_trial(trial: Dict[str, Any], steps: Any, out: Path, config: AgvConfig) -> Path:
    """Two panels over time: distance from the wall, and angle, each with setpoint and band
    (the tolerances of ``config``, the one the trial ran with)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    band_mm, band_rad, band_label = tolerance_bands(trial, config)
    t = steps["time_s"].to_numpy()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    setpoint = float(trial["distance_setpoint"])
    top.plot(t, steps["distance_mm"], color="tab:blue", lw=1.2, label="distance (measured)")
    if "y_mm" in steps and np.isfinite(steps["y_mm"]).any():
        top.plot(t, -steps["y_mm"], color="0.4", lw=0.8, ls="--", label="distance (ground truth)")
    top.axhline(setpoint, color="tab:red", lw=1, label=f"setpoint {setpoint:.0f} mm")
    top.axhspan(
        setpoint - band_mm,
        setpoint + band_mm,
        color="tab:red",
        alpha=0.12,
        label=f"{band_label} ±{band_mm:.1f} mm",
    )
    top.set_ylabel("distance from wall [mm]")
    top.legend(loc="best", fontsize=8)
    bottom.plot(t, steps["angle_rad"], color="tab:green", lw=1.2, label="angle (measured)")
    if "angle_setpoint_rad" in steps and np.isfinite(steps["angle_setpoint_rad"]).any():
        bottom.plot(
            t,
            steps["angle_setpoint_rad"],
            color="tab:orange",
            lw=1,
            label="angle setpoint (distance PID)",
        )
    bottom.axhline(0.0, color="tab:red", lw=1, label="final angle 0 rad")
    bottom.axhspan(
        -band_rad, band_rad, color="tab:red", alpha=0.12, label=f"{band_label} ±{band_rad:.3f} rad"
    )
    bottom.set_ylabel("angle to wall [rad]")
    bottom.set_xlabel("time since start [s]")
    bottom.legend(loc="best", fontsize=8)
    fig.suptitle(_title(trial), fontsize=10)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _title(trial: Dict[str, Any]) -> str:
    return (
        f"{trial.get('trial', '')}\n{trial['wall_type']} wall, base speed "
        f"{float(trial['base_speed']):.2f} rad/s, {trial.get('driver', '')}; "
        f"docking distance {float(trial['docking_distance']):.0f} mm "
        f"in {float(trial['docking_time']):.1f} s ({trial.get('outcome', '')})"
    )
