"""What the network sees and predicts: feature columns, units, and the design matrix."""

from __future__ import annotations

from typing import Any, Sequence, Tuple

import numpy as np

from dataset.records import TRIAL_COLUMNS
from model.errors import ModelError
from nodes.common.names import WALL_TYPES

FEATURES = (
    "distance_from_wall",
    "rotation_angle",
    "distance_setpoint",
    "base_speed",
    "front_setpoint",
    "initial_front_distance",
)
UNITS = {
    "distance_from_wall": "mm",
    "rotation_angle": "rad",
    "distance_setpoint": "mm",
    "base_speed": "rad/s",
    "front_setpoint": "mm (L corner; 0 for a straight wall)",
    "initial_front_distance": "mm (the forward sensors' reading at the start; 0: none)",
    "wall_type": "straight | L (selects the network head)",
    "docking_distance": "mm",
}
# the value of initial_front_distance when the forward sensors read nothing valid at the start
# (a straight wall with nothing ahead, a ride log without forward sensors): below any reading
NO_FRONT_READING = 0.0
TARGET = "docking_distance"
WALL = "wall_type"
# Trials-table columns that are not inputs: identity, provenance, outcome and targets.
NOT_FEATURES = set(TRIAL_COLUMNS) - set(FEATURES)


def check_columns(frame: Any, features: Sequence[str], origin: str) -> None:
    """The frame's feature columns must be exactly the model's (errors name the difference)."""
    columns = set(frame.columns)
    missing = [f for f in (*features, WALL, "trial") if f not in columns]
    extra = sorted(columns - NOT_FEATURES - set(features) - {"trial"})
    if missing or extra:
        parts = []
        if missing:
            parts.append("missing " + ", ".join(missing))
        if extra:
            parts.append("extra " + ", ".join(extra))
        raise ModelError(
            f"{origin}: columns do not match the model's features ({'; '.join(parts)})"
        )


def check_training_data(frame: Any, features: Sequence[str], origin: str) -> None:
    """What training needs of a trials table, each problem named in one line: the feature,
    target, wall and key columns present, numbers where numbers belong, known wall types."""
    need = (*features, TARGET, WALL, "trial", "outcome")
    missing = [c for c in need if c not in frame.columns]
    if missing:
        raise ModelError(f"{origin}: missing columns {', '.join(missing)} (renamed or dropped?)")
    for column in (*features, TARGET):
        values = frame[column]
        if values.dtype.kind in "fiu":  # a numeric column: nothing to look at
            continue
        bad = [i for i, v in enumerate(values) if _as_number(v) is None]
        if bad:
            trial, value = frame["trial"].iloc[bad[0]], values.iloc[bad[0]]
            raise ModelError(
                f"{origin}: column {column}: {len(bad)} of its values are not numbers "
                f"(e.g. {value!r} in trial {trial})"
            )
    unknown = sorted(set(map(str, frame[WALL])) - set(WALL_TYPES))
    if unknown:
        raise ModelError(
            f"{origin}: unknown wall types {', '.join(unknown)} (known: {', '.join(WALL_TYPES)})"
        )


def _as_number(value: Any) -> Any:
    """``value`` as a float, None when it is not a number (NaN counts as a number)."""
    if isinstance(value, bool):
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def design(
    frame: Any, features: Sequence[str], walls: Sequence[str]
) -> Tuple[np.ndarray, np.ndarray]:
    """(X float32 (n, F), wall index int64 (n,)); a straight wall's front setpoint is 0, and
    so is a missing initial front distance (no valid forward reading at the start)."""
    unknown = sorted(set(frame[WALL]) - set(walls))
    if unknown:
        names, known = ", ".join(map(str, unknown)), ", ".join(walls)
        raise ModelError(f"wall types {names} not in the model (trained on {known})")
    x = frame[list(features)].to_numpy(dtype=np.float64, copy=True)
    if "front_setpoint" in features:
        col = list(features).index("front_setpoint")
        x[:, col] = np.where(frame[WALL].to_numpy() == "L", x[:, col], 0.0)
    if "initial_front_distance" in features:
        col = list(features).index("initial_front_distance")
        x[:, col] = np.nan_to_num(x[:, col], nan=NO_FRONT_READING)
    bad = ~np.isfinite(x).all(axis=1)
    if bad.any():
        rows = ", ".join(map(str, frame["trial"].to_numpy()[bad][:3]))
        raise ModelError(f"non-finite feature values in {int(bad.sum())} trials (e.g. {rows})")
    index = np.array([list(walls).index(w) for w in frame[WALL]], dtype=np.int64)
    return x.astype(np.float32), index


def usable(frame: Any, outcomes: Sequence[str], origin: str) -> Any:
    """Trials with a wanted outcome and a finite target; an empty result is an error."""
    if len(frame) == 0:
        raise ModelError(f"{origin}: the dataset has no trials")
    keep = frame[frame["outcome"].isin(list(outcomes)) & np.isfinite(frame[TARGET])]
    if len(keep) == 0:
        raise ModelError(
            f"{origin}: no trial with outcome {', '.join(outcomes)} and a docking distance"
        )
    return keep.reset_index(drop=True)
