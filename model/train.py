"""Training: per wall type, the head is fitted with Adam on the pinball loss, over one cycle of
the learning rate (warm-up, then annealing to ~0; or a constant rate with early stopping), the
epoch with the best validation MAE of its median is kept, then its interval margin is
calibrated on validation.

The trainer knows nothing of files; ``model.cli`` reads the dataset and writes the outputs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
import torch

from model.config import TrainConfig
from model.errors import ModelError
from model.features import TARGET, WALL, design, usable
from model.network import DockingDistanceNet, WallHead, pinball
from model.split import split_trials

Log = Callable[[str], None]


@dataclass
class Trained:
    net: DockingDistanceNet
    split: Dict[str, List[str]]
    history: Dict[str, List[Dict[str, float]]]
    train_data: Dict[str, torch.Tensor]
    seconds: float
    epochs: Dict[str, int] = field(default_factory=dict)


def train(frame: Any, config: TrainConfig, log: Optional[Log] = None) -> Trained:
    """Train on the usable trials of a trials table (split by trial, seeded)."""
    start = time.perf_counter()
    shape, fit = config.network, config.trainer
    torch.manual_seed(fit.seed)
    torch.set_num_threads(fit.threads)
    torch.use_deterministic_algorithms(True)
    frame = usable(frame, fit.outcomes, "training data")
    walls = sorted(set(frame[WALL]), key=lambda w: (w != "straight", w))
    split = split_trials(list(frame["trial"]), list(frame[WALL]), fit.split, fit.seed)
    net = DockingDistanceNet(shape.features, walls, shape.hidden, shape.quantiles, shape.activation)
    x, wall = design(frame, shape.features, walls)
    y = frame[TARGET].to_numpy(dtype=np.float32)
    member = {name: frame["trial"].isin(keys).to_numpy() for name, keys in split.items()}
    history: Dict[str, List[Dict[str, float]]] = {}
    epochs: Dict[str, int] = {}
    for i, (head, name) in enumerate(zip(net.heads, walls)):
        rows = {s: np.flatnonzero(member[s] & (wall == i)) for s in member}
        if min(len(r) for r in rows.values()) < 2:
            raise ModelError(f"too few {name} trials to train ({len(frame)} usable in all)")
        assert isinstance(head, WallHead)
        history[name], epochs[name] = _fit_head(head, x, y, rows, config, name, log)
        _calibrate(head, x[rows["val"]], y[rows["val"]], fit.interval)
    train_rows = member["train"]
    data = {
        "x": torch.from_numpy(x[train_rows]),
        "wall": torch.from_numpy(wall[train_rows]),
        "y": torch.from_numpy(y[train_rows]),
    }
    return Trained(net, split, history, data, time.perf_counter() - start, epochs)


def _fit_head(
    head: WallHead,
    x: np.ndarray,
    y: np.ndarray,
    rows: Dict[str, np.ndarray],
    config: TrainConfig,
    name: str,
    log: Optional[Log],
) -> Tuple[List[Dict[str, float]], int]:
    xt, yt = torch.from_numpy(x[rows["train"]]), torch.from_numpy(y[rows["train"]])
    xv, yv = torch.from_numpy(x[rows["val"]]), torch.from_numpy(y[rows["val"]])
    head.fit_scaling(xt, yt)
    target = (yt - head.y_mean) / head.y_std
    fit = config.trainer
    q = torch.tensor(config.network.quantiles)
    optimiser = torch.optim.Adam(head.mlp.parameters(), lr=fit.learning_rate)
    batches = math.ceil(len(xt) / fit.batch_size)
    cycle = None
    if fit.schedule == "onecycle":
        cycle = torch.optim.lr_scheduler.OneCycleLR(
            optimiser, max_lr=fit.learning_rate, total_steps=fit.max_epochs * batches
        )
    generator = torch.Generator().manual_seed(fit.seed)
    best, best_state, best_epoch, history = math.inf, None, 0, []
    for epoch in range(1, fit.max_epochs + 1):
        order = torch.randperm(len(xt), generator=generator)
        total = 0.0
        for first in range(0, len(xt), fit.batch_size):
            batch = order[first : first + fit.batch_size]
            loss = pinball(head.normalised(xt[batch]), target[batch], q)
            optimiser.zero_grad()
            loss.backward()  # type: ignore[no-untyped-call]
            optimiser.step()
            if cycle is not None:
                cycle.step()
            total += float(loss.detach()) * len(batch)
        with torch.no_grad():
            val_mae = float((head(xv)[:, 1] - yv).abs().mean())
        history.append({"epoch": epoch, "train_loss": total / len(xt), "val_mae_mm": val_mae})
        if val_mae < best:
            best, best_epoch = val_mae, epoch
            best_state = {k: v.clone() for k, v in head.state_dict().items()}
        if log is not None:
            mark = " *" if best_epoch == epoch else ""
            log(
                f"{name} epoch {epoch:3d}  train loss {total / len(xt):.4f}  "
                f"val MAE {val_mae:8.2f} mm{mark}"
            )
        if cycle is None and epoch - best_epoch >= fit.patience:
            if log is not None:
                log(
                    f"{name}: early stop at epoch {epoch}; best epoch {best_epoch} "
                    f"(val MAE {best:.2f} mm)"
                )
            break
    assert best_state is not None
    head.load_state_dict(best_state)
    return history, best_epoch


def _calibrate(head: WallHead, x: np.ndarray, y: np.ndarray, coverage: float) -> None:
    """Conformal margin: widen/narrow [low, high] so that ``coverage`` of validation is in."""
    head.margin.zero_()
    with torch.no_grad():
        q = head(torch.from_numpy(x)).numpy()
    scores = np.maximum(q[:, 0] - y, y - q[:, 2])
    head.margin.fill_(float(np.quantile(scores, coverage)))


def predict(net: DockingDistanceNet, x: np.ndarray, wall: np.ndarray) -> np.ndarray:
    """(n, 3) low / median / high [mm] for raw features."""
    net.eval()
    with torch.no_grad():
        out: np.ndarray = net(torch.from_numpy(x), torch.from_numpy(wall)).numpy()
    return out
