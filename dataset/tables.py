"""The dataset's two tables, their columns, and writing a dataset folder atomically."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Dict, List, Sequence, Union

import numpy as np

from dataset.bagread import TrialData
from dataset.errors import DatasetError
from dataset.records import TRIAL_COLUMNS, TrialRow
from nodes.common import topics
from nodes.common.outputs import staged_folder

SCHEMA_VERSION = 2  # 2: the laser columns of the steps table
TRIALS_FILE, STEPS_FILE, MANIFEST_FILE = "trials.parquet", "steps.parquet", "dataset.json"

# One row per trial: the fields of dataset.records.TrialRow, in order.

# One row per recorded control step.
STEP_COLUMNS = (
    "trial",
    "time_s",
    *topics.TELEMETRY_FIELDS,
    "left_speed_rad_s",
    "right_speed_rad_s",
    "left_setpoint_rad_s",
    "right_setpoint_rad_s",
    "left_pwm",
    "right_pwm",
    "phase",
    "x_mm",
    "y_mm",
    "yaw_rad",
    # legacy rides with their laser bag (dataset.laser_rides); NaN / False elsewhere
    "laser_distance_mm",
    "laser_angle_rad",
    "laser_fit_ok",
)


def trials_frame(rows: Sequence[Union[TrialRow, Dict[str, Any]]]) -> Any:
    """The trials table of ``rows`` (TrialRow records, or mappings of its fields)."""
    import pandas as pd

    plain = [r.as_dict() if isinstance(r, TrialRow) else r for r in rows]
    frame = pd.DataFrame(plain, columns=list(TRIAL_COLUMNS))
    return frame.astype({"trial_id": "int64", "steps": "int64"})


def steps_frame(trials: Sequence[TrialData]) -> Any:
    import pandas as pd

    columns: Dict[str, Any] = {}
    sizes = [len(t.steps["time_s"]) for t in trials]
    columns["trial"] = np.repeat([t.trial.trial for t in trials], sizes).astype(object)
    for name in STEP_COLUMNS[1:]:
        parts = [_column(t, name, n) for t, n in zip(trials, sizes)]
        columns[name] = np.concatenate(parts) if parts else np.zeros(0)
    frame = pd.DataFrame(columns, columns=list(STEP_COLUMNS))
    return frame.astype({"trial": "category", "phase": "category"})


def _column(trial: TrialData, name: str, n: int) -> np.ndarray:
    if name in trial.steps:
        return np.asarray(trial.steps[name])
    if name == "phase":
        return np.full(n, "", dtype=object)
    if name == "laser_fit_ok":
        return np.zeros(n, dtype=bool)
    return np.full(n, np.nan)


def prepare_output(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise DatasetError(f"-o {out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise DatasetError(f"-o {out}: already exists and is not empty (use --force to replace)")


def write_dataset(out: Path, trials: Any, steps: Any, manifest: Dict[str, Any]) -> None:
    """Write the three files into a hidden sibling folder, then swap it in for ``out``."""
    with staged_folder(Path(out)) as tmp:
        trials.to_parquet(tmp / TRIALS_FILE, index=False)
        steps.to_parquet(tmp / STEPS_FILE, index=False)
        (tmp / MANIFEST_FILE).write_text(json.dumps(manifest, indent=2) + "\n")


def read_dataset(folder: Path) -> Dict[str, Any]:
    """{'trials': DataFrame, 'steps': DataFrame, 'manifest': dict} of a dataset folder."""
    import pandas as pd

    folder = Path(folder)
    missing: List[str] = [
        f for f in (TRIALS_FILE, STEPS_FILE, MANIFEST_FILE) if not (folder / f).is_file()
    ]
    if missing:
        raise DatasetError(f"{folder}: not a dataset folder (missing {', '.join(missing)})")
    return {
        "trials": pd.read_parquet(folder / TRIALS_FILE),
        "steps": pd.read_parquet(folder / STEPS_FILE),
        "manifest": json.loads((folder / MANIFEST_FILE).read_text()),
    }
