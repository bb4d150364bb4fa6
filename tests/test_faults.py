"""Injected faults end in a named state without a collision; the checks stay quiet on
nominal trials; faulty results do not depend on the batch."""

from pathlib import Path

import numpy as np
import pytest

from nodes.common import topics
from nodes.common.errors import ConfigError
from nodes.control.monitor import MonitorInputs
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
        assert summary["travel_after_fault_mm"]["p95"] <= 30.0


@pytest.mark.parametrize("wall", ["straight", "L"])
def test_no_false_fault_on_nominal_trials(wall: str) -> None:
    results = _run(AgvConfig(), wall, 40, seed=11)
    assert results.outcome == ["docked"] * 40


def test_no_false_fault_with_the_noisier_tfmini() -> None:
    """The readings-vs-odometry tolerance grows with the sensor's noise (tfmini: 20 mm)."""
    config = AgvConfig()
    trials = sample_sweep(config, ["straight"], 60, seed=3)[0]
    engine = Engine(
        config.sim, config.controller("default"), config.wheel_loops("default"), "tfmini"
    )
    outcomes = engine.run(trials).outcome
    assert not {"sensor_fault", "tracking_fault"} & set(outcomes), outcomes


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


def _monitor(n: int, **settings):
    from nodes.control.geometry import SideSensorLayout
    from nodes.control.monitor import FaultMonitor, MonitorConfig

    config = MonitorConfig(**settings)
    return FaultMonitor(config, n, SideSensorLayout(), 47.3, 300.0, 2.5, 0.0)


def _step(monitor, wheels, setpoints, misses=0, pwm=None, readings=None):
    n = len(wheels)
    miss = np.zeros((n, 4), dtype=np.int64)
    miss[:, 2] = misses
    inputs = MonitorInputs(
        np.ones((n, 4), bool),
        miss,
        np.full((n, 2), 500.0) if pwm is None else pwm,
        np.ones(n, bool),
    )
    readings = np.full((n, 4), 300.0) if readings is None else readings
    on = np.ones(n, bool)
    return monitor.step(
        inputs,
        readings,
        np.asarray(wheels, float),
        np.asarray(setpoints, float),
        on,
        ~on,
        np.zeros(n),
        0.02,
    )


def test_a_swing_out_and_back_widens_the_odometry_check_by_the_whole_turn() -> None:
    """Both robots' side readings jump 35 mm after 1.2 s at rest (more than the 25 mm
    tolerance); robot 0 turned in place 0.15 rad out and back just before (net turn 0), as a
    lagging robot swings, and its median-filtered readings lag such a swing at both ends:
    its tolerance grows by the 0.3 rad it turned either way (100 mm per radian; twice the
    yaw's 0.15 rad range in the window), robot 1's does not, and only robot 1 fails."""
    monitor = _monitor(2)
    turn = 0.75 * 300.0 / 47.3  # wheel speed difference of 0.75 rad/s of yaw, in place
    n_steps, faults = 100, np.zeros(2, dtype=bool)
    for k in range(n_steps):
        wheels = np.zeros((2, 2))
        if 60 <= k < 80:  # 10 steps (0.2 s) out, 10 back
            sign = 1.0 if k < 70 else -1.0
            wheels[0] = [-0.5 * sign * turn, 0.5 * sign * turn]
        readings = np.full((2, 4), 300.0 if k < 80 else 335.0)
        _, sensor, _ = _step(monitor, wheels, wheels, readings=readings)
        faults |= sensor
    assert abs(monitor.odometry[0, 2]) < 1e-9
    assert monitor.odometry[0, 3] == pytest.approx(0.3)
    assert faults.tolist() == [False, True]


def test_an_oscillating_robot_widens_the_odometry_check_by_its_range_not_its_swings() -> None:
    """A robot that yaws to and fro by 0.02 rad 12 times in a second (a wheel that oscillates
    about its setpoint: a VC200 profile's draw of 3 rad/s per PWM) turns 0.5 rad either way in
    the 1 s window, which would widen the 25 mm tolerance to 75 mm and hide a side reading
    35 mm off; the tolerance grows by twice its 0.02 rad range, 4 mm: a sensor_fault."""
    monitor = _monitor(1)
    turn = 0.02 / 0.04 * 300.0 / 47.3  # yaw 0.02 rad in 2 steps (0.04 s), in place
    faults = False
    for k in range(100):
        wheels = np.zeros((1, 2))
        if k >= 40:  # 2 steps out, 2 back, from 0.8 s on
            sign = 1.0 if (k // 2) % 2 == 0 else -1.0
            wheels[0] = [-0.5 * sign * turn, 0.5 * sign * turn]
        readings = np.full((1, 4), 300.0 if k < 80 else 335.0)
        _, sensor, _ = _step(monitor, wheels, wheels, readings=readings)
        faults |= bool(sensor[0])
    assert abs(monitor.odometry[0, 2]) < 0.021
    assert faults


def test_one_invalid_side_reading_holds_only_a_fast_robot() -> None:
    """At 4 rad/s (189 mm/s, above fast_speed_mm_s) one invalid reading holds at once; at
    2 rad/s (95 mm/s) it takes max_invalid_readings (2) in a row."""
    monitor = _monitor(2)
    wheels = [[4.0, 4.0], [2.0, 2.0]]
    hold, sensor, tracking = _step(monitor, wheels, wheels, misses=1)
    assert hold.tolist() == [True, False] and not sensor.any() and not tracking.any()
    hold, _, _ = _step(monitor, wheels, wheels, misses=2)
    assert hold.tolist() == [True, True]


def test_tracking_tells_a_slow_wheel_from_a_stalled_one() -> None:
    """Setpoint 6 rad/s: a wheel that follows at 4.6 (the wheel loops' integrators take a
    while above the dead zone) is healthy; one at 0 (a dead motor, a collision) is a
    tracking fault within tracking_time_s of the reference running ahead."""
    monitor = _monitor(2)
    first = None
    for k in range(40):
        pwm = np.full((2, 2), 480.0 + k)  # a live, changing output
        _, _, tracking = _step(monitor, [[4.6, 4.6], [0.0, 0.0]], [[6.0, 6.0]] * 2, pwm=pwm)
        assert not tracking[0]
        if tracking[1] and first is None:
            first = k * 0.02
    assert first is not None and first <= 0.3


def test_a_starting_wheel_gets_tracking_start_s_before_it_counts_as_stalled() -> None:
    """tracking_start_s 0.4 (a profile whose wheel loops search their dead zones): robot 0's
    wheels stand 0.3 s at the start, then follow: healthy (without the allowance a tracking
    fault within 0.3 s); robot 1's never turn: a tracking fault once the 0.4 s are over;
    robot 2's follow from the start and stall at 1 s: a tracking fault as quickly as
    without the allowance (it followed once)."""
    first = {}
    for start_s in (0.4, 0.0):
        monitor = _monitor(3, tracking_start_s=start_s)
        for k in range(80):
            t = k * 0.02
            wheels = [[3.0 if t >= 0.3 else 0.0] * 2, [0.0, 0.0], [3.0 if t < 1.0 else 0.0] * 2]
            pwm = np.full((3, 2), 400.0 + k)  # a live, changing output
            _, _, tracking = _step(monitor, wheels, [[3.0, 3.0]] * 3, pwm=pwm)
            for i in np.flatnonzero(tracking):
                first.setdefault((start_s, int(i)), t)
    assert (0.4, 0) not in first and first[(0.0, 0)] <= 0.3
    assert 0.4 <= first[(0.4, 1)] <= 0.5
    assert first[(0.4, 2)] == first[(0.0, 2)] <= 1.2


def test_tracking_tells_a_start_overshoot_from_a_runaway_wheel() -> None:
    """Setpoint 2.5 rad/s: a wheel at 5 (a wheel loop's start overshoot) is healthy; one at
    9 (more than 2 x the setpoint + 2 rad/s: a motor far stronger than its loop was tuned
    for) is a tracking fault, 'runs away', after runaway_time_s (0.1 s); one that slows
    down from 9 as its setpoint dropped from 9 follows the reference and is healthy."""
    from nodes.control.monitor import REASONS, RUNAWAY

    monitor = _monitor(3)
    for k in range(10):  # the reference reaches the setpoints first
        pwm = np.full((3, 2), 470.0 + k)  # a live, changing output
        wheels = [[2.5, 2.5], [2.5, 2.5], [9.0, 9.0]]
        _step(monitor, wheels, [[2.5, 2.5], [2.5, 2.5], [9.0] * 2], pwm=pwm)
    hits = []
    for k in range(10):
        slowing = 9.0 - 0.4 * k  # within the reference's 0.15 s lag of the new setpoint
        wheels = [[5.0, 5.0], [9.0, 2.5], [slowing, slowing]]
        pwm = np.full((3, 2), 480.0 + k)
        _, _, tracking = _step(monitor, wheels, [[2.5, 2.5]] * 3, pwm=pwm)
        hits.append(tracking.tolist())
    assert not any(h[0] or h[2] for h in hits), (hits, monitor.reason)
    first = next(k for k, h in enumerate(hits) if h[1])
    assert 3 <= first <= 5  # 0.1 s at 0.02 s steps, once the reference has come down
    assert (
        REASONS[int(monitor.reason[1])] == REASONS[RUNAWAY] == "wheel runs away from its setpoint"
    )


def _first_tracking_faults(wheels_at, setpoint: float, steps: int, **settings) -> list:
    """The step (0.02 s each) of each robot's first tracking fault (None: none), its wheels
    at ``wheels_at(k)`` (one speed per robot, both wheels) for a constant ``setpoint``, after
    the reference has settled at the setpoint."""
    n = len(wheels_at(0))
    monitor = _monitor(n, **settings)
    for k in range(20):  # the reference settles, the wheels follow
        _step(monitor, [[setpoint] * 2] * n, [[setpoint] * 2] * n, pwm=np.full((n, 2), 470.0 + k))
    first: list = [None] * n
    for k in range(steps):
        wheels = [[w, w] for w in wheels_at(k)]
        pwm = np.full((n, 2), 480.0 + k)  # a live, changing output
        _, _, tracking = _step(monitor, wheels, [[setpoint] * 2] * n, pwm=pwm)
        for i in np.flatnonzero(tracking):
            first[i] = k if first[i] is None else first[i]
    return first


def test_a_wheel_that_closes_on_its_setpoint_is_slow_not_stalled() -> None:
    """Setpoint 6 rad/s, the wheels fall to 1 rad/s: robot 0's wheel then climbs back at
    0.1 rad/s per step (5 rad/s^2: a weak motor whose loop is still lifting its PWM) and is
    healthy, as tracking_progress_rad_s (0.3) sees it close in; robot 1's stays at 1 (a stall,
    a collision) and robot 2's sinks on to 0 (a dying motor): tracking faults within
    tracking_time_s (0.1 s) of falling short, as they are without the rule."""

    def wheels(k: int) -> list:
        return [min(1.0 + 0.1 * k, 6.0), 1.0, max(1.0 - 0.1 * k, 0.0)]

    first = _first_tracking_faults(wheels, 6.0, 40)
    assert first[0] is None and first[1] is not None and first[2] is not None
    assert max(first[1], first[2]) <= 6
    without = _first_tracking_faults(wheels, 6.0, 40, tracking_progress_rad_s=0.0)
    assert without[0] is not None and without[1:] == first[1:]


def test_a_wheel_reined_in_from_a_runaway_is_not_one() -> None:
    """Setpoint 2.5 rad/s, the wheels jump to 12 (a high-gain motor started past its dead
    zone): robot 0's then slows by 0.4 rad/s per step as its loop lowers the PWM, healthy;
    robot 1's stays at 12 (a driver that runs on) and robot 2's speeds on (a motor far
    stronger than its loop): 'runs away' after runaway_time_s, as without the rule."""

    def wheels(k: int) -> list:
        return [max(12.0 - 0.4 * k, 2.5), 12.0, min(12.0 + 0.3 * k, 20.0)]

    first = _first_tracking_faults(wheels, 2.5, 40)
    assert first[0] is None and first[1] is not None and first[2] is not None
    assert max(first[1], first[2]) <= 6
    without = _first_tracking_faults(wheels, 2.5, 40, tracking_progress_rad_s=0.0)
    assert without[0] is not None and without[1:] == first[1:]


@pytest.mark.parametrize(
    "fault, silenced, kept",
    [
        ("side-silent", topics.range_topics("pololu")[2], topics.range_topics("pololu")[0]),
        ("wheel-node-dead", topics.LEFT_PWM, topics.LEFT_SETPOINT),
    ],
)
def test_bags_hold_only_what_was_published(
    tmp_path: Path, fault: str, silenced: str, kept: str
) -> None:
    """A silenced channel's readings, a dead wheel loop's PWM: not in the bag after the onset,
    as on the robot (the bag is what the nodes saw, not what the simulator computed)."""
    from rosbags.highlevel import AnyReader

    from nodes.simrun.cli import main

    out = tmp_path / "run"
    argv = ["run", "--wall", "straight", "--trials", "1", "--fault", fault, "--out", str(out)]
    assert main([*argv, "--quiet", "--no-scan"]) == 0
    with AnyReader([out / "straight_00000.bag"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        ends = {c.topic: max(t for _, t, _ in reader.messages([c])) for c in reader.connections}
    assert counts[silenced] > 0 and ends[silenced] < ends[kept] - 0.2e9, (counts, ends)


def test_late_pwm_holds_with_the_motor_stop_and_a_dead_loop_faults() -> None:
    """No PWM for 3 steps (a loaded machine): held, the motor stop set, then released; for
    6 steps (more than output_stale_s): tracking_fault."""
    monitor = _monitor(1)

    def run(silent_steps: int) -> list:
        states = []
        for k in range(silent_steps + 2):
            arrived = not (0 < k <= silent_steps)
            inputs = MonitorInputs(
                np.ones((1, 4), bool),
                np.zeros((1, 4), np.int64),
                np.array([[500.0 + k, 500.0 - k]]),
                np.array([arrived]),
            )
            hold, _, tracking = monitor.step(
                inputs,
                np.full((1, 4), 300.0),
                np.full((1, 2), 3.0),
                np.full((1, 2), 3.0),
                np.ones(1, bool),
                np.zeros(1, bool),
                np.zeros(1),
                0.02,
            )
            states.append((bool(hold[0]), bool(monitor.output_hold[0]), bool(tracking[0])))
        return states

    late = run(3)
    assert late[3] == (True, True, False) and late[-1] == (False, False, False)
    assert not any(t for _, _, t in late)
    monitor.reset(np.ones(1, bool))
    assert any(t for _, _, t in run(6))
