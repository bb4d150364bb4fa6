"""Optional docking-distance prediction for the docking node (no rospy; torch only if used).

``DockingPrediction`` loads a TorchScript model exported by ``agv-model train`` and, at the
start of a docking, predicts the docking distance with its 90 % interval from the side
readings the node holds, the setpoints and the base speed; a docking whose upper bound
exceeds ``max_docking_distance_mm`` is refused. Without a model path, or without torch, it is
off and says why once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

from nodes.control.geometry import get_angle, get_distance_from_wall


@dataclass(frozen=True)
class Prediction:
    low_mm: float
    median_mm: float
    high_mm: float


class PredictionUnavailable(Exception):
    """The model file was named but cannot be used (the node treats it as a bad param)."""


class DockingPrediction:
    def __init__(self, model_path: str) -> None:
        self.predictor = None
        self.off_reason = ""
        if not model_path:
            self.off_reason = "no ~model_path"
            return
        try:
            import torch  # noqa: F401
        except ImportError:
            self.off_reason = "torch is not installed"
            return
        from model.predictor import Predictor, PredictorError

        try:
            self.predictor = Predictor(model_path)
        except PredictorError as err:
            raise PredictionUnavailable(str(err)) from err

    @property
    def enabled(self) -> bool:
        return self.predictor is not None

    def predict(
        self,
        wall: str,
        side_mm: Tuple[float, float],
        distance_setpoint_mm: float,
        base_speed_rad_s: float,
        front_setpoint_mm: float,
        initial_front_mm: float = math.nan,
    ) -> Optional[Prediction]:
        """The prediction, or None when the side readings are not valid yet;
        ``initial_front_mm``: the forward sensors' reading now (NaN: none valid)."""
        front, rear = side_mm
        if self.predictor is None or not (math.isfinite(front) and math.isfinite(rear)):
            return None
        values = {
            "distance_from_wall": float(get_distance_from_wall(front, rear)),
            "rotation_angle": float(get_angle(rear - front)),
            "distance_setpoint": distance_setpoint_mm,
            "base_speed": base_speed_rad_s,
            "front_setpoint": front_setpoint_mm,
            "initial_front_distance": initial_front_mm,
        }
        return Prediction(*self.predictor.predict(wall, values))

    @staticmethod
    def refusal(
        prediction: Prediction, max_mm: float, limit_name: str = "~max_docking_distance_mm"
    ) -> Optional[str]:
        """Why a docking with this prediction must not start (upper bound above ``max_mm``,
        the limit called ``limit_name``)."""
        if prediction.high_mm > max_mm:
            return (
                f"predicted docking distance {prediction.median_mm:.0f} mm, upper bound "
                f"{prediction.high_mm:.0f} mm exceeds {limit_name} {max_mm:.0f}"
            )
        return None
