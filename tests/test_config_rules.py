"""Declarative field rules (nodes.common.config): each number's check is declared with it."""

import dataclasses
import math

import pytest

from nodes.common.config import check_fields, non_negative, positive, probability, span
from nodes.common.errors import ConfigError
from nodes.control.docking import DockingConfig
from nodes.sim.robot import RobotConfig
from nodes.sim.sensors import RangeSensorConfig
from nodes.sim.trials import TrialSamplingConfig


@dataclasses.dataclass(frozen=True)
class Example:
    rate_hz: float = positive(10.0)
    lag_s: float = non_negative(0.0)
    share: float = probability(0.5)
    window: tuple = span((1.0, 2.0))
    free: float = -3.0  # no rule

    def __post_init__(self) -> None:
        check_fields(self)


@pytest.mark.parametrize(
    ("values", "field"),
    [
        ({"rate_hz": 0.0}, "rate_hz: must be a positive number"),
        ({"rate_hz": math.inf}, "rate_hz: must be a positive number"),
        ({"lag_s": -0.1}, "lag_s: must be >= 0"),
        ({"share": 1.5}, "share: must be a probability"),
        ({"window": (3.0, 2.0)}, r"window: must be \[low, high\]"),
    ],
)
def test_each_rule_names_its_field(values: dict, field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        Example(**values)


def test_fields_without_a_rule_take_anything_and_defaults_pass() -> None:
    assert Example(free=-1e9).free == -1e9


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: RobotConfig(wheel_radius_mm=0.0), "wheel_radius_mm"),
        (lambda: RangeSensorConfig(dropout_probability=2.0), "dropout_probability"),
        (lambda: TrialSamplingConfig(base_speed_rad_s=(2.8, 2.5)), "base_speed_rad_s"),
        (lambda: DockingConfig().with_values(median_window=0), "median_window"),
        (lambda: DockingConfig().with_values(settle_time_s=-1.0), "settle_time_s"),
    ],
)
def test_the_config_classes_declare_their_rules(build: object, field: str) -> None:
    with pytest.raises(ConfigError, match=f"^{field}: "):
        build()  # type: ignore[operator]
