"""The wheel loops' online motor fit (nodes.control.motorfit, WheelConfig.identify_motor)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from nodes.common.errors import ConfigError
from nodes.control.motorfit import MAX_SCALE, MotorFit
from nodes.control.wheels import WheelControlConfig, WheelController

DT = 0.02
DELAY_S = 0.1  # five steps
PROFILE_GAIN, PROFILE_LAG = 0.46, 1.3  # the motor the loop was tuned for


def _b(gain: float, lag: float) -> float:
    """A first-order motor's speed gained per PWM in one step of DT."""
    return gain * (1.0 - math.exp(-DT / lag))


def _drive(
    fit: MotorFit,
    motors: list,
    steps: int,
    seed: int = 0,
    coast_lag: float = 0.3,
    noise: float = 0.02,
) -> np.ndarray:
    """Drive N motors (dead zone, gain, lag) open loop through the command delay, forward, at
    PWMs that wander from below their dead zones (where they coast with ``coast_lag``) to
    well above, the fit observing every step as a wheel loop does; returns the speeds."""
    rng = np.random.default_rng(seed)
    dz, gain, lag = (np.array(v, dtype=float) for v in zip(*motors))
    n = len(motors)
    speed = np.full(n, 1.0)
    queue = [np.zeros(n)] * 5
    pwm = dz + 5.0
    for _ in range(steps):
        measured = speed + noise * rng.standard_normal(n)
        fit.observe(measured, np.ones(n), np.full(n, 0.8) * dz, 0.3, DT)
        if rng.random() < 0.05:  # a new setpoint: a PWM from 30 below to 60 above
            pwm = dz + rng.uniform(-30.0, 60.0, n)
        fit.sent_pwm(pwm)
        queue.append(pwm.copy())
        at_motor = queue.pop(0)
        above = np.maximum(at_motor - dz, 0.0)
        tau = np.where(above > 0, lag, coast_lag)
        target = gain * above
        speed = target + (speed - target) * np.exp(-DT / tau)
    return speed


def _fit(n: int) -> MotorFit:
    return MotorFit(True, PROFILE_GAIN, PROFILE_LAG, DELAY_S, 1000.0, (n,))


def test_the_fit_finds_lag_gain_and_dead_zone_from_steps_above_the_dead_zone_alone() -> None:
    """Open-loop steps at PWMs from below the dead zone (the motor coasts there, at another
    lag) to above it: the fit takes only the steps above the dead zone it finds, and finds
    each motor's lag, gain and dead zone within a few per cent; kp's scale is the profile's
    speed gained per PWM in a step over a weaker motor's, shrunk toward 1 by two standard
    errors, and 1 on a stronger one (kp is only raised)."""
    motors = [(400.0, 0.46, 1.3), (250.0, 0.23, 4.0), (520.0, 0.80, 0.4)]
    fit = _fit(3)
    _drive(fit, motors, 6000)
    for i, (dz, gain, lag) in enumerate(motors):
        assert fit.lag_s[i] == pytest.approx(lag, rel=0.05)
        assert fit.gain_rad_s_per_pwm[i] == pytest.approx(gain, rel=0.05)
        assert fit.dead_zone_pwm[i] == pytest.approx(dz, abs=3.0)
    wanted = _b(PROFILE_GAIN, PROFILE_LAG) / np.array([_b(g, t) for _, g, t in motors])
    assert wanted[1] > 4.0 and wanted[2] < 0.5  # (a slow weak motor; a quick strong one)
    assert fit.kp_scale[0] == pytest.approx(1.0, abs=0.05)
    assert fit.kp_scale[1] == pytest.approx(wanted[1], rel=0.1)
    assert fit.kp_scale[1] <= wanted[1] * 1.01  # (shrunk toward 1)
    assert fit.kp_scale[2] == 1.0


def test_a_fit_of_few_noisy_steps_moves_kp_less_than_a_sure_one() -> None:
    """The scale is shrunk toward 1 by two standard errors: a few hundred noisy steps move kp
    less far than thousands of clean ones, and before MIN_SAMPLES steps not at all."""
    slow = [(250.0, 0.23, 4.0)]
    early = _fit(1)
    _drive(early, slow, 40)
    assert early.kp_scale[0] == 1.0 and np.isnan(early.lag_s[0])
    unsure, sure = _fit(1), _fit(1)
    _drive(unsure, slow, 400, noise=0.15)
    _drive(sure, slow, 6000, noise=0.02)
    assert 1.0 <= unsure.kp_scale[0] < sure.kp_scale[0] <= MAX_SCALE


def test_a_new_trial_forgets_its_fit_and_a_batch_keeps_the_robots_it_takes() -> None:
    fit = _fit(2)
    _drive(fit, [(250.0, 0.23, 4.0), (400.0, 0.46, 1.3)], 3000)
    scale = fit.kp_scale.copy()
    assert scale[0] > 2.0
    fit.take(np.array([1, 0]))
    assert fit.kp_scale.tolist() == scale[::-1].tolist()
    fit.arm(np.array([False, True]))
    assert fit.kp_scale[1] == 1.0 and np.isnan(fit.lag_s[1])
    assert fit.kp_scale[0] == scale[1]


def test_identify_motor_needs_the_motor_the_gains_were_tuned_for() -> None:
    left = WheelControlConfig().left
    assert not left.identify_motor  # (off in the fixed loops)
    with pytest.raises(ConfigError, match="identify_motor"):
        replace(left, identify_motor=True)
    with pytest.raises(ConfigError, match="motor_time_constant_s"):
        replace(left, identify_motor=True, motor_gain_rad_s_per_pwm=0.46)


def _closed_loop(identify: bool, gain: float, lag: float, steps: int) -> WheelController:
    """A wheel loop lambda-tuned for the profile's motor (0.2 s response behind the delay)
    driving a motor of ``gain`` and ``lag`` (dead zone 300, under the offset 280: its start
    searches it) at setpoints stepping between 2 and 4 rad/s."""
    k_lam = PROFILE_GAIN * (0.2 + DELAY_S)
    base = replace(
        WheelControlConfig().left,
        pid=replace(WheelControlConfig().left.pid, kp=PROFILE_LAG / k_lam, ki=1 / k_lam, kd=0.0),
        dead_zone_offset_pwm=280.0,
        measurement_filter_s=0.0,
        stall_ramp_pwm_s=40.0,
        dead_zone_search=True,
        search_delay_s=DELAY_S,
        motor_gain_rad_s_per_pwm=PROFILE_GAIN,
        motor_time_constant_s=PROFILE_LAG,
        identify_motor=identify,
    )
    loop = WheelController(base, 1)
    speed, queue = np.zeros(1), [np.zeros(1)] * 5
    rng = np.random.default_rng(1)
    for k in range(steps):
        setpoint = np.array([2.0 if (k // 150) % 2 == 0 else 4.0])
        pwm = loop.compute_pwm(setpoint, speed + 0.01 * rng.standard_normal(1), DT)
        queue.append(pwm)
        above = np.maximum(np.abs(queue.pop(0)) - 300.0, 0.0)
        target = gain * above
        speed = target + (speed - target) * math.exp(-DT / lag)
    return loop


def test_a_loop_tuned_for_the_fit_takes_kp_for_a_slower_weaker_motor_only_when_on() -> None:
    """WheelConfig.identify_motor: a motor 3 x slower and half as strong as the fit, in closed
    loop, gets kp scaled toward the 6 x lambda tuning asks for it; off, kp stays as tuned."""
    wanted = _b(PROFILE_GAIN, PROFILE_LAG) / _b(0.23, 3.9)
    on = _closed_loop(True, 0.23, 3.9, 3000)
    off = _closed_loop(False, 0.23, 3.9, 3000)
    assert on.motor.kp_scale[0] == pytest.approx(wanted, rel=0.25)
    assert float(np.asarray(on.pid.kp)[0]) == pytest.approx(
        on.motor.kp_scale[0] * PROFILE_LAG / (PROFILE_GAIN * (0.2 + DELAY_S))
    )
    assert off.motor.kp_scale[0] == 1.0
    assert float(np.asarray(off.pid.kp)) == pytest.approx(
        PROFILE_LAG / (PROFILE_GAIN * (0.2 + DELAY_S))
    )
    same = _closed_loop(True, PROFILE_GAIN, PROFILE_LAG, 3000)
    assert same.motor.kp_scale[0] == pytest.approx(1.0, abs=0.1)
