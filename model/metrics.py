"""Error metrics of docking-distance predictions, overall and by group."""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

SPEED_BINS = ((-np.inf, 2.6, "< 2.60"), (2.6, 2.7, "2.60-2.70"), (2.7, np.inf, ">= 2.70"))


def errors(
    pred: np.ndarray, actual: np.ndarray, interval: Optional[np.ndarray] = None
) -> Dict[str, float]:
    """MAE, RMSE, p95 |error| [mm], mean relative error, interval coverage (when given)."""
    err = pred - actual
    out = {
        "n": int(len(actual)),
        "mae_mm": float(np.abs(err).mean()),
        "rmse_mm": float(np.sqrt((err**2).mean())),
        "p95_abs_error_mm": float(np.percentile(np.abs(err), 95)),
        "mean_relative_error": float((np.abs(err) / np.maximum(np.abs(actual), 1e-9)).mean()),
        "bias_mm": float(err.mean()),
    }
    if interval is not None:
        inside = (actual >= interval[:, 0]) & (actual <= interval[:, 1])
        out["interval_coverage"] = float(inside.mean())
        out["interval_width_mm"] = float((interval[:, 1] - interval[:, 0]).mean())
    return out


def grouped(
    pred: np.ndarray, actual: np.ndarray, frame: Any, interval: Optional[np.ndarray] = None
) -> Dict[str, Any]:
    """Metrics overall, by wall type and by base-speed bin."""

    def pick(mask: np.ndarray) -> Dict[str, float]:
        return errors(pred[mask], actual[mask], None if interval is None else interval[mask])

    walls = frame["wall_type"].to_numpy()
    speeds = frame["base_speed"].to_numpy()
    out: Dict[str, Any] = {
        "overall": pick(np.ones(len(actual), dtype=bool)),
        "by_wall_type": {},
        "by_base_speed": {},
    }
    for wall in sorted(set(walls)):
        out["by_wall_type"][str(wall)] = pick(walls == wall)
    for low, high, label in SPEED_BINS:
        mask = (speeds >= low) & (speeds < high)
        if mask.any():
            out["by_base_speed"][label] = pick(mask)
    return out
