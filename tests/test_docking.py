from typing import Optional

import numpy as np
import pytest

from nodes.common.errors import ConfigError
from nodes.control.docking import DockingConfig, DockingController, DockingTargets, Phase


def _controller(n: int = 1, **overrides: object) -> DockingController:

    ctrl = DockingController(DockingConfig().with_values(**overrides), n)
    targets = DockingTargets(
        np.full(n, 500.0), np.full(n, 2.6), np.ones(n, bool), np.full(n, 300.0)
    )
    ctrl.start(targets, np.ones(n, bool))
    return ctrl


def test_front_reading_needs_both_forward_sensors_to_agree() -> None:
    ctrl = _controller(3)
    forward = np.array([[800.0, 805.0], [600.0, np.nan], [400.0, 900.0]])
    front = ctrl._front_reading(forward, np.zeros(3), np.full(3, 500.0))
    assert front[0] == pytest.approx(802.5)
    assert np.isnan(front[1]) and np.isnan(front[2])


def test_forward_beams_on_the_side_wall_are_not_the_end_wall() -> None:
    # axle 500 mm from the side wall, turned 0.3 rad toward it: the left beam (100 mm nearer
    # the wall, 120 mm ahead) meets the side wall at (500 - 100 cos a - 120 sin a) / sin a
    angle = 0.3
    reach = (500.0 - 100.0 * np.cos(angle) - 120.0 * np.sin(angle)) / np.sin(angle)
    ctrl = _controller(3)
    forward = np.array([[reach, reach + 20.0], [reach - 30.0, reach - 10.0], [900.0, 910.0]])
    front = ctrl._front_reading(forward, np.array([angle, angle, angle]), np.full(3, 500.0))
    assert np.isnan(front[0]) and np.isnan(front[1])  # within the margin of the side wall
    assert front[2] == pytest.approx(905.0 * np.cos(angle))  # short of it: the end wall
    turned_away = ctrl._front_reading(forward, np.full(3, -angle), np.full(3, 500.0))
    assert np.isfinite(turned_away).all()
    legacy = _controller(3, reject_side_wall=False)
    assert np.isfinite(legacy._front_reading(forward, np.full(3, angle), np.full(3, 500.0))).all()


def test_a_front_estimate_without_readings_is_forgotten() -> None:
    ctrl = _controller(front_stale_s=0.1)
    side, wheels, none = np.full((1, 2), 350.0), np.array([[2.6, 2.6]]), np.full((1, 2), np.nan)
    ctrl.step(side, np.array([[1000.0, 1000.0]]), wheels, 0.02)
    for _ in range(4):
        _, tel = ctrl.step(side, none, wheels, 0.02)
    assert np.isfinite(tel.front_distance_mm[0])  # dead-reckoned for 0.08 s
    _, tel = ctrl.step(side, none, wheels, 0.02)
    assert np.isnan(tel.front_distance_mm[0])  # 0.1 s unseen: unknown again
    _, tel = ctrl.step(side, np.array([[700.0, 700.0]]), wheels, 0.02)
    assert tel.front_distance_mm[0] == pytest.approx(700.0)  # starts afresh from a new reading


def _drive(
    ctrl: DockingController,
    first: np.ndarray,
    then: np.ndarray,
    steps: int,
    wheel_rad_s: float = 0.0,
) -> np.ndarray:
    """One step on side readings ``first``, ``steps`` more on ``then`` (no forward readings),
    the wheels at ``wheel_rad_s``; returns the estimate [angle, distance, front]."""
    wheels = np.full((1, 2), wheel_rad_s)
    none = np.full((1, 2), np.nan)
    ctrl.step(np.array([first]), none, wheels, 0.02)
    for _ in range(steps):
        ctrl.step(np.array([then]), none, wheels, 0.02)
    estimate: np.ndarray = ctrl.estimate[0].copy()
    return estimate


def _tilted(angle: float) -> list:
    """Side readings of a robot 500 mm from the wall turned by ``angle`` [front, rear]."""
    return [350.0, 350.0 + 195.0 * np.tan(angle)]


def _angle_estimate(averaging: bool, steps: int = 60) -> float:
    """The angle estimate of a robot at rest, parallel (true angle 0) after ``steps`` steps,
    whose first median reading says 0.05 rad and every later one 0."""
    ctrl = _controller(startup_averaging=averaging, angle_from_distance_gain=0.0)
    return float(_drive(ctrl, _tilted(0.05), _tilted(0.0), steps)[0])


def test_startup_averaging_averages_the_first_reading_away() -> None:
    # averaging: the first reading is one of 61 (0.05 / 61); without it, it decays with the
    # 8 s time constant (0.05 * exp(-60 * 0.02 / 8) = 0.043)
    assert abs(_angle_estimate(True)) < 0.002
    assert _angle_estimate(False) > 0.04


def _landing_run(landing_s: float) -> tuple:
    """A robot that starts on the setpoint, parallel: (step it docked at, phase)."""
    ctrl = _controller(landing_time_s=landing_s)
    ctrl.targets.is_l[:] = False
    side = np.full((1, 2), 350.0)  # axle 500 mm from the wall: the setpoint
    for k in range(1, 600):
        ctrl.step(side, np.full((1, 2), np.nan), np.array([[2.6, 2.6]]), 0.02)
        if ctrl.phase[0] >= Phase.DOCKED:
            return k, Phase(ctrl.phase[0])
    return -1, Phase(ctrl.phase[0])


def test_the_landing_lasts_its_time_even_when_settled_early() -> None:
    # settled from the first step: without a landing it docks after the 0.2 s settle; with
    # one it docks when the landing time since the capture band was entered is up
    step, phase = _landing_run(0.0)
    assert phase is Phase.DOCKED and step <= 12
    step, phase = _landing_run(3.0)
    assert phase is Phase.DOCKED and step == pytest.approx(3.0 / 0.02, abs=2)


def _settle_run(settle_straight: bool) -> np.ndarray:
    """A robot on the setpoint turned 0.006 rad (inside the 0.012 rad band) lands for 3 s:
    the wheel speed setpoints of its last steps before it docked [left, right]."""
    ctrl = _controller(landing_time_s=3.0, settle_straight=settle_straight)
    ctrl.targets.is_l[:] = False
    side = np.array([_tilted(0.006)])
    setpoints = []
    while ctrl.phase[0] < Phase.DOCKED and len(setpoints) < 600:
        speeds, _ = ctrl.step(side, np.full((1, 2), np.nan), np.array([[2.6, 2.6]]), 0.02)
        setpoints.append(speeds[0].copy())
    assert Phase(ctrl.phase[0]) is Phase.DOCKED
    return np.array(setpoints[-11:-1])  # the 0.2 s settle (the docked step commands 0)


def test_a_settle_straight_stops_steering_before_the_stop() -> None:
    # the align loop steers against the 0.006 rad to the end; settling straight, both wheels
    # get the base speed for the settle time, so a lagging robot's coast turns it no further
    steered = _settle_run(False)
    assert np.abs(steered[:, 0] - steered[:, 1]).min() > 1e-3
    straight = _settle_run(True)
    assert np.array_equal(straight[:, 0], straight[:, 1])
    assert straight[:, 0] == pytest.approx(2.6)


def _moving_angle_estimate(gain: float) -> float:
    """Angle estimate after 5 s driving parallel at 2.6 rad/s past constant readings, from a
    first reading that said 0.03 rad (no startup averaging, so only the couplings act)."""
    ctrl = _controller(startup_averaging=False, angle_from_distance_gain=gain)
    return float(_drive(ctrl, _tilted(0.03), _tilted(0.0), 250, wheel_rad_s=2.6)[0])


def test_a_distance_that_does_not_change_corrects_the_angle() -> None:
    # an angle of 0.03 rad would move the robot 3.7 mm/s off the wall; the readings say it
    # does not, so with the coupling the angle estimate falls faster than with its own 8 s
    # time constant alone (0.03 exp(-5 / 8) = 0.016)
    alone, coupled = _moving_angle_estimate(0.0), _moving_angle_estimate(0.05)
    assert alone == pytest.approx(0.03 * np.exp(-5.0 / 8.0), rel=0.1)
    assert abs(coupled) < 0.8 * alone


def test_the_distance_comes_from_both_side_readings() -> None:
    # known to be parallel (the angle estimate held at its start, 0), front 340 and rear 360
    # (noise of opposite sign on each): the pair's mean is 350, so the axle is 500 mm from
    # the wall; the front reading with the angle those readings make (0.10 rad) says 479 mm
    held = {"estimator_time_s": 1e6, "startup_averaging": False}
    pair = _drive(_controller(**held), _tilted(0.0), [340.0, 360.0], 20)
    assert pair[1] == pytest.approx(500.0, abs=0.5)
    front = _drive(_controller(**held, pair_distance=False), _tilted(0.0), [340.0, 360.0], 20)
    assert front[1] < 499.0


def test_estimator_dead_reckons_the_front_distance_between_samples() -> None:
    ctrl = _controller()
    side = np.array([[350.0, 350.0]])  # parallel, distance 350 + 150 = 500 mm
    wheels = np.array([[2.6, 2.6]])
    _, first = ctrl.step(side, np.array([[1000.0, 1000.0]]), wheels, 0.02)
    assert first.front_distance_mm[0] == pytest.approx(1000.0)
    _, second = ctrl.step(side, np.array([[np.nan, np.nan]]), wheels, 0.02)
    assert second.front_distance_mm[0] == pytest.approx(1000.0 - 47.3 * 2.6 * 0.02)


def test_wall_lost_after_missing_side_readings() -> None:
    ctrl = _controller(wall_lost_time_s=0.1)
    for _ in range(6):
        speeds, _ = ctrl.step(
            np.full((1, 2), np.nan), np.full((1, 2), np.nan), np.zeros((1, 2)), 0.02
        )
    assert ctrl.phase[0] == Phase.WALL_LOST
    assert speeds.tolist() == [[0.0, 0.0]]


def test_cancel_stops_only_active_robots() -> None:
    ctrl = _controller(2)
    ctrl.stop(Phase.CANCELLED, np.array([True, False]))
    assert ctrl.phase.tolist() == [Phase.CANCELLED, Phase.APPROACH]
    ctrl.stop(Phase.COLLISION, np.array([True, False]))
    assert ctrl.phase[0] == Phase.CANCELLED


def test_bad_controller_values_are_rejected() -> None:
    with pytest.raises(ConfigError, match="stop_rule"):
        DockingConfig().with_values(stop_rule="sometimes")
    with pytest.raises(ConfigError, match="front_estimator_time_s"):
        DockingConfig().with_values(front_estimator_time_s=0.0)
    with pytest.raises(ConfigError, match="unknown fields \\['speed'\\]"):
        DockingConfig().with_values(speed=1.0)


def _run_estimator(lag_s: float, steps: int) -> np.ndarray:
    """A turning robot whose side readings step at step 5: the estimate compares each
    reading with its own value ``lag_s`` ago."""
    ctrl = _controller(measurement_lag_s=lag_s)
    wheels = np.array([[2.4, 2.8]])
    out = []
    for k in range(steps):
        side = np.full((1, 2), 350.0 if k < 5 else 360.0)
        _, telem = ctrl.step(side, np.full((1, 2), np.nan), wheels, 0.02)
        out.append(telem.angle_rad[0])
    return np.array(out)


def test_a_long_measurement_lag_is_honoured_not_capped() -> None:
    # 0.6 s at 50 Hz is 30 steps: more than the history first holds (HISTORY_STEPS = 16);
    # a silent cap would make it behave exactly like a lag of 15 steps
    long, capped = _run_estimator(0.6, 60), _run_estimator(0.3, 60)
    assert not np.allclose(long, capped)
    ctrl = _controller(measurement_lag_s=0.6)
    ctrl.step(np.full((1, 2), 350.0), np.full((1, 2), np.nan), np.zeros((1, 2)), 0.02)
    assert len(ctrl.history) == 31


def test_growing_the_history_keeps_its_order() -> None:
    ctrl = _controller()
    size = len(ctrl.history)
    for k in range(size + 3):  # wrap the ring
        ctrl.history_pos = (ctrl.history_pos + 1) % size
        ctrl.history[ctrl.history_pos] = k
    ctrl._grow_history(size + 10)
    newest = ctrl.history[ctrl.history_pos, 0, 0]
    lag3 = ctrl.history[(ctrl.history_pos - 3) % len(ctrl.history), 0, 0]
    assert (newest, lag3) == (size + 2, size - 1)
    assert np.isnan(ctrl.history[(ctrl.history_pos - size) % len(ctrl.history)]).all()


def test_the_controller_config_is_split_by_concern() -> None:
    from nodes.control.docking import legacy_preset
    from nodes.sim.settings import config_from_mapping

    config = config_from_mapping({"controllers": {"default": {"stop": {"settle_time_s": 0.5}}}})
    assert config.default_controller.stop.settle_time_s == 0.5
    assert config.default_controller.estimator == DockingConfig().estimator
    legacy = legacy_preset()
    assert (legacy.stop.stop_rule, legacy.steering.allocation) == ("legacy", "clamp")
    assert legacy.estimator.estimator_time_s == 0.0 and legacy.distance_pid.kp == 0.001
    # a flat key of the old layout is refused, with the section names it may go in
    with pytest.raises(ConfigError, match="default_controller.settle_time_s: unknown field"):
        config_from_mapping({"controllers": {"default": {"settle_time_s": 0.5}}})


def test_unsafe_goals_are_refused_with_the_limit() -> None:
    safety = DockingConfig().safety
    assert safety.goal_problem(500.0, 2.5) is None
    assert "below the safe minimum 180 mm" in str(safety.goal_problem(100.0, 2.5))
    for speed in (0.0, -1.0, 50.0):
        assert "outside (0, 20] rad/s" in str(safety.goal_problem(500.0, speed))
    assert "finite" in str(safety.goal_problem(float("nan"), 2.5))


@pytest.mark.parametrize(
    ("trials", "message"),
    [
        ({"distance_setpoint_mm": [100.0, 700.0]}, "below the safe minimum"),
        ({"base_speed_rad_s": [0.0, 2.8]}, "outside \\(0, 20\\] rad/s"),
        ({"base_speed_rad_s": [2.5, 50.0]}, "outside \\(0, 20\\] rad/s"),
        ({"distance_mm": [150.0, 850.0]}, "trials.distance_mm: must start >= 180 mm"),
    ],
)
def test_sampled_trials_must_be_safe_for_the_robot(trials: dict, message: str) -> None:
    from nodes.sim.settings import config_from_mapping

    with pytest.raises(ConfigError, match=message):
        config_from_mapping({"trials": trials})


def test_the_tail_limit_keeps_the_rear_corner_off_the_wall() -> None:
    """tail_limit_rad: the rear wall-side corner at the largest angle away from the wall lies
    tail_margin_mm off it; parallel is the limit where even that is too close; no limit where
    no angle reaches the wall."""
    import math

    from nodes.control.docking import SteeringConfig, tail_limit_rad

    steering = SteeringConfig(tail_margin_mm=40.0)
    distance = np.array([300.0, 260.0, 189.0, 150.0, 500.0, np.nan])
    limit = tail_limit_rad(distance, steering)
    corner = 300.0 * np.sin(limit[:2]) + 150.0 * np.cos(limit[:2])
    np.testing.assert_allclose(distance[:2] - corner, 40.0)
    assert limit[1] < limit[0] < 0.5
    assert limit[2] == 0.0 and limit[3] == 0.0  # 150 mm beside the axle: parallel is too close
    assert limit[4] == limit[5] == math.pi / 2  # 335 mm reach: never touches from 500 mm


def test_the_stop_rule_counts_each_wheels_own_run_on() -> None:
    """stop.wheel_coast_s: the turn the wheels still add after a stop is each wheel's speed
    times its own run-on ([0, 0]: both stop_time_s); a bad pair is refused by name."""
    base = DockingConfig()
    same = DockingController(base, 1)
    wheels = np.array([[2.0, 2.0]])
    assert same._coast_turn(wheels)[0] == pytest.approx(0.0)
    own = DockingController(base.with_values(wheel_coast_s=(0.3, 0.5)), 1)
    r, track = base.wheel_radius_mm, base.track_width_mm
    assert own._coast_turn(wheels)[0] == pytest.approx(r * (2.0 * 0.5 - 2.0 * 0.3) / track)
    with pytest.raises(ConfigError, match="wheel_coast_s"):
        base.with_values(wheel_coast_s=(0.3, -1.0))


def _corner_run(
    angle: float, off_mm: float = 0.0, entered: Optional[Phase] = None, **overrides: object
) -> Phase:
    """An L robot turned ``angle``, 400 mm short of its end wall stop at 2.6 rad/s (3.3 s: it
    is still landing when it gets there), that drives along its heading to ``off_mm`` beyond
    the side setpoint there (``entered``: in that phase from the start): the phase it ends in
    (or enters: the trim's)."""
    from nodes.control.geometry import sensor_ranges

    ctrl = _controller(**overrides)
    if entered is not None:
        ctrl._enter(entered, np.ones(1, bool))
    wheels = np.array([[2.6, 2.6]])
    speed = 2.6 * ctrl.config.wheel_radius_mm
    front = 700.0
    stop = 300.0 + speed * ctrl.config.stop.stop_time_s  # (where it stops, about)
    for _ in range(400):
        distance = 500.0 + off_mm + (front - stop) * np.tan(angle)
        side = np.array([sensor_ranges(distance, angle, ctrl.config.layout)], dtype=float)
        ctrl.step(side, np.full((1, 2), front / np.cos(angle)), wheels, 0.02)
        front -= speed * np.cos(angle) * 0.02
        if ctrl.phase[0] >= Phase.DOCKED:
            break
    assert ctrl.phase_time_s[0] < ctrl.config.stop.landing_time_s or ctrl.phase[0] == Phase.TRIM
    return Phase(ctrl.phase[0])


def test_an_l_docking_is_judged_where_it_meets_the_end_wall() -> None:
    # a robot the end wall meets before its landing is over docks if the stop rule's band
    # holds there; one outside it (0.03 rad against 0.012) is unaligned
    assert _corner_run(0.0) is Phase.DOCKED
    assert _corner_run(0.03) is Phase.UNALIGNED
    assert _corner_run(0.0, 3.0) is Phase.UNALIGNED  # (the stop's 2 mm)


def _final_at_end_wall(off_mm: float, **overrides: object) -> Phase:
    """An L robot in FINAL, parallel ``off_mm`` beyond its side setpoint (its side drifted),
    driving into its end wall stop: the phase it ends in."""
    return _corner_run(0.0, off_mm, Phase.FINAL, **overrides)


def test_a_docking_that_ends_beyond_the_docked_bands_is_unaligned() -> None:
    """FINAL ends at the end wall whatever the side distance: docked within the stop's
    docked_distance_band_mm (10 mm) of the setpoint, beyond it unaligned (a retry may take it
    up); 0 judges nothing (the legacy preset, whose own band is the script's)."""
    from nodes.control.docking import legacy_preset

    assert _final_at_end_wall(0.0) is Phase.DOCKED
    assert _final_at_end_wall(8.0) is Phase.DOCKED
    assert _final_at_end_wall(14.0) is Phase.UNALIGNED
    assert _final_at_end_wall(-14.0) is Phase.UNALIGNED
    assert _final_at_end_wall(14.0, docked_distance_band_mm=20.0) is Phase.DOCKED
    assert _final_at_end_wall(40.0, docked_distance_band_mm=0.0) is Phase.DOCKED
    stop = legacy_preset().stop
    assert stop.docked_distance_band_mm == stop.docked_angle_band_rad == 0.0


def test_with_the_trim_an_l_docking_still_landing_is_judged_by_its_distance_alone() -> None:
    """With the trim at rest on, which sets the angle afterwards, a robot still landing when
    the end wall meets it docks (enters the trim) if its distance is within
    corner.end_wall_band_mm (0: the stop's distance tolerance), whatever its angle; with its
    sidestep on, the sidesteps' reach beyond that too."""
    trimmed = {"trim_enabled": True, "end_wall_band_mm": 5.0}
    assert _corner_run(0.05, 4.0, **trimmed) is Phase.TRIM
    assert _corner_run(-0.05, -4.0, **trimmed) is Phase.TRIM
    assert _corner_run(0.0, 6.0, **trimmed) is Phase.UNALIGNED
    assert _corner_run(0.05, 1.0, trim_enabled=True) is Phase.TRIM  # (the stop's 2 mm)
    assert _corner_run(0.0, 3.0, trim_enabled=True) is Phase.UNALIGNED
    # ... and with its sidestep on, beyond that by what its sidesteps reach (trim_max_sidesteps
    # x SIDESTEP_MAX_MM: 2 x 10 mm), which take the rest out at rest (a robot still aligning:
    # one beyond the capture band, still approaching, is unaligned)
    sidestep = {**trimmed, "trim_distance_band_mm": 5.0}
    aligning = Phase.ALIGN
    assert _corner_run(0.05, 24.0, aligning, **sidestep) is Phase.TRIM
    assert _corner_run(0.0, -24.0, aligning, **sidestep) is Phase.TRIM
    assert _corner_run(0.0, 26.0, aligning, **sidestep) is Phase.UNALIGNED
    assert _corner_run(0.0, 16.0, aligning, **sidestep, trim_max_sidesteps=1) is Phase.UNALIGNED
    assert _corner_run(0.0, 16.0, aligning, **trimmed) is Phase.UNALIGNED  # (no sidestep)
    assert _corner_run(0.0, 24.0, **sidestep) is Phase.UNALIGNED  # (approaching)


def test_the_legacy_stop_rule_judges_the_readings_as_they_are() -> None:
    # a robot on the setpoint whose readings differ by 8 mm (< 10: the legacy band) with its
    # right wheel 1 rad/s faster: running on 0.4 s after a stop it would turn 47.3 * 1 * 0.4 /
    # 300 = 0.063 rad (16 mm more between the readings); the legacy script docked it at
    # once, as the legacy preset does; a precise rule with the same coast waits for the turn
    from nodes.control.docking import legacy_preset

    side = np.array([[350.0, 358.0]])
    wheels = np.array([[2.5, 3.5]])
    for config, docks in (
        (legacy_preset().with_values(wheel_coast_s=(0.4, 0.4)), True),
        (DockingConfig().with_values(wheel_coast_s=(0.4, 0.4), angle_tolerance_rad=0.05), False),
    ):
        ctrl = DockingController(config, 1)
        targets = DockingTargets(
            np.full(1, 500.0), np.full(1, 2.5), np.zeros(1, bool), np.full(1, np.nan)
        )
        ctrl.start(targets, np.ones(1, bool))
        for _ in range(20):
            ctrl.step(side, np.full((1, 2), np.nan), wheels, 0.02)
        assert bool(ctrl.phase[0] == Phase.DOCKED) is docks


def test_an_l_near_its_stop_steers_the_angle_it_will_have_at_rest() -> None:
    # the right wheel 0.4 rad/s faster, each running on 0.4 s after the stop: the robot will
    # turn 47.3 * 0.4 * 0.4 / 300 rad more toward the wall. An L in FINAL within its run-in
    # (0.3 s) plus aim_at_rest_s (0.5 s) plus that coast of the front stop, at 123 mm/s,
    # steers that sum; one further out, one still in ALIGN (and the legacy preset) its angle
    ctrl = _controller(3, wheel_coast_s=(0.4, 0.4), stop_time_s=0.4)
    ctrl.phase[:] = [Phase.FINAL, Phase.FINAL, Phase.ALIGN]
    wheels = np.full((3, 2), [2.5, 2.9])
    speed = np.full(3, 2.7 * 47.3)
    reach = speed[0] * (0.3 + 0.5 + 0.4)
    front = 300.0 + np.array([reach - 5.0, reach + 5.0, reach - 5.0])
    steered = ctrl._steered_angle(np.full(3, 0.01), np.ones(3, bool), wheels, front, speed)
    assert steered[0] == pytest.approx(0.01 + 47.3 * 0.4 * 0.4 / 300.0)
    assert steered[1:] == pytest.approx([0.01, 0.01])
    legacy = _controller(1, wheel_coast_s=(0.4, 0.4), aim_at_rest_s=0.0)
    legacy.phase[:] = Phase.FINAL
    angle = legacy._steered_angle(np.full(1, 0.01), np.ones(1, bool), wheels[:1], front[:1], speed)
    assert angle[0] == 0.01


def test_an_angle_error_that_keeps_swinging_halves_the_alignment_output() -> None:
    """align_learn_swings: a robot steering in ALIGN or FINAL whose angle error crosses from
    beyond +align_swing_rad to beyond -align_swing_rad (or back) that many times halves its
    alignment PID's share (again after as many more, down to ALIGN_GAIN_FLOOR); swings inside
    the band, in APPROACH or while not steering do not count; a new start forgets it."""
    from nodes.control.docking import ALIGN_GAIN_FLOOR

    ctrl = _controller(4, align_learn_swings=4)
    ctrl.phase[:] = [Phase.ALIGN, Phase.FINAL, Phase.APPROACH, Phase.ALIGN]
    run = np.array([True, True, True, True])
    swing = [0.1, -0.1, 0.1, -0.1, 0.1]  # four crossings
    small = 0.04  # (the fourth robot's swings stay inside the 0.05 rad band)
    for k, e in enumerate(swing):
        gain = ctrl._learn_swings(np.array([e, e, e, small * np.sign(e)]), run)
        if k < len(swing) - 1:
            assert gain.tolist() == [1.0] * 4
    assert gain.tolist() == [0.5, 0.5, 1.0, 1.0]
    for e in swing[1:] * 8:  # many more: down to the floor, never below
        gain = ctrl._learn_swings(np.full(4, e), ~np.array([False, False, False, True]))
    assert gain.tolist() == [ALIGN_GAIN_FLOOR, ALIGN_GAIN_FLOOR, 1.0, 1.0]
    ctrl.start(ctrl.targets, np.array([True, False, False, False]))
    assert ctrl.align_gain.tolist() == [1.0, ALIGN_GAIN_FLOOR, 1.0, 1.0]
    off = _controller(1)
    assert off.config.steering.align_learn_swings == 0  # (the fixed defaults: off)
