"""Injected faults end in a named state without a collision; the checks stay quiet on
nominal trials; faulty results do not depend on the batch."""

import numpy as np
import pytest

from nodes.common.errors import ConfigError
from nodes.sim.engine import Engine
from nodes.sim.faults import FAULT_NAMES, FaultConfig
from nodes.sim.settings import AgvConfig, config_from_mapping, with_faults
from nodes.sim.summary import summarise
from nodes.simrun.sweep import sample_sweep

FAILURES = {"wall_lost", "sensor_fault", "tracking_fault", "timeout", "unaligned"}


def _run(config: AgvConfig, wall: str, n: int, seed: int, batch=None):
    trials = sample_sweep(config, [wall], n, seed=seed)[0]
    engine = Engine(config.sim, config.controller("default"), config.wheel_loops("default"))
    return engine.run(trials, batch=batch)


@pytest.mark.parametrize(
    "fault, outcome, latency_s",
    [
        ("side-silent", "sensor_fault", 0.2),
        ("side-nan", "wall_lost", 0.2),
        ("wheel-loop-dead", "tracking_fault", 0.2),
        ("wheel-node-dead", "tracking_fault", 0.2),
        ("motor-dead-left", "tracking_fault", 0.2),
        ("side-front-stuck", "sensor_fault", None),
    ],
)
def test_fault_ends_in_its_named_state_without_collision(
    fault: str, outcome: str, latency_s
) -> None:
    config = with_faults(AgvConfig(), [fault])
    results = _run(config, "straight", 12, seed=3)
    summary = summarise([results], 1.0)
    assert summary["collisions"] == 0
    assert set(results.outcome) <= FAILURES | {"docked"}
    assert summary["outcomes"].get(outcome, 0) >= summary["fault_trials"] // 2
    if latency_s is not None:
        assert summary["detection_latency_s"]["max"] <= latency_s
        assert summary["travel_after_fault_mm"]["max"] <= 60.0


@pytest.mark.parametrize("wall", ["straight", "L"])
def test_no_false_fault_on_nominal_trials(wall: str) -> None:
    results = _run(AgvConfig(), wall, 40, seed=11)
    assert results.outcome == ["docked"] * 40


def test_faulty_results_do_not_depend_on_the_batch() -> None:
    config = with_faults(AgvConfig(), ["side-front-stuck", "loop-latency"])
    whole = _run(config, "straight", 5, seed=2)
    one = _run(config, "straight", 5, seed=2, batch=2)
    assert whole.outcome == one.outcome
    assert np.array_equal(whole.docking_distance_mm, one.docking_distance_mm)
    assert np.array_equal(whole.detection_latency_s, one.detection_latency_s, equal_nan=True)


def test_faults_come_from_config_and_are_checked() -> None:
    config = config_from_mapping({"sim": {"faults": [{"name": "side-nan", "onset_s": [2, 3]}]}})
    assert config.sim.faults == (FaultConfig("side-nan", onset_s=(2.0, 3.0)),)
    # --fault keeps a configured fault's settings and adds the others with defaults
    both = with_faults(config, ["side-nan", "wheel-slip"])
    assert [f.name for f in both.sim.faults] == ["side-nan", "wheel-slip"]
    assert both.sim.faults[0].onset_s == (2.0, 3.0)
    with pytest.raises(ConfigError, match="unknown fault 'side-nap'"):
        config_from_mapping({"sim": {"faults": [{"name": "side-nap"}]}})
    with pytest.raises(ConfigError, match="onset_s"):
        config_from_mapping({"sim": {"faults": [{"name": "side-nan", "onset_s": [3, 2]}]}})
    assert len(FAULT_NAMES) == len(set(FAULT_NAMES)) >= 12
