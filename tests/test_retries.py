"""Retries in the pure core: a failed attempt backs the robot off and approaches again; they
change nothing on nominal trials, recover from faults that clear, end a fault that stays in
its named state, and never collide."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nodes.control.docking import Phase, is_active
from nodes.sim.engine import Engine
from nodes.sim.settings import AgvConfig, load_config, with_faults
from nodes.sim.summary import summarise
from nodes.simrun.sweep import sample_sweep

PROFILES = Path(__file__).resolve().parent.parent / "config" / "robots"


def _engine(config: AgvConfig, retries: int, docking=None) -> Engine:
    """The engine of ``config``'s default controller (or ``docking``) with ``retries``."""
    controller = config.controller("default") if docking is None else docking
    return Engine(config.sim, controller, config.wheel_loops("default"), "pololu", retries)


def _run(config: AgvConfig, wall: str, n: int, seed: int, retries: int, batch=None):
    trials = sample_sweep(config, [wall], n, seed=seed)[0]
    return _engine(config, retries).run(trials, batch=batch)


@pytest.mark.parametrize("wall", ["straight", "L"])
def test_nominal_trials_are_the_same_with_retries(wall: str) -> None:
    none, three = (_run(AgvConfig(), wall, 30, 5, r) for r in (0, 3))
    assert none.outcome == three.outcome == ["docked"] * 30
    np.testing.assert_array_equal(none.docking_distance_mm, three.docking_distance_mm)
    assert not three.retries.any()


def test_a_short_silence_is_recovered_by_a_retry() -> None:
    config = with_faults(AgvConfig(), ["side-silent-short"])
    none, three = (_run(config, "straight", 40, 2, r) for r in (0, 3))
    docked = [sum(o == "docked" for o in r.outcome) for r in (none, three)]
    assert docked[1] >= docked[0] + 10, docked
    assert three.retries.max() >= 1 and three.retries.max() <= 3
    assert summarise([three], 1.0)["collisions"] == 0
    retried = three.retries > 0
    docked_retried = retried & three.docked
    assert docked_retried.sum() >= 0.8 * retried.sum()
    # a retried docking is as precise as a first-time one
    assert np.abs(three.distance_error_mm[docked_retried]).max() <= 5.0


def test_a_fault_that_stays_still_ends_in_its_state_at_rest() -> None:
    config = with_faults(AgvConfig(), ["side-silent"])
    results = _run(config, "straight", 20, 4, 3)
    assert set(results.outcome) <= {"sensor_fault", "docked"}
    assert "sensor_fault" in results.outcome and not results.collided.any()


def test_retried_results_do_not_depend_on_the_batch() -> None:
    config = with_faults(AgvConfig(), ["wheel-slip-burst"])
    one, many = (_run(config, "L", 16, 6, 2, batch=b) for b in (16, 5))
    assert one.outcome == many.outcome
    np.testing.assert_array_equal(one.retries, many.retries)
    np.testing.assert_allclose(one.docking_distance_mm, many.docking_distance_mm)


def test_backoff_is_an_active_phase_but_not_a_final_one() -> None:
    assert is_active(np.array([Phase.BACKOFF]))[0] and not Phase.BACKOFF.final
    assert Phase.TIMEOUT.final and not is_active(np.array([Phase.DOCKED]))[0]


def test_retries_on_drawn_motors_do_not_run_off_the_wall() -> None:
    """vc200.yaml draws each trial's motors: on some (slow or lopsided) a straight wall's
    back-off held to the undock's 0.03 rad hunted along the wall until the wall ended behind
    the robot (`wall_lost`: 56 of 1000 with --max-retries 2, against none without); done at
    its staging distance within retry_staging_angle_rad, none of these trials loses the wall
    and retries dock at least as many as none."""
    config = load_config(PROFILES / "vc200.yaml")
    # trials of seed 0 that back off as the profile is tuned now (its corridor exits held
    # 2 s; 243 and 294 time out without retries) and a slow draw (20, lag 3.8 s) that spun in
    # its trim after two back-offs when they were held 1 s and its brake learnt only from
    # 0.3 rad/s backward
    picked = [17, 20, 49, 243, 294]
    trials = sample_sweep(config, ["straight"], 300, seed=0)[0].subset(np.array(picked))
    results = {retries: _engine(config, retries).run(trials) for retries in (0, 2)}
    assert "wall_lost" not in results[2].outcome, results[2].outcome
    assert results[2].retries.any()
    assert results[2].docked.sum() >= results[0].docked.sum(), (
        results[0].outcome,
        results[2].outcome,
    )
    assert not results[2].collided.any()


def test_a_scattering_robot_s_corridor_exit_must_last_before_it_backs_off() -> None:
    """vc200-identified.yaml's wheels scatter its heading: its ALIGN swings past the retry
    corridor's 0.15 rad and back, and backing off at once retried 16 of these 24 trials. Its
    tune holds a corridor exit for 1 s: few back off, and retries dock at least as many as
    none."""
    import dataclasses

    config = load_config(PROFILES / "vc200-identified.yaml")
    docking = config.controller("default")
    assert docking.retry.retry_corridor_hold_s == pytest.approx(1.0)
    trials = sample_sweep(config, ["straight"], 24, seed=0)[0]
    at_once = dataclasses.replace(
        docking, retry=dataclasses.replace(docking.retry, retry_corridor_hold_s=0.0)
    )
    runs = {"none": (docking, 0), "at once": (at_once, 2), "held": (docking, 2)}
    results = {k: _engine(config, r, c).run(trials) for k, (c, r) in runs.items()}
    retried = {k: int((r.retries > 0).sum()) for k, r in results.items() if k != "none"}
    assert retried["held"] <= retried["at once"] // 2, retried
    assert results["held"].docked.sum() >= results["none"].docked.sum()
    assert not any(r.collided.any() for r in results.values())
