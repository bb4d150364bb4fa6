"""The model's configs, by concern (no torch: CLIs take their defaults from here).

``NetworkConfig`` is the network's shape (what a checkpoint needs to rebuild it);
``TrainerConfig`` how it is fitted; ``TrainConfig`` both, as ``agv-model train`` records them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any, Dict, Tuple

from model.errors import ModelError
from model.features import FEATURES


def _check(checks: Dict[str, bool], config: Any) -> None:
    bad = [name for name, ok in checks.items() if not ok]
    if bad:
        raise ModelError(f"bad {type(config).__name__}: {', '.join(bad)} ({asdict(config)})")


ACTIVATIONS = ("relu", "silu")
SCHEDULES = ("onecycle", "constant")


@dataclass(frozen=True)
class NetworkConfig:
    hidden: Tuple[int, ...] = (128, 128, 128)
    quantiles: Tuple[float, float, float] = (0.05, 0.5, 0.95)
    features: Tuple[str, ...] = FEATURES
    activation: str = "silu"  # checkpoints without it are the earlier ReLU networks

    def __post_init__(self) -> None:
        ordered = list(self.quantiles) == sorted(self.quantiles)
        _check(
            {
                "hidden": len(self.hidden) >= 1 and all(h >= 1 for h in self.hidden),
                "quantiles": ordered and len(self.quantiles) == 3,
                "features": len(self.features) >= 1,
                "activation": self.activation in ACTIVATIONS,
            },
            self,
        )


@dataclass(frozen=True)
class TrainerConfig:
    interval: float = 0.9  # nominal coverage of [low, high] after calibration
    learning_rate: float = 3e-3  # the peak of a one-cycle schedule
    batch_size: int = 128
    max_epochs: int = 800  # one-cycle: the cycle's length, always run in full
    patience: int = 40  # constant schedule only: early stopping
    schedule: str = "onecycle"
    split: Tuple[float, float, float] = (0.7, 0.15, 0.15)
    seed: int = 0
    outcomes: Tuple[str, ...] = ("docked",)
    threads: int = 1

    def __post_init__(self) -> None:
        _check(
            {
                "learning_rate": self.learning_rate > 0,
                "batch_size": self.batch_size >= 1,
                "max_epochs": self.max_epochs >= 1,
                "patience": self.patience >= 1,
                "interval": 0 < self.interval < 1,
                "threads": self.threads >= 1,
                "schedule": self.schedule in SCHEDULES,
            },
            self,
        )


@dataclass(frozen=True)
class TrainConfig:
    network: NetworkConfig = field(default_factory=NetworkConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)

    @classmethod
    def of(cls, **values: Any) -> TrainConfig:
        """Defaults with the named fields of either part replaced (``hidden=(16,)``, ...)."""
        network = {k: v for k, v in values.items() if k in NetworkConfig.__dataclass_fields__}
        trainer = {k: v for k, v in values.items() if k in TrainerConfig.__dataclass_fields__}
        unknown = set(values) - set(network) - set(trainer)
        if unknown:
            raise ModelError(f"unknown training config fields: {', '.join(sorted(unknown))}")
        base = cls()
        return cls(replace(base.network, **network), replace(base.trainer, **trainer))

    def as_dict(self) -> Dict[str, Any]:
        """Plain JSON form (tuples become lists), as checkpoints record it."""

        def plain(part: Any) -> Dict[str, Any]:
            return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(part).items()}

        return {"network": plain(self.network), "trainer": plain(self.trainer)}
