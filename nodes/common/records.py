"""Records that travel between the parts, each defined once (pure).

``TrialResult`` is the /trial/result object of a trial bag: written by both drivers (the
headless recorder, the ROS trial runner) and read by the dataset builder through this class.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional

OUTCOME_UNKNOWN = "unknown"


def _optional(value: Any) -> Optional[float]:
    """A JSON number or null: NaN and inf become None."""
    if value is None:
        return None
    number = float(value)
    return number if math.isfinite(number) else None


@dataclass(frozen=True)
class TrialResult:
    """How one trial ended; errors from the true pose at rest (None where not measured)."""

    outcome: str
    docking_time_s: Optional[float]
    docking_distance_mm: Optional[float]
    distance_error_mm: Optional[float]
    angle_error_rad: Optional[float]
    front_error_mm: Optional[float]  # L corner only
    collided: bool

    @classmethod
    def of(cls, outcome: str, collided: bool, **numbers: Any) -> TrialResult:
        """A result from plain numbers (NaN, inf or None: not measured)."""
        return cls(
            outcome=str(outcome),
            collided=bool(collided),
            **{k: _optional(v) for k, v in numbers.items()},
        )

    def to_json(self) -> Dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> TrialResult:
        """The result in a bag; a missing outcome reads as ``unknown``, a missing number as
        not measured. A value of the wrong type raises ValueError naming the field."""
        numbers = {}
        for f in dataclasses.fields(cls):
            if f.name in ("outcome", "collided"):
                continue
            try:
                numbers[f.name] = _optional(data.get(f.name))
            except (TypeError, ValueError) as err:
                raise ValueError(f"{f.name}: not a number ({data.get(f.name)!r})") from err
        return cls(
            outcome=str(data.get("outcome", OUTCOME_UNKNOWN)),
            collided=bool(data.get("collided", False)),
            **numbers,
        )
