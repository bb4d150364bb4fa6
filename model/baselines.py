"""Baselines fitted on the model's own training split, per wall type: the mean, a linear
regression and gradient boosting (scikit-learn), so the network is compared like for like."""

from __future__ import annotations

from typing import Any, Dict

import numpy as np

NAMES = ("mean", "linear", "gradient_boosting")


def _make(name: str, seed: int) -> Any:
    from sklearn.dummy import DummyRegressor
    from sklearn.ensemble import HistGradientBoostingRegressor
    from sklearn.linear_model import LinearRegression

    if name == "mean":
        return DummyRegressor(strategy="mean")
    if name == "linear":
        return LinearRegression()
    return HistGradientBoostingRegressor(random_state=seed)


def fit_predict(
    train_x: np.ndarray,
    train_wall: np.ndarray,
    train_y: np.ndarray,
    x: np.ndarray,
    wall: np.ndarray,
    seed: int,
) -> Dict[str, np.ndarray]:
    """{baseline: predictions for (x, wall)}; one model per wall index."""
    out = {name: np.full(len(x), np.nan) for name in NAMES}
    for w in np.unique(wall):
        fit_rows, rows = train_wall == w, wall == w
        for name in NAMES:
            model = _make(name, seed).fit(train_x[fit_rows], train_y[fit_rows])
            out[name][rows] = model.predict(x[rows])
    return out
