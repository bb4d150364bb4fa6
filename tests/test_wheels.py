from typing import Tuple

import numpy as np
import pytest

from nodes.control.wheels import (
    DrivenDeadZone,
    WheelConfig,
    WheelControlConfig,
    WheelController,
    apply_min_speed,
)


def test_min_speed_raises_small_setpoints_and_keeps_zero() -> None:
    out = apply_min_speed(np.array([0.0, 1.0, -1.0, 3.0]), 2.5)
    assert out.tolist() == [0.0, 2.5, -2.5, 3.0]


def test_offset_added_in_direction_of_motion() -> None:
    wheel = WheelController(WheelControlConfig().right, 2)
    pwm = wheel.compute_pwm(np.array([3.0, -3.0]), np.zeros(2), 0.02)
    # P 6*3 = 18, I 5*3*0.02 = 0.3, D 0 -> 18.3 + 450 offset
    assert pwm.tolist() == [pytest.approx(468.3), pytest.approx(-468.3)]


def test_legacy_wrong_sign_output_is_cut_to_zero() -> None:
    from nodes.control.wheels import legacy_wheels

    wheel = WheelController(legacy_wheels().left, 1)
    # measured just above the setpoint: PID output negative while driving forward
    assert wheel.compute_pwm(np.array([3.0]), np.array([4.0]), 0.02)[0] == 0.0


def test_offset_trim_takes_the_pwm_below_the_offset_down_to_zero() -> None:
    wheel = WheelController(WheelControlConfig().left, 3)
    # 1 rad/s too fast: P -5, I -0.1, D 0 -> 480 - 5.1; far too fast: floored at PWM 0
    pwm = wheel.compute_pwm(np.array([3.0, -3.0, 3.0]), np.array([4.0, -4.0, 300.0]), 0.02)
    assert pwm.tolist() == [pytest.approx(474.9), pytest.approx(-474.9), 0.0]


@pytest.mark.parametrize("legacy", [False, True])
def test_anti_windup_keeps_the_integral_where_the_loop_can_command(legacy: bool) -> None:
    from nodes.control.wheels import legacy_wheels

    cfg = (legacy_wheels() if legacy else WheelControlConfig()).left
    over, short = WheelController(cfg, 1), WheelController(cfg, 1)
    for _ in range(500):  # 50 s overrunning its setpoint, 50 s far short of one out of reach
        over.compute_pwm(np.array([3.0]), np.array([8.0]), 0.1)
        short.compute_pwm(np.array([300.0]), np.array([0.0]), 0.1)
    if legacy:  # wound to the PID's own output limits
        assert over.pid.integral[0] == -1000.0 and short.pid.integral[0] == 1000.0
    else:  # at most trim_range below the offset; at most pwm_limit - offset above it
        assert over.pid.integral[0] == -cfg.trim_range_pwm
        assert short.pid.integral[0] == cfg.pwm_limit - cfg.dead_zone_offset_pwm


@pytest.mark.parametrize("legacy", [False, True])
def test_a_motor_below_the_offset_runs_slowly_only_with_the_trim(legacy: bool) -> None:
    """A motor whose dead zone (380) is 50 PWM below the loop's offset (430), 0.15 rad/s per
    PWM: the offset alone drives it at 7.5 rad/s. Held at 2.5 rad/s, the trimmed loop settles
    there; the legacy cut can only switch between PWM 0 and the offset."""
    from dataclasses import replace

    from nodes.control.pid import PIDConfig
    from nodes.control.wheels import WheelConfig
    from nodes.sim.robot import Drive, MotorConfig, RobotConfig

    motor = MotorConfig(dead_zone_pwm=380.0, gain_rad_s_per_pwm=0.15, time_constant_s=0.25)
    drive = Drive(RobotConfig(left_motor=motor, right_motor=motor), np.zeros((1, 3)))
    cfg = WheelConfig(PIDConfig(16.7, 66.7, 0.0, -1000.0, 1000.0), 430.0)
    if not legacy:
        cfg = replace(cfg, offset_trim=True, anti_windup=True)
    wheel = WheelController(cfg, 2)
    speeds = []
    for _ in range(400):
        pwm = wheel.compute_pwm(np.full((1, 2), 2.5)[0], drive.wheel_rad_s[0], 0.02)
        drive.step(pwm[None], 0.02)
        speeds.append(drive.wheel_rad_s[0, 0])
    late = np.array(speeds[200:])  # the last 4 s
    off = np.abs(late - 2.5).max()
    assert off > 0.15 if legacy else off < 0.02  # legacy: a saw-tooth between PWM 0 and 430


def test_zero_setpoint_gives_zero_pwm_and_resets() -> None:
    from nodes.control.wheels import legacy_wheels

    wheel = WheelController(legacy_wheels().left, 1)
    wheel.compute_pwm(np.array([3.0]), np.array([0.0]), 0.02)
    assert wheel.compute_pwm(np.array([0.0]), np.array([2.0]), 0.02)[0] == 0.0
    assert wheel.pid.integral[0] == 0.0
    # the default loops' speed filter starts afresh too, from the measured speed
    wheel = WheelController(WheelControlConfig().left, 1)
    wheel.compute_pwm(np.array([3.0]), np.array([0.0]), 0.02)
    assert wheel.compute_pwm(np.array([0.0]), np.array([2.0]), 0.02)[0] == 0.0
    assert wheel.filtered[0] == 2.0


def test_a_braked_wheel_is_slowed_against_its_motion_but_never_pushed_back() -> None:
    """brake_pwm_per_rad_s: a wheel told to stop that still turns the way it was driven gets
    the offset plus that gain times its speed against its motion; at rest, or turning the
    other way, PWM 0. Off (0: the default and the legacy loops) it coasts at PWM 0."""
    from dataclasses import replace

    config = replace(WheelControlConfig().left, brake_pwm_per_rad_s=20.0)
    wheel = WheelController(config, 3)
    wheel.compute_pwm(np.array([3.0, 3.0, -3.0]), np.array([3.0, 3.0, -3.0]), 0.02)
    pwm = wheel.compute_pwm(np.zeros(3), np.array([2.0, 0.01, -1.0]), 0.02)
    offset = config.dead_zone_offset_pwm
    np.testing.assert_allclose(pwm, [-(offset + 40.0), 0.0, offset + 20.0])
    assert wheel.compute_pwm(np.zeros(3), np.array([-0.5, 0.0, 0.5]), 0.02).tolist() == [0.0] * 3
    # a loop that searched its dead zone brakes from the least PWM its start needed
    wheel.compute_pwm(np.array([3.0, 3.0, -3.0]), np.array([3.0, 3.0, -3.0]), 0.02)
    wheel.search.least_pwm[:] = offset + 30.0
    pwm = wheel.compute_pwm(np.zeros(3), np.array([2.0, 0.01, -1.0]), 0.02)
    np.testing.assert_allclose(pwm, [-(offset + 70.0), 0.0, offset + 50.0])
    coasting = WheelController(WheelControlConfig().left, 1)
    coasting.compute_pwm(np.array([3.0]), np.array([3.0]), 0.02)
    assert coasting.compute_pwm(np.array([0.0]), np.array([2.0]), 0.02)[0] == 0.0


def test_a_brake_that_turned_its_wheel_backward_halves_once_per_stop_until_a_new_trial() -> None:
    """brake_learn: a braked wheel measured turning against its motion faster than
    BRAKE_REVERSE_RAD_S halves its brake gain (once in that stop; again in the next stop
    that reverses it); the other wheels keep theirs; arm (a new trial) forgets it. Off, the
    gain stays."""
    from dataclasses import replace

    from nodes.control.wheels import BRAKE_REVERSE_RAD_S

    config = replace(WheelControlConfig().left, brake_pwm_per_rad_s=20.0, brake_learn=True)
    wheel = WheelController(config, 2)
    offset = config.dead_zone_offset_pwm

    def stop(reversed_rad_s: float) -> np.ndarray:
        wheel.compute_pwm(np.array([3.0, 3.0]), np.array([3.0, 3.0]), 0.02)
        wheel.compute_pwm(np.zeros(2), np.array([2.0, 2.0]), 0.02)  # braked
        # ... the first wheel overshoots into reverse (twice in a row: one halving)
        for _ in range(2):
            wheel.compute_pwm(np.zeros(2), np.array([-reversed_rad_s, 0.5]), 0.02)
        return wheel.compute_pwm(np.zeros(2), np.array([1.0, 1.0]), 0.02)

    np.testing.assert_allclose(stop(1.0), [-(offset + 10.0), -(offset + 20.0)])
    np.testing.assert_allclose(stop(1.0), [-(offset + 5.0), -(offset + 20.0)])
    # a wheel that only crept back (under BRAKE_REVERSE_RAD_S) was not braked too hard
    np.testing.assert_allclose(stop(0.5 * BRAKE_REVERSE_RAD_S), [-(offset + 5.0), -(offset + 20.0)])
    wheel.arm(np.array([True, False]))
    np.testing.assert_allclose(wheel.brake_scale, [1.0, 1.0])
    fixed = WheelController(replace(config, brake_learn=False), 1)
    fixed.compute_pwm(np.array([3.0]), np.array([3.0]), 0.02)
    fixed.compute_pwm(np.zeros(1), np.array([2.0]), 0.02)
    fixed.compute_pwm(np.zeros(1), np.array([-1.0]), 0.02)
    np.testing.assert_allclose(
        fixed.compute_pwm(np.zeros(1), np.array([1.0]), 0.02), [-(offset + 20.0)]
    )


def test_a_strong_quick_motor_braked_into_reverse_learns_a_gentler_brake() -> None:
    """A drawn motor 1.65 x the fit's gain and 3 x quicker (the VC200 spread's draws whose
    trims spun), behind the fit's 0.093 s command delay, under the wheel loop tuned for the
    fit (the right wheel's): each stop's brake turns it backward; with brake_learn its later
    stops do not, where without they still do."""
    from dataclasses import asdict, replace
    from pathlib import Path

    from nodes.sim.robot import MotorConfig
    from nodes.sim.settings import load_config
    from pipeline.tune import _Wheels

    profile = Path(__file__).resolve().parent.parent / "config/robots/vc200.yaml"
    config = load_config(profile)
    draw = MotorConfig(529.0, 0.375, 0.40, coast_time_constant_s=0.36)
    robot = replace(config.sim.robot, left_motor=draw, right_motor=draw, speed_noise_rad_s=0.0)
    tuned = {"wheels": {side: asdict(getattr(config.wheels, side)) for side in ("left", "right")}}

    def backward_per_stop(learn: bool) -> list:
        for side in ("left", "right"):
            tuned["wheels"][side]["brake_learn"] = learn
        wheels = _Wheels(robot, tuned, 1)
        worst = []
        for drive_s in (8.0, 1.0, 1.0):  # (the first start searches the dead zone)
            for _ in range(int(drive_s / 0.02)):  # at 2.6 rad/s
                wheels.step(np.full((1, 2), 2.6))
            backward = 0.0
            for _ in range(100):  # 2 s told to stop
                backward = max(backward, -float(wheels.step(np.zeros((1, 2)))[0, 1]))
            worst.append(backward)
        return worst

    learnt, fixed = backward_per_stop(True), backward_per_stop(False)
    assert min(fixed) > 0.3  # (braked past rest every stop)
    assert learnt[0] == pytest.approx(fixed[0])
    assert max(learnt[1:]) < 0.5 * min(fixed[1:])


def _stop_of(
    motor_lag_x: float, boost: bool, gain_x: float = 1.0, creep: bool = True
) -> Tuple[float, float, float, float]:
    """The VC200 profile's tuned wheel loops on its fit's motors with their lags times
    ``motor_lag_x`` and the left one's gain times ``gain_x`` (no speed noise), driven at 2.7
    rad/s until steady and then told to stop, with or without brake_boost_s and
    brake_creep_pwm_s: (run-on [rad] of the faster wheel, the fastest either turns backward
    [rad/s], the boost's largest factor, the time both take to rest [s])."""
    from dataclasses import asdict, replace
    from pathlib import Path

    from nodes.sim.settings import load_config
    from pipeline.tune import _Wheels

    profile = Path(__file__).resolve().parent.parent / "config/robots/vc200.yaml"
    config = load_config(profile)
    robot = config.sim.robot
    slow = {
        side: replace(
            getattr(robot, side),
            time_constant_s=motor_lag_x * getattr(robot, side).time_constant_s,
            coast_time_constant_s=motor_lag_x * getattr(robot, side).coast_time_constant_s,
        )
        for side in ("left_motor", "right_motor")
    }
    left = slow["left_motor"]
    slow["left_motor"] = replace(left, gain_rad_s_per_pwm=gain_x * left.gain_rad_s_per_pwm)
    robot = replace(robot, speed_noise_rad_s=0.0, **slow)
    tuned = {"wheels": {side: asdict(getattr(config.wheels, side)) for side in ("left", "right")}}
    for key in ("brake_boost_s", "brake_creep_pwm_s"):  # (agv-sim tune sets them with a spread)
        assert tuned["wheels"]["left"][key] > 0
    for side in ("left", "right"):
        if not boost:
            tuned["wheels"][side]["brake_boost_s"] = 0.0
        if not boost or not creep:
            tuned["wheels"][side]["brake_creep_pwm_s"] = 0.0
    wheels = _Wheels(robot, tuned, 1)
    for _ in range(int(40.0 / 0.02)):
        wheels.step(np.full((1, 2), 2.7))
    run_on, backward, most, rest_s = 0.0, 0.0, 1.0, np.inf
    for k in range(int(15.0 / 0.02)):
        speeds = wheels.step(np.zeros((1, 2)))[0]
        run_on += float(speeds.max()) * 0.02
        backward = max(backward, -float(speeds.min()))
        most = max(most, float(wheels.loops.loops.boost.max()))
        if wheels.at_rest:
            rest_s = min(rest_s, (k + 1) * 0.02)
    return run_on, backward, most, rest_s


@pytest.mark.parametrize("lag_x", [2.0, 4.0, 6.0])
def test_a_slow_motor_s_stop_is_boosted_and_let_go_before_it_reverses(lag_x: float) -> None:
    """brake_boost_s: on motors 2-6 x slower than the fit (the VC200 spread's slow end) the
    fit's brake (from above the dead zone their driving read: motor_gain_sd) lets the wheels
    run on for 1.6-4.6 rad (74-217 mm of a 47 mm wheel; 1.8-5.2 rad from the reading itself);
    boosted, for at most 0.9 of that at 2 x and half of it at 6 x, and they never roll back
    (the boost ends before rest, within twice the command delay). On the fit's own motors it
    never engages: their stop is the same to the bit."""
    plain, _, _, _ = _stop_of(lag_x, boost=False)
    boosted, back, most, _ = _stop_of(lag_x, boost=True)
    assert plain > 0.75 * lag_x, plain
    assert boosted < (0.9 if lag_x < 4.0 else 0.65 if lag_x < 6.0 else 0.55) * plain, (
        boosted,
        plain,
    )
    assert most > 2.0 and back == 0.0, (most, back)
    assert _stop_of(1.0, boost=True) == _stop_of(1.0, boost=False)


@pytest.mark.parametrize("lag_x", [3.0, 5.0])
def test_a_brake_that_only_lets_a_strong_slow_wheel_coast_creeps_up(lag_x: float) -> None:
    """brake_creep_pwm_s: a motor twice as strong as the fit and 3-5 x slower reads its dead
    zone low from its driving, so its boosted brake, let go, lies inside the true one and
    the wheels take 3.7 / 10.4 s to rest (the VC200 spread's trims at rest that spun 0.3 rad
    while the other wheel stood). The creep raises that brake once the stop should be over:
    they rest within 2.4 s, the strong wheel's run-on 0.9 / 0.7 x, hardly rolling back; on the
    fit's own motors, and on a slow one of the fit's gain, it never engages."""
    coasting = _stop_of(lag_x, boost=True, gain_x=2.0, creep=False)
    crept = _stop_of(lag_x, boost=True, gain_x=2.0)
    assert coasting[3] > 3.5 and crept[3] < min(2.5, 0.7 * coasting[3]), (coasting, crept)
    assert crept[0] < 0.95 * coasting[0] and crept[1] < 0.1, (coasting, crept)
    for lag, gain in ((1.0, 1.0), (lag_x, 1.0)):
        assert _stop_of(lag, boost=True, gain_x=gain) == _stop_of(
            lag, boost=True, gain_x=gain, creep=False
        )


def test_a_moving_wheel_that_overruns_its_setpoint_inside_its_dead_zone_is_braked() -> None:
    """overrun_brake_rad_s: a wheel told to move that turns more than that faster than asked,
    while its loop's PWM has dropped below the dead zone (it would coast), gets the brake's
    gain times the excess against its motion; within the margin, or still driven above the
    dead zone, its loop's PWM; off (0, the default), never."""
    from dataclasses import replace

    config = replace(
        WheelControlConfig().left,
        brake_pwm_per_rad_s=20.0,
        overrun_brake_rad_s=0.5,
        offset_trim=True,
        anti_windup=True,
    )
    offset = config.dead_zone_offset_pwm
    wheel = WheelController(config, 3)
    setpoint = np.full(3, 2.5)
    wheel.compute_pwm(setpoint, setpoint, 0.02)  # (moving forward)
    # far faster than asked: its PI output drops below the offset (PWM inside the dead zone)
    pwm = wheel.compute_pwm(setpoint, np.array([6.0, 2.8, 6.0]), 0.02)
    assert pwm[0] == pytest.approx(-(offset + 20.0 * 3.5))
    assert pwm[1] > 0  # (within the margin: the loop's own PWM)
    plain = WheelController(replace(config, overrun_brake_rad_s=0.0), 1)
    plain.compute_pwm(setpoint[:1], setpoint[:1], 0.02)
    assert plain.compute_pwm(setpoint[:1], np.array([6.0]), 0.02)[0] >= 0.0


def test_the_driven_dead_zone_is_the_steady_pwm_less_the_speed_over_the_gain() -> None:
    """DrivenDeadZone: steps near a non-zero setpoint with a PWM along it count (PWM less
    speed over gain, averaged); a wheel far from its setpoint, standing, or pushed against
    its motion does not; NaN until a steady step, and again after arm; 0 gain: never."""
    seen = DrivenDeadZone(np.array([0.25, 0.0]), (3, 2))
    pwm = np.array([[410.0, 410.0], [410.0, 410.0], [-410.0, 410.0]])
    target = np.array([[2.5, 2.5], [2.5, 0.0], [2.5, 2.5]])
    measured = np.array([[2.5, 2.5], [1.0, 0.0], [2.5, 2.5]])  # (robot 1: far below its setpoint)
    seen.observe(pwm, target, measured, 0.02)
    assert seen.dead_zone_pwm[0, 0] == pytest.approx(400.0)
    assert np.isnan(seen.dead_zone_pwm[1:, 0]).all() and np.isnan(seen.dead_zone_pwm[:, 1]).all()
    for _ in range(200):  # the motor needs 8 PWM more: the estimate follows
        seen.observe(pwm + 8.0, target, measured, 0.02)
    assert seen.dead_zone_pwm[0, 0] == pytest.approx(408.0, abs=0.1)
    seen.arm(np.array([True, False, False]))
    assert np.isnan(seen.dead_zone_pwm[0, 0])


def test_the_driven_dead_zone_s_margin_is_what_a_stronger_motor_misreads() -> None:
    """DrivenDeadZone.margin_pwm: a motor e**sd times stronger than the gain drives at speed v
    with v / (e**sd gain) PWM above its dead zone, which the reading takes as v / gain: it
    reads low by v / gain (1 - e**-sd). The speed is averaged like the reading; none before a
    steady step, none for sd 0, and again none after arm."""
    seen = DrivenDeadZone(np.array([0.25, 0.5]), (2, 2))
    pwm = np.full((2, 2), 410.0)
    target = np.full((2, 2), 2.5)
    sd = np.array([0.4, 0.0])
    assert (seen.margin_pwm(sd) == 0.0).all()
    seen.observe(pwm, target, np.full((2, 2), 2.5), 0.02)
    margin = seen.margin_pwm(sd)
    assert margin[:, 0] == pytest.approx(2.5 / 0.25 * (1.0 - np.exp(-0.4)))
    assert (margin[:, 1] == 0.0).all()
    for _ in range(200):  # driven faster, it follows
        seen.observe(pwm, np.full((2, 2), 4.0), np.full((2, 2), 4.0), 0.02)
    assert seen.margin_pwm(sd)[0, 0] == pytest.approx(4.0 / 0.25 * (1.0 - np.exp(-0.4)), rel=1e-3)
    # the reading plus the margin is the dead zone of the motor that much stronger
    strong = 0.25 * np.exp(0.4)
    dead_zone = 400.0
    seen = DrivenDeadZone(np.array([0.25]), (1, 1))
    drive = np.full((1, 1), dead_zone + 3.0 / strong)
    seen.observe(drive, np.full((1, 1), 3.0), np.full((1, 1), 3.0), 0.02)
    read = seen.dead_zone_pwm + seen.margin_pwm(np.array([0.4]))
    assert read[0, 0] == pytest.approx(dead_zone)
    seen.arm(np.array([True]))
    assert seen.margin_pwm(np.array([0.4]))[0, 0] == 0.0


def test_a_held_wheel_resumes_with_its_integral_unless_it_turns_back() -> None:
    """hold_integral (a tuned profile's loops): a zero setpoint gives PWM 0 and keeps the trim its
    motor needed, so the wheel resumes where it was; resuming the other way, or a new trial
    (arm), starts afresh."""
    from dataclasses import replace

    assert not WheelControlConfig().left.hold_integral  # (the fixed loops: the built-in motors)
    wheel = WheelController(replace(WheelControlConfig().left, hold_integral=True), 2)
    for _ in range(20):  # the integral winds up while the wheel lags
        wheel.compute_pwm(np.array([3.0, -3.0]), np.array([1.0, -1.0]), 0.02)
    trim = wheel.pid.integral.copy()
    assert trim[0] > 0 > trim[1]
    assert (wheel.compute_pwm(np.zeros(2), np.zeros(2), 0.02) == 0.0).all()
    assert wheel.pid.integral.tolist() == trim.tolist()
    # the first wheel resumes forward with its trim, the second turns round: afresh
    wheel.compute_pwm(np.array([3.0, 3.0]), np.array([0.0, 0.0]), 0.02)
    step = 5.0 * 3.0 * 0.02  # one step's ki e dt (the wheels stand: error 3 rad/s)
    assert wheel.pid.integral[0] == pytest.approx(trim[0] + step)
    assert wheel.pid.integral[1] == pytest.approx(step)
    wheel.arm(np.array([True, True]))
    assert (wheel.pid.integral == 0.0).all() and (wheel.direction == 0.0).all()


def test_a_stalled_wheel_ramps_its_integral_until_it_moves() -> None:
    """stall_ramp_pwm_s: told to move and measured below stall_speed_rad_s, a wheel's integral
    rises by the ramp per second on top of ki e dt, in its direction of motion; once it moves,
    or with the ramp off (the fixed loops), only the PID's own."""
    from dataclasses import replace

    assert WheelControlConfig().left.stall_ramp_pwm_s == 0.0
    wheel = WheelController(replace(WheelControlConfig().left, stall_ramp_pwm_s=500.0), 3)
    setpoint = np.array([3.0, -3.0, 3.0])
    measured = np.array([0.0, 0.0, 2.0])  # the first two stand, the third moves
    wheel.compute_pwm(setpoint, measured, 0.02)
    pid = 5.0 * np.array([3.0, -3.0, 1.0]) * 0.02  # ki e dt
    ramp = 500.0 * 0.02
    np.testing.assert_allclose(wheel.pid.integral, pid + [ramp, -ramp, 0.0])
    # told to stand, a wheel does not ramp (and, without hold_integral, starts afresh)
    wheel.compute_pwm(np.zeros(3), np.zeros(3), 0.02)
    assert (wheel.pid.integral == 0.0).all()


def test_a_wheel_far_faster_than_asked_is_reined_in() -> None:
    """rein_pwm_s: a wheel more than 2 x its setpoint + 2 rad/s (the monitor's runaway)
    lowers its integral by the rate per second on top of ki e dt (and, searching, its floor
    with it), in either direction; one just above its setpoint, or with the rate off (the
    fixed loops), only the PID's own."""
    from dataclasses import replace

    assert WheelControlConfig().left.rein_pwm_s == 0.0
    base = replace(WheelControlConfig().left, measurement_filter_s=0.0)
    wheel = WheelController(replace(base, rein_pwm_s=400.0), 3)
    plain = WheelController(base, 3)
    setpoint = np.array([2.5, -2.5, 2.5])
    measured = np.array([7.5, -7.5, 6.5])  # 7.5 > 2 x 2.5 + 2; 6.5 is not
    wheel.compute_pwm(setpoint, measured, 0.02)
    plain.compute_pwm(setpoint, measured, 0.02)
    rein = 400.0 * 0.02
    np.testing.assert_allclose(wheel.pid.integral, plain.pid.integral - [rein, -rein, 0.0])
    searching = WheelController(_searching(600.0, 0.5, 10.0, rein_pwm_s=400.0), 1)
    searching.search.least_pwm[:] = 470.0  # a start found it needs 470 PWM
    searching.compute_pwm(np.array([2.5]), np.array([9.0]), 0.02)
    assert searching.search.least_pwm[0] == pytest.approx(470.0 - rein)


def _swinging(wheel: WheelController, period_steps: int, steps: int) -> None:
    """Drive ``wheel`` (3 robots: forward, backward, forward) at 3 rad/s with its measured
    speed 2 rad/s above and then below the setpoint, turn about every ``period_steps``."""
    setpoint = np.array([3.0, -3.0, 3.0])
    for k in range(steps):
        above = (k // period_steps) % 2 == 0
        wheel.compute_pwm(setpoint, setpoint + np.sign(setpoint) * (2.0 if above else -2.0), 0.02)


def test_a_wheel_that_swings_quickly_about_its_setpoint_halves_its_pi_gains() -> None:
    """gain_learn_swings: a wheel whose speed swings across its setpoint (beyond
    gain_swing_rad_s either way) that many times in a row, each within GAIN_SWING_S of the one
    before, halves its PI gains (down to GAIN_SCALE_FLOOR), in either direction of motion;
    swings seconds apart (a steering's slow swing) do not count; a new trial starts at full
    gain; off (the fixed loops), never."""
    from dataclasses import replace

    from nodes.control.wheels import GAIN_SCALE_FLOOR, GAIN_SWING_S

    assert WheelControlConfig().left.gain_learn_swings == 0
    left = WheelControlConfig().left
    # (the tuned loops' PI: no derivative, which the learning leaves as it is)
    pid = replace(left.pid, kd=0.0)
    base = replace(left, pid=pid, measurement_filter_s=0.0, gain_learn_swings=4)
    wheel = WheelController(base, 3)
    _swinging(wheel, 5, 5 * 4)  # (the first swing starts the run: 3 in a row)
    assert wheel.gain_scale.tolist() == [1.0, 1.0, 1.0]
    _swinging(wheel, 5, 5 * 2)
    assert wheel.gain_scale.tolist() == [0.5, 0.5, 0.5]
    _swinging(wheel, 5, 5 * 200)
    assert wheel.gain_scale.tolist() == [GAIN_SCALE_FLOOR] * 3
    # halved gains: the same error moves the PWM half as much (kp), and the integral half as
    # fast (ki)
    learnt, full = wheel, WheelController(base, 3)
    for loop in (learnt, full):
        loop.reset(np.ones(3, dtype=bool))
        loop.compute_pwm(np.full(3, 3.0), np.full(3, 3.0), 0.02)
    moved = [
        loop.compute_pwm(np.full(3, 3.0), np.full(3, 2.0), 0.02)
        - loop.compute_pwm(np.full(3, 3.0), np.full(3, 3.0), 0.02)
        for loop in (learnt, full)
    ]
    np.testing.assert_allclose(moved[0], GAIN_SCALE_FLOOR * moved[1], rtol=0.05)
    # (swings within the band do not count)
    small = WheelController(replace(base, gain_swing_rad_s=2.5), 3)
    _swinging(small, 5, 500)
    assert small.gain_scale.tolist() == [1.0, 1.0, 1.0]
    wheel.arm(np.ones(3, dtype=bool))
    assert wheel.gain_scale.tolist() == [1.0, 1.0, 1.0]
    slow = WheelController(base, 3)
    _swinging(slow, int(1.5 * GAIN_SWING_S / 0.02), 2000)
    assert slow.gain_scale.tolist() == [1.0, 1.0, 1.0]
    plain = WheelController(replace(base, gain_learn_swings=0), 3)
    _swinging(plain, 5, 500)
    assert plain.gain_scale.tolist() == [1.0, 1.0, 1.0]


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


def test_legacy_wheel_loops_have_no_filter_and_the_legacy_output_stage() -> None:
    from nodes.control.wheels import legacy_wheels

    legacy = legacy_wheels()
    assert legacy.left.measurement_filter_s == 0.0 and legacy.right.measurement_filter_s == 0.0
    assert legacy.left.pid == WheelControlConfig().left.pid
    for wheel in (legacy.left, legacy.right):
        assert not wheel.offset_trim and not wheel.anti_windup and not wheel.hold_integral


@pytest.mark.parametrize(
    "filters, trims", [((0.03, 0.03), (1, 1)), ((0.0, 0.0), (0, 0)), ((0.03, 0.0), (1, 0))]
)
def test_wheel_pair_matches_two_single_wheel_loops(filters: tuple, trims: tuple) -> None:
    """The pair runs both wheels in one set of (N, 2) operations; each column must give
    exactly what a loop of its own wheel gives, with or without (or with one) speed filter,
    offset trim and anti-windup."""
    from dataclasses import replace

    from nodes.control.wheels import WheelPair

    base = WheelControlConfig()
    cfg = WheelControlConfig(
        left=replace(
            base.left,
            measurement_filter_s=filters[0],
            offset_trim=bool(trims[0]),
            anti_windup=bool(trims[0]),
        ),
        right=replace(
            base.right,
            measurement_filter_s=filters[1],
            offset_trim=bool(trims[1]),
            anti_windup=bool(trims[1]),
            trim_range_pwm=90.0,
        ),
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


def _searching(ramp: float, kp: float, ki: float, **changes: object) -> WheelConfig:
    """The default left loop with a stall ramp, the dead-zone search (5 ms delay), a PI of
    ``kp``/``ki`` and no speed filter; ``changes`` override any of it."""
    from dataclasses import replace

    base = WheelControlConfig().left
    fields = {
        "stall_ramp_pwm_s": ramp,
        "dead_zone_search": True,
        "search_delay_s": 0.005,
        "pid": replace(base.pid, kp=kp, ki=ki, kd=0.0),
        "measurement_filter_s": 0.0,
    }
    fields.update(changes)
    return replace(base, **fields)


def _start(search: bool, gain: float, steps: int = 60) -> np.ndarray:
    """A wheel loop (offset 330, ramp 600 PWM/s) starting a motor of dead zone 420 and
    ``gain`` rad/s per PWM (lag 0.05 s, its PWM 5 ms late) toward 2.5 rad/s: its speeds."""
    cfg = _searching(
        600.0,
        0.5,
        10.0,
        dead_zone_offset_pwm=330.0,
        dead_zone_search=search,
        stall_fraction=0.5 if search else 0.0,
    )
    wheel = WheelController(cfg, 1)
    speed, last, speeds = 0.0, 0.0, []
    for _ in range(steps):
        pwm = wheel.compute_pwm(np.array([2.5]), np.array([speed]), 0.02)[0]
        for j in range(10):  # 2 ms sub-steps; the new PWM from 4 ms on
            applied = pwm if j >= 2 else last
            speed += (gain * max(abs(applied) - 420.0, 0.0) - speed) * 0.002 / 0.05
        last = pwm
        speeds.append(speed)
    return np.array(speeds)


@pytest.mark.parametrize("gain, without, with_search", [(1.0, 13.0, 4.0), (2.0, 19.8, 7.0)])
def test_the_dead_zone_search_starts_a_high_gain_motor_near_its_setpoint(
    gain: float, without: float, with_search: float
) -> None:
    """A motor 1-2 rad/s per PWM above a dead zone 90 PWM above the offset: the stall ramp
    alone climbs on while the motor answers (delay, lag, one measurement) and starts it at
    13-20 rad/s, 5-8 x its setpoint (the monitor's runaway); with the search it goes back
    between the last PWM that did not turn it and the next, and peaks below 2 x + 2 (7). Both
    then settle at the setpoint."""
    plain, searched = _start(False, gain), _start(True, gain)
    assert plain.max() > without
    assert searched.max() < with_search
    assert abs(searched[-1] - 2.5) < 0.05 and abs(plain[-1] - 2.5) < 0.05


def test_the_dead_zone_search_brackets_floors_and_halves() -> None:
    """At the step that sees a stalled wheel turn (delay 5 ms, 20 ms steps), its integral goes
    back halfway between the ones of the PWMs commanded 1 + max(1, ceil(delay / dt)) = 2
    steps before and 1 step before, the lower becomes its floor and its ramp halves; a wheel
    faster than asked at its floor lowers the floor by a (halved) ramp step a step, one slower
    than asked keeps it; arm forgets it all."""
    wheel = WheelController(_searching(500.0, 0.0, 10.0), 2)
    setpoint = np.array([3.0, 3.0])
    for _ in range(5):  # standing: the ramp, 10 PWM a step, and ki e dt, 0.6
        wheel.compute_pwm(setpoint, np.zeros(2), 0.02)
    assert wheel.pid.integral[0] == pytest.approx(5 * 10.6)
    wheel.compute_pwm(setpoint, np.full(2, 3.0), 0.02)  # both turn, at their setpoint
    # the PWMs commanded 2 and 1 steps before came from the integrals after steps 2 and 3
    lower, upper = 3 * 10.6, 4 * 10.6
    np.testing.assert_allclose(wheel.pid.integral, 0.5 * (lower + upper))
    np.testing.assert_allclose(wheel.search.least_pwm, 480.0 + lower)
    np.testing.assert_allclose(wheel.search.ramp_scale, 0.5)
    # one runs far too fast, the other stands at its setpoint: the first one's integral comes
    # down (ki) to its floor, which then comes down too; the second keeps its integral
    for _ in range(40):
        wheel.compute_pwm(setpoint, np.array([9.0, 3.0]), 0.02)
    assert wheel.search.least_pwm[0] < 480.0 + lower - 10.0
    assert wheel.pid.integral[0] < lower - 10.0
    assert wheel.search.least_pwm[1] == pytest.approx(480.0 + lower)
    assert wheel.pid.integral[1] == pytest.approx(0.5 * (lower + upper))
    wheel.arm(np.array([True, True]))
    assert (wheel.search.least_pwm == 0.0).all() and (wheel.search.ramp_scale == 1.0).all()


def test_the_search_is_off_in_the_fixed_loops_and_needs_a_ramp() -> None:
    from dataclasses import replace

    from nodes.common.errors import ConfigError

    cfg = WheelControlConfig().left
    assert not cfg.dead_zone_search and cfg.stall_fraction == 0.0
    assert not WheelController(cfg, 2).search.any
    with pytest.raises(ConfigError, match="dead_zone_search: needs stall_ramp_pwm_s > 0"):
        replace(cfg, dead_zone_search=True)
    with pytest.raises(ConfigError, match="stall_fraction: must be below 1"):
        replace(cfg, stall_fraction=1.0)


def test_a_wheel_that_recovers_from_below_its_stall_fraction_counts_as_a_start() -> None:
    """stall_fraction 0.5: a wheel asked for 4 rad/s that turns at 1.5 (not standing, but
    below half its setpoint) ramps; when it is back above 2 its integral goes back halfway
    between the PWMs commanded 2 and 1 steps before, as at a start from standing, and its ramp
    halves; without the fraction it neither ramps nor goes back."""
    for fraction in (0.5, 0.0):
        wheel = WheelController(_searching(500.0, 0.0, 0.0, stall_fraction=fraction), 1)
        for speed in (4.0, 1.5, 1.5, 1.5, 1.5, 3.0):
            wheel.compute_pwm(np.array([4.0]), np.array([speed]), 0.02)
        if fraction:
            # ramped 4 steps (10 PWM each: 10, 20, 30, 40), back to between 20 and 30
            assert wheel.pid.integral[0] == pytest.approx(25.0)
            assert wheel.search.ramp_scale[0] == 0.5
        else:
            assert wheel.pid.integral[0] == 0.0 and wheel.search.ramp_scale[0] == 1.0
