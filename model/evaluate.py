"""Evaluation of a trained model on a dataset: metrics for the network and for baselines
fitted on its training split, the noise floor, figures and a ``report.md`` index.

Rows the model trained or early-stopped on are never evaluated. On the dataset the model was
trained from, only its test split is evaluated; on any other dataset every usable trial is.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

import numpy as np

from model import baselines, checkpoint, figures
from model.errors import ModelError
from model.features import TARGET, WALL, check_columns, design, usable
from model.metrics import grouped
from model.noise_floor import NoiseFloorConfig, floor_for, noise_floor
from model.train import predict
from nodes.common.config import config_hash

Log = Callable[[str], None]
SIMULATED = ("agv-sim", "ros")
PROCEDURE_SPEEDS = (2.8, 2.5)


@dataclass(frozen=True)
class EvalConfig:
    model: Path
    data: Path
    out: Path
    noise_floor: Optional[Path] = None  # JSON from `agv-model noise-floor`; computed when None
    floor: NoiseFloorConfig = field(default_factory=NoiseFloorConfig)
    title: str = ""


def read_data(folder: Path) -> Dict[str, Any]:
    """A dataset folder's tables, manifest and the config its trials ran with (``config``);
    a missing or unreadable one is a ModelError."""
    from dataset.errors import DatasetError
    from dataset.runconfig import dataset_config
    from dataset.tables import read_dataset

    try:
        data = read_dataset(folder)
        data["config"] = dataset_config(data["manifest"], str(folder))
    except (DatasetError, OSError, ValueError) as err:  # pyarrow's errors subclass these
        raise ModelError(str(err)) from err
    return data


def read_run_config(folder: Path) -> Any:
    """Only the config a dataset's trials ran with (its dataset.json; no tables read)."""
    from dataset.errors import DatasetError
    from dataset.runconfig import dataset_config
    from dataset.tables import MANIFEST_FILE

    path = Path(folder) / MANIFEST_FILE
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ModelError(f"{folder}: not a dataset folder (no readable {MANIFEST_FILE})") from err
    try:
        return dataset_config(manifest, str(folder))
    except DatasetError as err:
        raise ModelError(str(err)) from err


def run_config_summary(data: Dict[str, Any], frame: Any) -> Dict[str, Any]:
    """What the report says of the config the evaluated trials ran with."""
    from dataset.plots import tolerance_bands

    controller = str(frame["controller"].mode()[0])
    band_mm, band_rad, label = tolerance_bands(frame.iloc[0].to_dict(), data["config"])
    return {
        "config_hashes": sorted(data["manifest"]["configs"]),
        "controller": controller,
        "stop_rule": label,
        "distance_tolerance_mm": band_mm,
        "angle_tolerance_rad": band_rad,
        "note": data["manifest"].get("config_note"),
    }


def select_rows(frame: Any, split: Dict[str, List[str]]) -> Any:
    """The evaluated trials: never train/val rows; the test split on the training dataset."""
    seen = set(split["train"]) | set(split["val"])
    fresh = frame[~frame["trial"].isin(seen)]
    if len(fresh) < len(frame):  # the model's own dataset: its test split only
        fresh = fresh[fresh["trial"].isin(set(split["test"]))]
    if len(fresh) == 0:
        raise ModelError("no trial left to evaluate: every trial was used for training")
    return fresh.reset_index(drop=True)


def evaluate(config: EvalConfig, log: Log = print) -> Dict[str, Any]:
    net, meta = checkpoint.load(config.model)
    data = read_data(config.data)
    check_columns(data["trials"], meta["features"], str(config.data))
    frame = select_rows(usable(data["trials"], ("docked",), str(config.data)), meta["split"])
    x, wall = design(frame, meta["features"], meta["walls"])
    actual = frame[TARGET].to_numpy(dtype=float)
    q = predict(net, x, wall)
    result: Dict[str, Any] = {
        "model": str(config.model),
        "data": str(config.data),
        "trials_evaluated": int(len(frame)),
        "evaluated": "test split"
        if set(frame["trial"]) <= set(meta["split"]["test"])
        else "all usable trials",
        "network": grouped(q[:, 1], actual, frame, q[:, [0, 2]]),
        "run_config": run_config_summary(data, frame),
    }
    log(f"network: MAE {result['network']['overall']['mae_mm']:.2f} mm on {len(frame)} trials")
    train = meta["train_data"]
    base = baselines.fit_predict(
        train["x"].numpy(),
        train["wall"].numpy(),
        train["y"].numpy(),
        x,
        wall,
        meta["train_config"]["trainer"]["seed"],
    )
    result["baselines"] = {name: grouped(pred, actual, frame) for name, pred in base.items()}
    result["noise_floor"] = _floor(config, frame, data["config"], log)
    result["comparison"] = compare(result)
    _figures(config, data, frame, q, result)
    write_report(config, result)
    (config.out / "metrics.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def write_evaluation(config: EvalConfig, force: bool = False, log: Log = print) -> Dict[str, Any]:
    """``evaluate`` into ``config.out`` whole or not at all: an existing report folder is
    replaced only with ``force``, and a failure leaves nothing behind (not even a folder)."""
    from model.fit import prepare_output
    from nodes.common.outputs import staged_folder

    prepare_output(config.out, force)
    with staged_folder(config.out) as tmp:
        return evaluate(dataclasses.replace(config, out=tmp), log)


def _floor(config: EvalConfig, frame: Any, run_config: Any, log: Log) -> Optional[Dict[str, Any]]:
    """The noise floor of the evaluated trials, under the config they ran with."""
    if config.noise_floor is not None:
        try:
            floor = dict(json.loads(Path(config.noise_floor).read_text()))
        except (OSError, ValueError) as err:
            raise ModelError(f"--noise-floor {config.noise_floor}: {err}") from err
        controller = str(frame["controller"].mode()[0])
        floor = floor_for(floor, controller, f"--noise-floor {config.noise_floor}")
        made_with = floor.get("config_hash")
        if made_with is not None and made_with != config_hash(run_config):
            raise ModelError(
                f"--noise-floor {config.noise_floor}: computed with config {made_with}, but the "
                f"trials of {config.data} ran with {config_hash(run_config)} "
                "(agv-model noise-floor --data DATASET computes it with theirs)"
            )
        return floor
    if not frame["driver"].isin(SIMULATED).all():
        return None  # real-robot data: no simulator to repeat its trials in
    controller = str(frame["controller"].mode()[0])
    walls = sorted(set(frame[WALL]))
    log(
        f"noise floor: {config.floor.conditions} conditions x {config.floor.repeats} "
        "noise seeds per wall type"
    )
    return noise_floor(walls, config.floor, controller=controller, config=run_config)


def compare(result: Dict[str, Any]) -> Dict[str, Any]:
    """Per wall type: network MAE over the noise floor and over the best baseline."""
    out: Dict[str, Any] = {}
    floor = result.get("noise_floor") or {}
    for wall, net in result["network"]["by_wall_type"].items():
        maes = {name: b["by_wall_type"][wall]["mae_mm"] for name, b in result["baselines"].items()}
        best = min(maes, key=lambda k: maes[k])
        row = {
            "network_mae_mm": net["mae_mm"],
            "best_baseline": best,
            "best_baseline_mae_mm": maes[best],
            "mae_over_best_baseline": net["mae_mm"] / maes[best],
            "interval_coverage": net.get("interval_coverage"),
        }
        if isinstance(floor.get(wall), dict):
            floor_mm = float(floor[wall]["floor_mm"])
            row["noise_floor_mm"] = floor_mm
            # no ratio to a floor of 0 (noise switched off) or one that could not be measured
            usable = math.isfinite(floor_mm) and floor_mm > 0
            row["mae_over_noise_floor"] = net["mae_mm"] / floor_mm if usable else None
        out[wall] = row
    return out


def _figures(
    config: EvalConfig, data: Dict[str, Any], frame: Any, q: np.ndarray, result: Dict[str, Any]
) -> None:
    from dataset.plots import plot_trial

    out = config.out
    out.mkdir(parents=True, exist_ok=True)
    floor = {
        w: v["floor_mm"] for w, v in (result["noise_floor"] or {}).items() if isinstance(v, dict)
    }
    made = {
        "error_histogram": figures.error_histogram(
            frame, q[:, 1], floor, out / "error_histogram.png"
        ),
        "pairplot": figures.pairplot(frame, out / "pairplot.png"),
        "predicted_vs_actual": figures.predicted_vs_actual(
            frame, q[:, 1], q[:, [0, 2]], out / "predicted_vs_actual.png"
        ),
    }
    precision = figures.controller_precision(frame, out / "controller_precision.png")
    if precision is not None:
        made["controller_precision"] = precision
    steps = data["steps"]
    for speed in PROCEDURE_SPEEDS:
        trial = _closest(frame, speed)
        rows = steps[steps["trial"] == trial["trial"]]
        name = f"procedure_{speed:.1f}"
        made[name] = plot_trial(trial.to_dict(), rows, out / f"{name}.png", data["config"])
    result["figures"] = {k: Path(v).name for k, v in made.items()}


def _closest(frame: Any, speed: float) -> Any:
    """The trial whose base speed is closest to ``speed`` (a straight wall when there is one)."""
    pool = frame[frame[WALL] == "straight"] if (frame[WALL] == "straight").any() else frame
    return pool.iloc[int(np.argmin(np.abs(pool["base_speed"].to_numpy() - speed)))]


FIGURE_TEXT = {
    "error_histogram": "Histogram of predicted minus actual docking distance, per wall type; "
    "narrow and centred on 0 is good; the title gives MAE and the noise floor.",
    "pairplot": "Seaborn pairplot of the evaluated data: initial distance, rotation angle, docking "
    "time and docking distance, coloured by wall type.",
    "predicted_vs_actual": "Predicted vs actual docking distance with each prediction's 90 % "
    "interval; points on the diagonal are perfect.",
    "controller_precision": "Final distance, angle and front errors from the true pose per wall "
    "type (boxes: quartiles; labels: p95 of |error|).",
    "procedure_2.8": "A docking procedure at base speed near 2.8 rad/s: distance and angle over "
    "time with setpoints and the stop tolerance band.",
    "procedure_2.5": "The same at base speed near 2.5 rad/s.",
}


def write_report(config: EvalConfig, result: Dict[str, Any]) -> Path:
    lines = [f"# {config.title or 'Docking-distance model evaluation'}", ""]
    lines += [
        f"- model: `{result['model']}`",
        f"- data: `{result['data']}` ({result['evaluated']}, {result['trials_evaluated']} trials)",
        *run_config_lines(result["run_config"]),
        "",
    ]
    lines += [
        "| wall | network MAE [mm] | noise floor [mm] | MAE / floor | best baseline | "
        "its MAE [mm] | MAE / baseline | 90 % interval coverage |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for wall, row in result["comparison"].items():
        floor = fmt(row.get("noise_floor_mm"))
        ratio = fmt(row.get("mae_over_noise_floor"))
        lines.append(
            f"| {wall} | {row['network_mae_mm']:.2f} | {floor} | {ratio} | "
            f"{row['best_baseline']} | "
            f"{row['best_baseline_mae_mm']:.2f} | {row['mae_over_best_baseline']:.2f} | "
            f"{100 * (row['interval_coverage'] or 0):.1f} % |"
        )
    if result.get("noise_floor") is None:
        lines += [
            "",
            "No noise floor: these are real-robot trials, which cannot be repeated with "
            "other noise seeds.",
        ]
    lines += ["", "## Figures", ""]
    for key, name in result["figures"].items():
        lines.append(f"- [{name}]({name}): {FIGURE_TEXT.get(key, '')}")
    lines += ["", "All numbers: [metrics.json](metrics.json).", ""]
    path = config.out / "report.md"
    path.write_text("\n".join(lines))
    return path


def run_config_lines(run: Dict[str, Any]) -> List[str]:
    """The report's lines on the config the trials ran with (from the dataset, not defaults)."""
    lines = [
        f"- ran with: controller `{run['controller']}`, config "
        + ", ".join(f"`{h}`" for h in run["config_hashes"])
        + f" ({run['stop_rule']}: distance ±{run['distance_tolerance_mm']:g} mm, "
        f"angle ±{run['angle_tolerance_rad']:g} rad)",
    ]
    if run.get("note"):
        lines.append(f"- config {run['note']}")
    return lines


def fmt(value: Optional[float]) -> str:
    """A report cell: two decimals, or n/a."""
    return "n/a" if value is None else f"{value:.2f}"
