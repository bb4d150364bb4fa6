"""Pictures of the simulated worlds (README "Worlds"): the walls as the simulator builds them,
a robot at a typical start with its ToF beams and the laser fit's side sector."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from nodes.control.laser import LaserFitConfig
from nodes.sim.robot import to_world
from nodes.sim.world import build_segments


def world_figure(sim: Any, wall: str, title: str, path: Path) -> Path:
    """Draw the world of ``sim`` (a SimConfig) for wall type ``wall`` into ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    segments = build_segments(sim.world, wall)
    start_x = 0.0 if wall == "straight" else sim.world.end_wall_x_mm - 4500.0
    pose = np.array([[start_x, -550.0, 0.15]])
    low_m = min(-1.6, float(segments[:, :, 1].min()) / 1000 - 0.3)
    fig, (ax, zoom) = plt.subplots(
        2, 1, figsize=(9, 2.6 + 1.1 * (0.6 - low_m)), height_ratios=[0.6 - low_m, 1.2]
    )
    for axis, width in ((ax, 1.6), (zoom, 1.2)):
        for (x0, y0), (x1, y1) in segments:
            axis.plot([x0 / 1000, x1 / 1000], [y0 / 1000, y1 / 1000], color="black", lw=width)
    zoom.set_xlim(-0.5, 7.0)
    zoom.set_ylim(-0.1, 0.03)
    zoom.set_ylabel("y [m]")
    zoom.set_xlabel("x along the wall [m]; below: the wall near the robots' path, y magnified")
    body = to_world(pose, sim.robot.footprint())[0]
    ax.fill(body[:, 0] / 1000, body[:, 1] / 1000, color="tab:blue", alpha=0.5, label="robot")
    mounts = sim.robot.range_mounts()
    origins = to_world(pose, mounts[:, :2])[0]
    for (ox, oy), yaw in zip(origins, mounts[:, 2] + pose[0, 2]):
        ax.plot(
            [ox / 1000, (ox + 400 * math.cos(yaw)) / 1000],
            [oy / 1000, (oy + 400 * math.sin(yaw)) / 1000],
            color="tab:red",
            lw=0.8,
        )
    fit = LaserFitConfig()
    scanner = to_world(pose, np.array([[fit.mount_x_mm, fit.mount_y_mm]]))[0, 0]
    for side in (-1, 1):
        yaw = pose[0, 2] + math.pi / 2 + side * fit.side_sector_rad
        ax.plot(
            [scanner[0] / 1000, (scanner[0] + 1500 * math.cos(yaw)) / 1000],
            [scanner[1] / 1000, (scanner[1] + 1500 * math.sin(yaw)) / 1000],
            color="tab:green",
            lw=0.8,
            ls="--",
            label="laser side sector" if side < 0 else None,
        )
    ax.set_aspect("equal")
    ax.set_xlim(-1.6, 9.2 if wall == "straight" else sim.world.end_wall_x_mm / 1000 + 1.0)
    ax.set_ylim(low_m, 0.6)
    ax.set_ylabel("y [m]")
    ax.set_title(f"world: {title} ({wall}); robot at a start, ToF beams red")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
