"""Train a model on a dataset folder and write the model folder: what ``agv-model train``
and the main job both call (files in, files out; the trainer itself knows no files)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Dict, Optional, Sequence

from model.config import TrainConfig
from model.errors import ModelError

Log = Callable[[str], None]


def prepare_output(out: Path, force: bool) -> None:
    """A model folder may replace an existing one only with ``force``."""
    if out.exists() and (not out.is_dir() or any(out.iterdir())) and not force:
        raise ModelError(f"-o {out}: already exists (use --force to replace)")


def fit_model(
    data_dir: Path,
    out: Path,
    config: TrainConfig,
    command: Sequence[str],
    force: bool = False,
    log: Optional[Log] = None,
) -> Dict[str, Any]:
    """Train on the dataset at ``data_dir``; write ``out`` whole or not at all. Returns the
    checkpoint's metadata (without the training data)."""
    from dataset.build import sha256
    from dataset.tables import TRIALS_FILE
    from model import checkpoint
    from model.evaluate import read_data
    from model.features import UNITS, check_training_data
    from model.train import train
    from nodes.common.outputs import staged_folder
    from nodes.common.provenance import git_commit, versions

    prepare_output(out, force)
    data = read_data(data_dir)
    check_training_data(data["trials"], config.network.features, str(data_dir))
    trained = train(data["trials"], config, log=log)
    meta: Dict[str, Any] = {
        "features": list(trained.net.feature_names),
        "walls": list(trained.net.wall_names),
        "units": UNITS,
        "train_config": config.as_dict(),
        "split": trained.split,
        "best_epochs": trained.epochs,
        "history": trained.history,
        "metrics": split_metrics(trained, data["trials"]),
        "train_seconds": trained.seconds,
        "train_data": trained.train_data,
        "provenance": {
            "dataset": str(data_dir),
            "dataset_trials_sha256": sha256(data_dir / TRIALS_FILE),
            "dataset_git_commit": data["manifest"].get("git_commit"),
            "dataset_config_hashes": sorted(data["manifest"]["configs"]),
            "git_commit": git_commit(),
            "command": list(command),
            "versions": versions(("agv-docking", "torch", "numpy", "pandas", "scikit-learn")),
        },
    }
    with staged_folder(out) as tmp:
        checkpoint.save(tmp, trained.net, meta)
    return {k: v for k, v in meta.items() if k != "train_data"}


def split_metrics(trained: Any, frame: Any) -> Dict[str, Any]:
    """Validation MAE per wall type (test metrics come from agv-model evaluate)."""
    from model.features import design, usable
    from model.metrics import errors
    from model.train import predict

    frame = usable(frame, ("docked",), "training data")
    out: Dict[str, Any] = {}
    for wall in trained.net.wall_names:
        rows = frame[(frame["wall_type"] == wall) & frame["trial"].isin(set(trained.split["val"]))]
        x, w = design(rows, trained.net.feature_names, trained.net.wall_names)
        q = predict(trained.net, x, w)
        actual = rows["docking_distance"].to_numpy(dtype=float)
        out[wall] = {"val": errors(q[:, 1], actual, q[:, [0, 2]])}
    return out
