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
