"""reports/RUN/report.md: the page a person reads first, linking every figure and metric."""

from __future__ import annotations

import datetime
import json
from pathlib import Path
from typing import Any, Dict, List

import numpy as np

from model.evaluate import fmt
from nodes.common.outputs import write_text
from nodes.common.provenance import git_commit

SECTIONS = {
    "sweep": "Headless sweep",
    "campaign": "ROS campaign through the nodes",
    "legacy": "Legacy robot rides (real robot)",
}


def _p95(group: Any, column: str) -> str:
    values = np.abs(group[column].to_numpy(dtype=float))
    values = values[np.isfinite(values)]
    return f"{np.percentile(values, 95):.3g}" if len(values) else "n/a"


def _precision_rows(trials: Any) -> List[str]:
    rows = [
        "| wall | trials | docked | p95 final distance error [mm] | p95 final angle error [rad] "
        "| p95 final front error [mm] | median docking time [s] | median docking distance [mm] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for wall, group in trials.groupby("wall_type"):
        docked = (group["outcome"] == "docked").mean()
        rows.append(
            f"| {wall} | {len(group)} | {100 * docked:.1f} % | "
            f"{_p95(group, 'distance_error_mm')} | "
            f"{_p95(group, 'angle_error_rad')} | {_p95(group, 'front_error_mm')} | "
            f"{group['docking_time'].median():.2f} | {group['docking_distance'].median():.0f} |"
        )
    return rows


def _model_rows(name: str, metrics: Dict[str, Any]) -> List[str]:
    rows = []
    for wall, row in metrics["comparison"].items():
        floor = row.get("noise_floor_mm")
        ratio = row.get("mae_over_noise_floor")
        rows.append(
            f"| {name} | {wall} | {metrics['network']['by_wall_type'][wall]['n']} | "
            f"{row['network_mae_mm']:.2f} | {fmt(floor)} | {fmt(ratio)} | {row['best_baseline']} "
            f"{row['best_baseline_mae_mm']:.2f} | {row['mae_over_best_baseline']:.2f} | "
            f"{100 * (row['interval_coverage'] or 0):.1f} % |"
        )
    return rows


def _floor_rows(path: Path) -> List[str]:
    """The noise floor of each preset on the same conditions, side by side."""
    if not path.is_file():
        return []
    floors = json.loads(path.read_text())
    presets = floors.get("presets") or {floors.get("controller", "default"): floors}
    names = list(presets)
    lines = [
        "## Noise floor per preset",
        "",
        f"{floors['conditions']} conditions x {floors['repeats']} noise seeds, the same for "
        "every preset (mean absolute deviation of the docking distance from each condition's "
        "own mean): [noise_floor.json](noise_floor.json).",
        "",
        "| wall | " + " | ".join(f"{n} [mm]" for n in names) + " |",
        "|---" * (len(names) + 1) + "|",
    ]
    walls = [w for w in ("straight", "L") if all(w in presets[n] for n in names)]
    for wall in walls:
        lines.append(
            f"| {wall} | " + " | ".join(fmt(presets[n][wall]["floor_mm"]) for n in names) + " |"
        )
    return [*lines, ""]


def write_index(config: Any, out: Path) -> Path:
    import pandas as pd

    lines = [f"# Docking stack main job: run `{config.run}`", ""]
    lines += [
        f"Written {datetime.datetime.now().isoformat(timespec='seconds')} from commit "
        f"`{git_commit()}`. ROS campaign: {config.campaign_trials} trials per wall type; "
        f"headless sweep: {config.sweep_trials} per wall type (seed {config.seed}).",
        "",
    ]
    lines += ["## Controller precision (final errors from the true pose)", ""]
    for name in ("sweep", "campaign"):
        trials_file = config.work / "data" / name / "trials.parquet"
        if trials_file.is_file():
            lines += [f"{SECTIONS[name]}:", "", *_precision_rows(pd.read_parquet(trials_file)), ""]
    if (out / "sweep" / "controller_precision.png").is_file():
        lines += ["![controller precision per wall type](sweep/controller_precision.png)", ""]
    lines += [
        "## Docking-distance model",
        "",
        "The network was trained on the headless sweep only. On the ROS campaign its error "
        "tells whether the ROS and headless drivers agree; on the legacy rides it is a first "
        "look at real data.",
        "",
        "| evaluated on | wall | trials | MAE [mm] | noise floor [mm] | MAE / floor | best "
        "baseline, MAE [mm] | MAE / baseline | 90 % interval coverage |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    figures: List[str] = []
    for name, title in SECTIONS.items():
        metrics_file = out / name / "metrics.json"
        if not metrics_file.is_file():
            continue
        metrics = json.loads(metrics_file.read_text())
        lines += _model_rows(name, metrics)
        figures += [
            "",
            f"### {title}",
            "",
            f"Full report: [{name}/report.md]({name}/report.md), "
            f"metrics: [{name}/metrics.json]({name}/metrics.json).",
            "",
        ]
        for key, file in metrics["figures"].items():
            figures.append(f"- [{key.replace('_', ' ')}]({name}/{file})")
    lines += [
        "",
        "## Figures",
        *figures,
        "",
        *_floor_rows(out / "noise_floor.json"),
    ]
    path = out / "report.md"
    write_text(path, "\n".join(lines))
    return path
