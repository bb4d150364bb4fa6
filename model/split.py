"""Split trials (never rows) into train / validation / test, seeded, per wall type."""

from __future__ import annotations

from typing import Dict, List, Sequence, Tuple

import numpy as np

from model.errors import ModelError

SPLITS = ("train", "val", "test")


def split_trials(
    keys: Sequence[str], walls: Sequence[str], fractions: Tuple[float, float, float], seed: int
) -> Dict[str, List[str]]:
    """Each wall type's trials shuffled by ``seed`` and cut by ``fractions`` (sum 1)."""
    if len(fractions) != 3 or min(fractions) <= 0 or abs(sum(fractions) - 1.0) > 1e-9:
        raise ModelError(
            f"split fractions must be three positive numbers summing to 1: {fractions}"
        )
    if len(set(keys)) != len(keys):
        raise ModelError("trial keys are not unique: a trial would sit in two splits")
    out: Dict[str, List[str]] = {name: [] for name in SPLITS}
    for code, wall in enumerate(sorted(set(walls))):
        members = sorted(k for k, w in zip(keys, walls) if w == wall)
        order = np.random.default_rng([seed, code]).permutation(len(members))
        n_train = int(round(fractions[0] * len(members)))
        n_val = int(round(fractions[1] * len(members)))
        cuts = {
            "train": order[:n_train],
            "val": order[n_train : n_train + n_val],
            "test": order[n_train + n_val :],
        }
        for name, idx in cuts.items():
            out[name] += [members[i] for i in idx]
    for name in SPLITS:
        if not out[name]:
            raise ModelError(f"too few trials ({len(keys)}) for a non-empty {name} split")
        out[name].sort()
    return out
