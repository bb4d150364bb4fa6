"""Robot-side inference from the TorchScript export alone (no training code, Python 3.8).

predictor = Predictor("runs/model/model.ts")
low, median, high = predictor.predict("straight", {"distance_from_wall": 420.0, ...})
"""

import math
import warnings
from typing import Dict, List, Tuple


class PredictorError(Exception):
    """The model file cannot be loaded or the inputs do not fit it."""


class Predictor:
    def __init__(self, path: str) -> None:
        try:
            import torch
        except ImportError as err:
            raise PredictorError("torch is not installed") from err
        self._torch = torch
        try:
            with warnings.catch_warnings():  # deprecated in torch 2.13, still supported
                warnings.simplefilter("ignore", DeprecationWarning)
                self.module = torch.jit.load(str(path), map_location="cpu")  # type: ignore[no-untyped-call]
        except Exception as err:  # torch raises RuntimeError/ValueError for bad files
            raise PredictorError(f"{path}: not a TorchScript model ({err})") from err
        self.features: List[str] = list(self.module.feature_names)
        self.walls: List[str] = list(self.module.wall_names)
        self._wall_index = {
            w: torch.tensor([i], dtype=torch.int64) for i, w in enumerate(self.walls)
        }
        optional = ("front_setpoint", "initial_front_distance")  # (the latter: 0 = none)
        self._required = {f for f in self.features if f not in optional}
        self.module.eval()

    def predict(self, wall: str, values: Dict[str, float]) -> Tuple[float, float, float]:
        """(low, median, high) docking distance [mm] for one trial's features."""
        if wall not in self.walls:
            raise PredictorError(
                "wall type {!r} not in the model ({})".format(wall, ", ".join(self.walls))
            )
        if not self._required.issubset(values):
            missing = sorted(self._required.difference(values))
            raise PredictorError("missing features: " + ", ".join(missing))
        row = [self._value(f, wall, values) for f in self.features]
        # The export is frozen (its weights are constants), so no autograd context is needed;
        # entering one costs more than the small network's forward pass.
        x = self._torch.tensor([row], dtype=self._torch.float32)
        out = self.module.forward(x, self._wall_index[wall]).tolist()[0]
        # three quantile heads can cross far from the training data; ordered, the interval
        # still holds the median and a space check reads its true upper end
        low, median, high = sorted(float(v) for v in out)
        return low, median, high

    @staticmethod
    def _value(feature: str, wall: str, values: Dict[str, float]) -> float:
        """A feature's input: a straight wall's front setpoint and a missing or NaN initial
        front distance (no reading) are 0, as in training."""
        if feature == "front_setpoint" and wall != "L":
            return 0.0
        value = float(values.get(feature, 0.0))
        return 0.0 if feature == "initial_front_distance" and math.isnan(value) else value
