import numpy as np
import pytest

from nodes.control.wheels import WheelControlConfig, WheelController, apply_min_speed


def test_min_speed_raises_small_setpoints_and_keeps_zero() -> None:
    out = apply_min_speed(np.array([0.0, 1.0, -1.0, 3.0]), 2.5)
    assert out.tolist() == [0.0, 2.5, -2.5, 3.0]


def test_offset_added_in_direction_of_motion() -> None:
    wheel = WheelController(WheelControlConfig().right, 2)
    pwm = wheel.compute_pwm(np.array([3.0, -3.0]), np.zeros(2), 0.02)
    # P 6*3 = 18, I 5*3*0.02 = 0.3, D 0 -> 18.3 + 450 offset
    assert pwm.tolist() == [pytest.approx(468.3), pytest.approx(-468.3)]


def test_wrong_sign_output_is_cut_to_zero() -> None:
    wheel = WheelController(WheelControlConfig().left, 1)
    # measured far above the setpoint: PID output negative while driving forward
    assert wheel.compute_pwm(np.array([3.0]), np.array([10.0]), 0.02)[0] == 0.0


def test_zero_setpoint_gives_zero_pwm_and_resets() -> None:
    wheel = WheelController(WheelControlConfig().left, 1)
    wheel.compute_pwm(np.array([3.0]), np.array([0.0]), 0.02)
    assert wheel.compute_pwm(np.array([0.0]), np.array([2.0]), 0.02)[0] == 0.0
    assert wheel.pid.integral[0] == 0.0
    # the speed filter starts afresh too, from the measured speed, its history dropped
    assert wheel.filtered[0] == 2.0


def test_pwm_is_limited() -> None:
    wheel = WheelController(WheelControlConfig().left, 1)
    assert wheel.compute_pwm(np.array([300.0]), np.array([0.0]), 0.02)[0] == 1000.0


def test_measurement_filter_smooths_the_measured_speed() -> None:
    cfg = WheelControlConfig().left
    assert cfg.measurement_filter_s == pytest.approx(0.03)
    wheel = WheelController(cfg, 1)
    wheel.compute_pwm(np.array([3.0]), np.array([2.0]), 0.02)
    wheel.compute_pwm(np.array([3.0]), np.array([4.0]), 0.02)
    alpha = 0.02 / (0.03 + 0.02)
    assert wheel.filtered[0] == pytest.approx(2.0 + alpha * 2.0)


def test_legacy_wheel_loops_have_no_filter() -> None:
    from nodes.control.wheels import legacy_wheels

    legacy = legacy_wheels()
    assert legacy.left.measurement_filter_s == 0.0 and legacy.right.measurement_filter_s == 0.0
    assert legacy.left.pid == WheelControlConfig().left.pid


@pytest.mark.parametrize("filters", [(0.03, 0.03), (0.0, 0.0), (0.03, 0.0)])
def test_wheel_pair_matches_two_single_wheel_loops(filters: tuple) -> None:
    """The pair runs both wheels in one set of (N, 2) operations; each column must give
    exactly what a loop of its own wheel gives, with or without (or with one) speed filter."""
    from dataclasses import replace

    from nodes.control.wheels import WheelPair

    base = WheelControlConfig()
    cfg = WheelControlConfig(
        left=replace(base.left, measurement_filter_s=filters[0]),
        right=replace(base.right, measurement_filter_s=filters[1]),
    )
    rng = np.random.default_rng(3)
    pair = WheelPair(cfg, 3)
    left, right = WheelController(cfg.left, 3), WheelController(cfg.right, 3)
    for step in range(200):
        setpoints = rng.uniform(-6.0, 6.0, (3, 2)) * (rng.uniform(size=(3, 2)) > 0.1)
        measured = rng.uniform(-6.0, 6.0, (3, 2))
        dt = float(rng.uniform(0.01, 0.03))
        if step % 50 == 49:
            restart = np.array([True, False, True])
            pair.reset(restart)
            left.reset(restart)
            right.reset(restart)
        got = pair.compute_pwm(setpoints, measured, dt)
        assert got[:, 0].tolist() == left.compute_pwm(setpoints[:, 0], measured[:, 0], dt).tolist()
        assert got[:, 1].tolist() == right.compute_pwm(setpoints[:, 1], measured[:, 1], dt).tolist()
