"""agv-sim tune: the default controller's robot-dependent settings from a profile's motors."""

from pathlib import Path
from typing import Any, Dict

import numpy as np
import pytest
import yaml

from nodes.sim.settings import AgvConfig, load_config
from nodes.simrun.cli import main
from pipeline.tune import (
    RETRY_HOLD_S,
    SIDESTEP_BAND_MM,
    SPREAD_RETRY_HOLD_S,
    SPREAD_SIDESTEP_BAND_MM,
    SPREAD_TRIM_PULSES,
)

# a slow, weak robot like the calibrated VC200: the fixed defaults fail on it
SLOW = {
    "sim": {
        "robot": {
            "left_motor": {
                "dead_zone_pwm": 430.0,
                "gain_rad_s_per_pwm": 0.14,
                "time_constant_s": 0.25,
            },
            "right_motor": {
                "dead_zone_pwm": 390.0,
                "gain_rad_s_per_pwm": 0.06,
                "time_constant_s": 0.25,
            },
        }
    }
}


def _profile(path: Path, header: str = "# fitted by hand\n") -> Path:
    path.write_text(header + yaml.safe_dump(SLOW))
    return path


def test_tuned_settings_follow_the_motors() -> None:
    from pipeline.tune import TAIL_MARGIN_MM, TUNED_ANGLE_TOLERANCE_RAD, tuned_controller

    robot = load_config(None).sim.robot  # built in: gain 0.5, lag 0.08, dead zones 480 / 450
    tuned = tuned_controller(robot, 0.1)
    left = tuned["wheels"]["left"]
    assert left["dead_zone_offset_pwm"] == 480.0 and left["offset_trim"] and left["anti_windup"]
    assert left["hold_integral"]
    assert left["pid"] == {"kp": pytest.approx(0.08 / 0.05), "ki": pytest.approx(20.0), "kd": 0.0}
    default = tuned["controllers"]["default"]
    # (the run-on of a coasting wheel is its lag, as the engine's 50 Hz steps run it out)
    assert default["stop"]["stop_time_s"] == pytest.approx(0.08, rel=0.03)
    assert default["stop"]["angle_tolerance_rad"] == TUNED_ANGLE_TOLERANCE_RAD < 0.012
    # the built-in robot's monitor comes out near the fixed one (0.15 s, 0.1 s)
    # (and, without a spread, no start allowance)
    monitor = {"tracking_response_s": 0.18, "tracking_time_s": 0.1, "tracking_start_s": 0.0}
    assert default["monitor"] == {**monitor, "runaway_time_s": 0.1}
    # the tail clearance, with the body's own footprint (and, without a spread, no learning
    # from swings, written so that it overrides a base profile's)
    assert default["steering"] == {
        "tail_margin_mm": TAIL_MARGIN_MM,
        "body_rear_mm": robot.footprint_rear_mm,
        "body_half_width_mm": robot.footprint_half_width_mm,
        "align_learn_swings": 0,
    }
    # a command path's dead time: the loop answers in lam + theta, the wheels lag tau + theta
    from dataclasses import replace

    slow = tuned_controller(replace(robot, actuation_delay_s=0.1), 0.1)
    assert slow["wheels"]["left"]["pid"]["kp"] == pytest.approx(0.08 / (0.5 * 0.2))
    assert slow["wheels"]["left"]["pid"]["ki"] == pytest.approx(1.0 / (0.5 * 0.2))
    default = slow["controllers"]["default"]
    assert default["stop"]["stop_time_s"] == pytest.approx(0.18, rel=0.03)
    monitor = {"tracking_response_s": 0.28, "tracking_time_s": 0.18, "tracking_start_s": 0.0}
    assert default["monitor"] == {**monitor, "runaway_time_s": 0.18}
    # ... answers slower than ALIGN_REFERENCE_S: the alignment PID slowed with it
    # (its integral within the output limits: no spread)
    assert default["align_pid"] == {
        "kp": pytest.approx(6.0 * 0.6),
        "ki": pytest.approx(4 * 0.36),
        "integral_limit": 0.0,
    }
    assert slow["wheels"]["left"]["brake_pwm_per_rad_s"] == 0.0  # (it stops in 0.08 s)
    with pytest.raises(ValueError, match="wheel_response_s"):
        tuned_controller(robot, 0.0)


def test_a_motor_that_lags_its_braked_stop_gets_a_brake() -> None:
    """A motor whose lag is longer than a braked stop (twice the delay, at least the wheel
    response) brakes at a stop with a gain that gives it that lag; the stop rule's run-on is
    each wheel's own; the built-in motors coast as before, with the fixed alignment PID."""
    from dataclasses import replace

    from nodes.sim.robot import MotorConfig
    from pipeline.tune import COAST_REFERENCE_S, tuned_controller

    robot = load_config(None).sim.robot
    built_in = tuned_controller(robot, 0.1)
    assert built_in["wheels"]["left"]["brake_pwm_per_rad_s"] == 0.0
    assert built_in["controllers"]["default"]["align_pid"] == {
        "kp": 6.0,
        "ki": 4.0,
        "integral_limit": 0.0,
    }
    assert (
        built_in["controllers"]["default"]["stop"]["wheel_coast_s"]
        == [pytest.approx(0.08, rel=0.03)] * 2
    )
    slow = replace(
        robot,
        left_motor=MotorConfig(450.0, 0.12, 0.54, coast_time_constant_s=0.9),
        right_motor=MotorConfig(430.0, 0.15, 0.8, coast_time_constant_s=1.1),
        actuation_delay_s=0.15,
    )
    tuned = tuned_controller(slow, 0.1)
    braked = 0.3  # (twice the delay)
    # ... and the alignment PID slowed for its 0.25 s answer (its coast, 1.1 s, counts less)
    ratio = 0.12 / 0.25
    align = tuned["controllers"]["default"]["align_pid"]
    assert align == {
        "kp": pytest.approx(6 * ratio, abs=1e-4),
        "ki": pytest.approx(4 * ratio**2, abs=1e-4),
        "integral_limit": 0.0,
    }
    coasting = replace(
        slow, actuation_delay_s=0.0, left_motor=replace(slow.left_motor, coast_time_constant_s=2.0)
    )
    align = tuned_controller(coasting, 0.1)["controllers"]["default"]["align_pid"]
    ratio = COAST_REFERENCE_S / 2.0
    assert align == {
        "kp": pytest.approx(6 * ratio),
        "ki": pytest.approx(4 * ratio**2),
        "integral_limit": 0.0,
    }
    assert tuned["wheels"]["left"]["brake_pwm_per_rad_s"] == pytest.approx(
        (0.54 / braked - 1) / 0.12, abs=1e-3
    )
    assert tuned["wheels"]["right"]["brake_pwm_per_rad_s"] == pytest.approx(
        (0.8 / braked - 1) / 0.15, abs=1e-3
    )
    stop = tuned["controllers"]["default"]["stop"]
    # each wheel's run-on as its loop stops it: braked behind the 0.15 s delay, shorter than
    # the delay plus the braked lag (0.45 s: the brake acts on a speed 0.15 s old, so it
    # brakes harder than that lag), longer than the delay
    left, right = stop["wheel_coast_s"]
    assert 0.15 < right < left < 0.42 and stop["stop_time_s"] == pytest.approx(0.5 * (left + right))
    # a motor that stops faster than a brake would: it coasts, with its coasting lag
    quick = replace(slow, right_motor=MotorConfig(430.0, 0.15, 0.2, coast_time_constant_s=0.25))
    stop = tuned_controller(quick, 0.1)["controllers"]["default"]["stop"]
    assert stop["wheel_coast_s"] == [left, pytest.approx(0.4, rel=0.03)]


def test_tune_writes_a_profile_that_keeps_its_own_settings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = _profile(tmp_path / "robot.yaml")
    out = tmp_path / "tuned" / "robot.yaml"
    assert main(["tune", str(src), "-o", str(out), "--wheel-response", "0.2"]) == 0
    assert "wrote" in capsys.readouterr().out
    text = out.read_text()
    assert text.startswith("# fitted by hand\n# tune: ")
    config = load_config(str(out))
    assert config.sim.robot.right_motor.gain_rad_s_per_pwm == 0.06  # the profile's own
    right = config.wheels.right
    assert right.dead_zone_offset_pwm == 390.0 and right.offset_trim and right.anti_windup
    assert right.pid.kp == pytest.approx(0.25 / (0.06 * 0.2), abs=1e-4)
    assert right.pid.ki == pytest.approx(1 / (0.06 * 0.2), abs=1e-4)
    # (its 0.25 s motors lag the 0.2 s braked stop: they brake, and stop in that)
    assert right.brake_pwm_per_rad_s == pytest.approx((0.25 / 0.2 - 1) / 0.06, abs=1e-3)
    assert config.default_controller.stop.stop_time_s == pytest.approx(0.2, rel=0.03)
    assert config.default_controller.monitor.tracking_response_s == pytest.approx(0.45)
    assert config.legacy_wheels == load_config(None).legacy_wheels  # the legacy preset as it was
    # tuning the tuned profile again changes nothing (its note is not repeated)
    assert main(["tune", str(out), "-o", str(out), "--wheel-response", "0.2", "--force"]) == 0
    assert out.read_text() == text


def test_tune_refuses_to_overwrite_and_names_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = _profile(tmp_path / "robot.yaml")
    before = src.read_text()
    other = tmp_path / "other.yaml"
    other.write_text("# someone's\n")
    cases = [
        (["tune", str(src), "-o", str(src)], "is PROFILE itself"),
        (["tune", str(src), "-o", str(other)], "exists"),
        (["tune", str(tmp_path / "nope.yaml"), "-o", str(tmp_path / "x.yaml")], "no such file"),
        (["tune", str(src), "-o", str(tmp_path / "x.yaml"), "--wheel-response", "-1"], "wheel"),
        # a file that sets no motors of its own would be tuned for the built-in robot
        (["tune", str(other), "-o", str(tmp_path / "x.yaml")], "built-in robot's"),
    ]
    for argv, message in cases:
        assert main(argv) != 0
        assert message in capsys.readouterr().err
    assert src.read_text() == before and other.read_text() == "# someone's\n"
    assert not (tmp_path / "x.yaml").exists()


def test_a_profile_built_on_a_base_keeps_it_from_the_new_folder(tmp_path: Path) -> None:
    _profile(tmp_path / "robot.yaml")
    (tmp_path / "variant.yaml").write_text("base: robot.yaml\n")
    out = tmp_path / "deeper" / "variant-tuned.yaml"
    assert main(["tune", str(tmp_path / "variant.yaml"), "-o", str(out)]) == 0
    assert yaml.safe_load(out.read_text())["base"] == "../robot.yaml"
    assert load_config(str(out)).wheels.left.dead_zone_offset_pwm == 430.0


def _outcomes(config_path: Path, n: int) -> list:
    from nodes.sim.engine import Engine
    from nodes.sim.trials import sample_trials
    from nodes.simrun.sweep import resolve_noise

    cfg = resolve_noise(load_config(str(config_path)), True)
    engine = Engine(cfg.sim, cfg.controller("default"), cfg.wheel_loops("default"))
    trials = sample_trials(n, 0, "straight", cfg.trials, cfg.sim.robot, cfg.sim.world)
    return engine.run(trials).outcome


def test_the_tuned_default_controller_docks_the_slow_robot_the_fixed_one_cannot(
    tmp_path: Path,
) -> None:
    src = _profile(tmp_path / "robot.yaml")
    tuned = tmp_path / "tuned.yaml"
    assert main(["tune", str(src), "-o", str(tuned)]) == 0
    fixed, fitted = _outcomes(src, 40), _outcomes(tuned, 40)
    assert fitted.count("docked") == 40
    assert fixed.count("tracking_fault") >= 5  # the fixed monitor and loops fail it


def test_an_l_docking_drives_straight_into_its_front_stop() -> None:
    """corner.run_in_s: no steering over the last stretch before the front stop, so both
    wheels turn alike when they are stopped (the coast does not turn the robot)."""
    from nodes.sim.engine import Engine
    from nodes.sim.trials import sample_trials
    from nodes.simrun.sweep import resolve_noise

    cfg = resolve_noise(load_config(None), True)
    engine = Engine(cfg.sim, cfg.controller("default"), cfg.wheel_loops("default"))
    trials = sample_trials(20, 0, "L", cfg.trials, cfg.sim.robot, cfg.sim.world)
    seen = {"phase": None, "setpoints": None}
    last = np.full((20, 2), np.nan)  # the setpoints of each trial's last FINAL step

    def record(rec) -> None:  # type: ignore[no-untyped-def]
        phase = rec.controller.phase
        if seen["phase"] is not None:
            stopped = (seen["phase"] == 3) & (phase == 4)
            last[stopped] = seen["setpoints"][stopped]
        seen["phase"], seen["setpoints"] = phase.copy(), rec.setpoints.copy()

    results = engine.run(trials, recorder=record)
    assert results.outcome.count("docked") == 20
    assert np.isfinite(last).all()
    assert np.array_equal(last[:, 0], last[:, 1])


def test_a_profile_with_uncertain_dead_zones_gets_low_offsets_and_a_dead_zone_search() -> None:
    """tune on a robot whose dead zones vary (motor_spread modes or sigma): each offset
    BELOW_SDS standard deviations below the dead zone, a stalled wheel's ramp that climbs
    BELOW_SDS + ABOVE_SDS of them within START_S less a wheel lag, the dead-zone search (its
    delay the robot's), STALL_FRACTION, and the monitor's start allowance START_S; without a
    spread all off (0 and false, written, so they override a base profile's)."""
    import math
    from dataclasses import replace

    from nodes.sim.robot import MotorSpread
    from pipeline.tune import (
        ABOVE_SDS,
        ALIGN_LEARN_SWINGS,
        BELOW_SDS,
        GAIN_LEARN_SWINGS,
        GAIN_SWING_SDS,
        OVERRUN_BRAKE_RAD_S,
        REIN_FRACTION,
        STALL_FRACTION,
        START_S,
        braked_stop_s,
        tuned_controller,
        wheel_response_s,
    )

    robot = load_config(None).sim.robot
    fixed = tuned_controller(robot)
    assert fixed["wheels"]["left"]["stall_ramp_pwm_s"] == 0.0
    assert fixed["wheels"]["left"]["dead_zone_search"] is False
    assert fixed["wheels"]["left"]["stall_fraction"] == 0.0
    assert fixed["controllers"]["default"]["monitor"]["tracking_start_s"] == 0.0
    modes = ((0.1, 0.0, 30.0, -8.0, 0.0), (0.0, 0.2, 40.0, 6.0, 0.0))
    spread = MotorSpread(dead_zone_sigma_pwm=0.0, modes=modes)
    assert spread.dead_zone_sds() == pytest.approx((50.0, 10.0))
    both = MotorSpread(dead_zone_sigma_pwm=10.0, modes=modes)
    assert both.dead_zone_sds()[1] == pytest.approx(math.sqrt(200.0))
    tuned = tuned_controller(replace(robot, motor_spread=spread, actuation_delay_s=0.01))
    wheels = tuned["wheels"]
    assert wheels["left"]["dead_zone_offset_pwm"] == pytest.approx(480.0 - BELOW_SDS * 50.0)
    assert wheels["right"]["dead_zone_offset_pwm"] == pytest.approx(450.0 - BELOW_SDS * 10.0)
    lag = max(0.08 + 0.01, 0.1)  # the built-in motors' lag and the delay, at least 0.1 s
    climb = (BELOW_SDS + ABOVE_SDS) * 50.0
    assert wheels["left"]["stall_ramp_pwm_s"] == pytest.approx(climb / (START_S - lag), abs=0.01)
    assert wheels["left"]["dead_zone_search"] is True
    assert wheels["left"]["search_delay_s"] == pytest.approx(0.01)
    assert wheels["right"]["stall_fraction"] == STALL_FRACTION
    ramp = wheels["left"]["stall_ramp_pwm_s"]
    assert wheels["left"]["rein_pwm_s"] == pytest.approx(REIN_FRACTION * ramp, abs=0.01)
    assert fixed["wheels"]["left"]["rein_pwm_s"] == 0.0  # (no spread: no ramp, no reins)
    assert tuned["controllers"]["default"]["monitor"]["tracking_start_s"] == START_S
    # ... and brakes from the dead zone its driving shows (the fit's gain), not the offset
    assert wheels["left"]["motor_gain_rad_s_per_pwm"] == pytest.approx(
        robot.left_motor.gain_rad_s_per_pwm
    )
    assert fixed["wheels"]["left"]["motor_gain_rad_s_per_pwm"] == 0.0
    # ... from above it by what a motor one sd of the spread's gain stronger misreads
    assert wheels["left"]["motor_gain_sd"] == pytest.approx(0.1, abs=1e-4)
    assert wheels["right"]["motor_gain_sd"] == pytest.approx(0.2, abs=1e-4)
    assert fixed["wheels"]["left"]["motor_gain_sd"] == 0.0
    # ... and brakes a moving wheel that overruns its setpoint inside its dead zone
    assert wheels["right"]["overrun_brake_rad_s"] == OVERRUN_BRAKE_RAD_S > 0
    assert fixed["wheels"]["right"]["overrun_brake_rad_s"] == 0.0
    # ... and learns a gentler brake where one reverses its wheel, and from swings
    assert wheels["left"]["brake_learn"] is True and fixed["wheels"]["left"]["brake_learn"] is False
    # ... and boosts the brake of a wheel slowing slower than the braked lag it tunes for
    drawn = replace(robot, motor_spread=spread, actuation_delay_s=0.01)
    braked = braked_stop_s(wheel_response_s(drawn), 0.01)
    assert braked > 0 and wheels["left"]["brake_boost_s"] == pytest.approx(braked, abs=1e-4)
    assert fixed["wheels"]["left"]["brake_boost_s"] == 0.0
    # ... and halves the PI gains of a wheel that swings quickly about its setpoint
    assert wheels["right"]["gain_learn_swings"] == GAIN_LEARN_SWINGS > 0
    assert fixed["wheels"]["right"]["gain_learn_swings"] == 0
    # ... beyond 1.5 rad/s, or GAIN_SWING_SDS of the speed noise where that is more
    assert wheels["left"]["gain_swing_rad_s"] == 1.5 >= GAIN_SWING_SDS * robot.speed_noise_rad_s
    noisy = replace(robot, motor_spread=spread, actuation_delay_s=0.01, speed_noise_rad_s=1.0)
    noisy_wheels = tuned_controller(noisy)["wheels"]
    assert noisy_wheels["right"]["gain_swing_rad_s"] == pytest.approx(GAIN_SWING_SDS * 1.0)
    steering = tuned["controllers"]["default"]["steering"]
    assert steering["align_learn_swings"] == ALIGN_LEARN_SWINGS > 0


def _braked_loop(**brake: float) -> Dict[str, Any]:
    """A wheel loop's overrides (PI for a 0.25 rad/s-per-PWM motor, its offset 60 PWM below
    a 400 PWM dead zone) with the ``brake`` settings."""
    return {
        "dead_zone_offset_pwm": 340.0,
        "pid": {"kp": 24.0, "ki": 20.0, "kd": 0.0},
        "offset_trim": True,
        "anti_windup": True,
        "hold_integral": True,
        **brake,
    }


def test_a_wheel_whose_dead_zone_lies_above_its_offset_brakes_from_what_its_driving_showed() -> (
    None
):
    """A drawn motor 60 PWM above the loop's offset (a spread profile's offsets lie below its
    dead zones): braked from the offset it coasts on with its own lag; with the motor's gain
    (motor_gain_rad_s_per_pwm) the brake starts from the dead zone the driving showed and the
    wheel stops as the brake was made to, within a few tenths."""
    from nodes.sim.robot import MotorConfig
    from pipeline.tune import run_on_s

    robot = load_config(None).sim.robot
    motor = MotorConfig(400.0, 0.25, 1.2, coast_time_constant_s=1.2)
    wheel = _braked_loop(brake_pwm_per_rad_s=20.0)
    from_offset = run_on_s(robot, motor, wheel)
    from_driving = run_on_s(robot, motor, {**wheel, "motor_gain_rad_s_per_pwm": 0.25})
    on_the_dead_zone = run_on_s(robot, motor, {**wheel, "dead_zone_offset_pwm": 400.0})
    assert from_offset > 0.8  # (it coasts most of its 1.2 s lag)
    assert from_driving < 0.4
    assert from_driving == pytest.approx(on_the_dead_zone, abs=0.05)


def test_a_motor_stronger_than_the_fit_is_braked_from_above_the_dead_zone_its_driving_read() -> (
    None
):
    """A drawn motor 1.8 x stronger than the gain its loop reads its dead zone with drives
    at less PWM above it than that gain asks: the reading is 2.6 rad/s (1/0.25 - 1/0.45) =
    5.8 PWM low, and a gentle brake from it stays inside the dead zone, so the wheel coasts
    on with its 1.2 s lag. With the spread's log-gain sd (motor_gain_sd = ln 1.8) the brake
    starts from the strong motor's dead zone and the wheel stops about as fast as one braked
    from its true dead zone. The cost: the fit's own motor is braked harder than designed."""
    import math

    from nodes.sim.robot import MotorConfig
    from pipeline.tune import run_on_s

    robot = load_config(None).sim.robot
    strong = MotorConfig(400.0, 0.45, 1.2, coast_time_constant_s=1.2)
    wheel = _braked_loop(brake_pwm_per_rad_s=1.0, motor_gain_rad_s_per_pwm=0.25)
    read_low = run_on_s(robot, strong, wheel)
    margin = run_on_s(robot, strong, {**wheel, "motor_gain_sd": math.log(1.8)})
    true = run_on_s(robot, strong, {**wheel, "motor_gain_rad_s_per_pwm": 0.45})
    assert read_low > 1.0  # (it coasts)
    assert margin < 0.7
    assert margin == pytest.approx(true, abs=0.1)
    fit = MotorConfig(400.0, 0.25, 1.2, coast_time_constant_s=1.2)
    assert run_on_s(robot, fit, {**wheel, "motor_gain_sd": math.log(1.8)}) < run_on_s(
        robot, fit, wheel
    )


def test_a_profile_whose_motors_vary_gets_wheel_loops_slow_enough_for_its_quick_draws() -> None:
    """wheel_response_s: without a spread (or a delay) the requested response; with one, the
    response that keeps PHASE_MARGIN_RAD on a motor SPREAD_SDS stronger and quicker than the
    fit behind the delay, and the PI gains and alignment follow that response; the PI's
    integral time is that of a motor SPREAD_SDS slower."""
    import math
    from dataclasses import replace

    from nodes.sim.robot import MotorSpread
    from pipeline.tune import PHASE_MARGIN_RAD, SPREAD_SDS, tuned_controller, wheel_response_s

    robot = replace(load_config(None).sim.robot, actuation_delay_s=0.1)
    assert wheel_response_s(robot, 0.1) == 0.1
    spread = MotorSpread(time_constant_sigma=0.3, modes=((0.2, 0.0, 0.0, 0.0, 0.4),))
    assert spread.lag_sd() == pytest.approx(0.5)
    varied = replace(robot, motor_spread=spread)
    ratio = math.exp(SPREAD_SDS * (0.2 + 0.5))
    wanted = ratio * 0.1 / (0.5 * math.pi - PHASE_MARGIN_RAD) - 0.1
    assert wheel_response_s(varied, 0.1) == pytest.approx(wanted, abs=1e-4) and wanted > 0.1
    assert wheel_response_s(varied, 2.0) == 2.0  # (a slower one asked for stays)
    assert wheel_response_s(replace(varied, actuation_delay_s=0.0), 0.1) == 0.1
    tuned = tuned_controller(varied, 0.1)
    k, tau = robot.left_motor.gain_rad_s_per_pwm, robot.left_motor.time_constant_s
    pid = tuned["wheels"]["left"]["pid"]
    # ... and its integral time is the lag of a motor SPREAD_SDS slower than the fit
    slow = math.exp(SPREAD_SDS * 0.5)
    assert pid["ki"] == pytest.approx(1.0 / (k * (wanted + 0.1) * slow), rel=1e-3)
    assert pid["kp"] == pytest.approx(tau / (k * (wanted + 0.1)), rel=1e-3)
    assert pid["kp"] / pid["ki"] == pytest.approx(tau * slow, rel=1e-3)
    assert tuned["controllers"]["default"]["align_pid"]["kp"] == pytest.approx(
        6.0 * 0.12 / (wanted + 0.1), rel=1e-3
    )


def test_a_slow_robot_gets_a_longer_start_search() -> None:
    """A robot whose wheels lag 0.3 s gets at least four lags to start (the ramp climbs in
    the three after the first), not START_S."""
    from dataclasses import replace

    from nodes.sim.robot import MotorSpread
    from pipeline.tune import ABOVE_SDS, BELOW_SDS, tuned_controller

    robot = load_config(None).sim.robot
    slow = replace(robot.left_motor, time_constant_s=0.3)
    spread = MotorSpread(dead_zone_sigma_pwm=20.0)
    robot = replace(robot, left_motor=slow, right_motor=slow, motor_spread=spread)
    tuned = tuned_controller(robot)
    assert tuned["controllers"]["default"]["monitor"]["tracking_start_s"] == pytest.approx(1.2)
    ramp = tuned["wheels"]["left"]["stall_ramp_pwm_s"]
    assert ramp == pytest.approx((BELOW_SDS + ABOVE_SDS) * 20.0 / 0.9, abs=0.01)


def test_a_profile_whose_gains_vary_waits_longer_for_a_weak_wheel_not_a_runaway() -> None:
    """Log-gain standard deviations 0.3 / 0.5 (modes and sigma together): a wheel counts as
    stalled after the response of a loop on a motor TRACKING_GAIN_SDS sd weaker than the fit
    (the larger sd), (lam + theta) exp(sd); it counts as running away after the motor lag, as
    without a spread (a spinning wheel swings the tail into the wall)."""
    import math
    from dataclasses import replace

    from nodes.sim.robot import MotorSpread
    from pipeline.tune import TRACKING_GAIN_SDS, tuned_controller

    robot = load_config(None).sim.robot
    spread = MotorSpread(gain_sigma=0.3, modes=((0.0, 0.4, 0.0, 0.0, 0.0),))
    assert spread.gain_sds() == pytest.approx((0.3, 0.5))
    tuned = tuned_controller(replace(robot, motor_spread=spread, actuation_delay_s=0.02), 0.1)
    monitor = tuned["controllers"]["default"]["monitor"]
    weak = 0.12 * math.exp(TRACKING_GAIN_SDS * 0.5)
    assert monitor["tracking_time_s"] == pytest.approx(weak, abs=1e-4) and weak > 0.1
    assert monitor["runaway_time_s"] == pytest.approx(0.1)
    # no gain spread: the lag alone, as before
    fixed = tuned_controller(replace(robot, actuation_delay_s=0.02), 0.1)
    assert fixed["controllers"]["default"]["monitor"]["tracking_time_s"] == pytest.approx(0.1)


@pytest.mark.parametrize("name", ["vc200.yaml", "vc200-nominal.yaml", "vc200-identified.yaml"])
def test_the_shipped_profiles_are_what_tune_makes_of_them(tmp_path: Path, name: str) -> None:
    """Tuning a shipped robot profile again changes none of its settings: its controller is
    the current tune's (a change to pipeline/tune.py must re-tune them)."""
    src = Path(__file__).resolve().parent.parent / "config" / "robots" / name
    out = tmp_path / name
    assert main(["tune", str(src), "-o", str(out)]) == 0
    assert load_config(str(out)) == load_config(str(src))
    # a robot whose wheels scatter its heading, or whose motors are drawn per trial (trimmed at
    # rest from a loose band), holds a retry's corridor exit; a calm one backs off at once, as
    # the default does, trimmed too: from the stop's own band; the drawn one with more pulses
    tuned = load_config(str(out)).controller("default")
    hold = {"vc200-nominal.yaml": 0.0, "vc200.yaml": SPREAD_RETRY_HOLD_S}.get(name, RETRY_HOLD_S)
    assert tuned.retry.retry_corridor_hold_s == hold
    assert tuned.trim.trim_enabled and tuned.trim.trim_learn
    # ... the drawn one's alignment integral held within ALIGN_INTEGRAL_LIMIT_RAD_S
    assert tuned.align_pid.integral_limit == (0.5 if name == "vc200.yaml" else 0.0)
    assert (tuned.trim.trim_stop_angle_rad > 0.006) == (name != "vc200-nominal.yaml")
    assert (tuned.trim.trim_max_pulses == SPREAD_TRIM_PULSES) == (name == "vc200.yaml")
    # ... and sidesteps beyond its band: the scattering one's 3 mm, the drawn one's 10 mm
    bands = {"vc200.yaml": SPREAD_SIDESTEP_BAND_MM, "vc200-identified.yaml": SIDESTEP_BAND_MM}
    assert tuned.trim.trim_distance_band_mm == bands.get(name, 0.0)
    # ... and an L still landing at the end wall docks as far off as a sidestep takes out
    assert (tuned.corner.end_wall_band_mm > 0) == (name != "vc200-nominal.yaml")


def test_the_stop_time_puts_a_delayed_robot_s_front_stop_on_its_setpoint() -> None:
    """The motors the rides identify start 0.16 s after their command and are braked at a
    stop: the first-order run-on (the delay plus the braked lag, 0.47 s) stopped their L
    dockings 10 mm short of the front setpoint (median, 1000 trials); the run-on simulated
    as the wheel loops stop them, 0.39 s, puts the stop on it (the profile's speed noise and
    its trim at rest off: the run-on alone)."""
    from dataclasses import replace

    from nodes.simrun.sweep import run_sweep, sample_sweep
    from pipeline.tune import braked_stop_s

    config = load_config(Path("config/robots/vc200-identified.yaml"))
    robot = replace(config.sim.robot, speed_noise_rad_s=0.0)
    moving = replace(config.default_controller.trim, trim_enabled=False)
    config = replace(
        config,
        sim=replace(config.sim, robot=robot),
        default_controller=replace(config.default_controller, trim=moving),
    )
    stop = config.default_controller.stop
    modelled = robot.actuation_delay_s + braked_stop_s(0.1, robot.actuation_delay_s)
    assert stop.stop_time_s < modelled - 0.05
    trials = sample_sweep(config, ["L"], 40, 3)
    (tuned,), _ = run_sweep(config, trials)
    first_order = replace(stop, stop_time_s=modelled, wheel_coast_s=(modelled, modelled))
    controller = replace(config.default_controller, stop=first_order)
    (longer,), _ = run_sweep(replace(config, default_controller=controller), trials)
    assert tuned.docked.all() and longer.docked.all()
    assert abs(np.median(tuned.front_error_mm)) < 2.0
    assert np.median(longer.front_error_mm) > 6.0


@pytest.mark.parametrize("wall", ["straight", "L"])
def test_our_controller_docks_across_the_calibrated_profile_s_spread(wall: str) -> None:
    """config/robots/vc200.yaml draws its motors from the folds' spread (lags 0.5-3.6 s at 2
    sd, dead zones +-26 / +-48 PWM): its tune (a wheel response bounded for the quick draws,
    the integral time of the slow ones, brakes from the driven dead zone and against an
    overrun, learnt where they reverse a wheel; the trim at rest with the nominal motors'
    pulses; the alignment halved for a robot that swings) docks nearly all of them without
    collisions, within 0.012 rad p95 (stopping while moving: 97 % at 0.040 rad; the tune
    before those: 39-42 % docked, 2-4 % collided)."""
    from nodes.simrun.sweep import run_sweep, sample_sweep

    config = load_config(Path(__file__).resolve().parent.parent / "config/robots/vc200.yaml")
    assert config.default_controller.trim.trim_enabled
    (res,), _ = run_sweep(config, sample_sweep(config, [wall], 300, 0), noise=True)
    assert res.outcome.count("docked") >= 0.97 * 300
    assert res.outcome.count("collision") <= 2
    docked = np.array(res.outcome) == "docked"
    assert np.percentile(np.abs(res.angle_error_rad[docked]), 95) <= 0.012


def _vc200_with_motors(left: object, right: object, identify: bool = False) -> AgvConfig:
    """config/robots/vc200.yaml, its controller and loops as tuned, on the motors ``left``
    and ``right`` (MotorConfig) in every trial; the loops' motor fit (identify_motor, on as
    tuned) only with ``identify``, so that each learning is seen alone."""
    from dataclasses import replace

    from nodes.sim.robot import MotorSpread

    config = load_config(Path(__file__).resolve().parent.parent / "config/robots/vc200.yaml")
    robot = replace(
        config.sim.robot, motor_spread=MotorSpread(), left_motor=left, right_motor=right
    )
    wheels = config.wheels
    assert wheels.left.identify_motor and wheels.right.identify_motor
    sides = {
        side: replace(getattr(wheels, side), identify_motor=identify) for side in ("left", "right")
    }
    return replace(config, sim=replace(config.sim, robot=robot), wheels=replace(wheels, **sides))


def test_a_spread_s_slow_weak_draws_dock_once_their_wheels_fit_kp_to_their_motors() -> None:
    """A robot of the VC200 spread's slow end (lags of 4.1 s, 3.2 x the fit's; gains 0.74 /
    0.52 x): the loops tuned for the fit answer it 4-6 x later than tuned and its alignment
    swings about the wall until ALIGN times out (the other learnings on, as tuned); with
    identify_motor (as tuned) each wheel's kp follows the motor its driving identifies and it
    docks."""
    from nodes.sim.robot import MotorConfig

    left = MotorConfig(237.6, 0.342, 4.13, coast_time_constant_s=3.71)
    right = MotorConfig(290.1, 0.118, 4.13, coast_time_constant_s=3.71)
    docked = {on: _straight_docked(_vc200_with_motors(left, right, on), 24) for on in (0, 1)}
    assert docked[0] <= 18 < 23 <= docked[1]


def _straight_docked(config: AgvConfig, trials: int) -> int:
    """How many of ``trials`` straight trials (seed 0, noisy) ``config`` docks."""
    from nodes.simrun.sweep import run_sweep, sample_sweep

    (res,), _ = run_sweep(config, sample_sweep(config, ["straight"], trials, 0), noise=True)
    return res.outcome.count("docked")


def test_a_spread_s_slowest_draws_stop_swinging_once_they_learn_from_their_swings() -> None:
    """A robot of the VC200 spread's slow end (lags of 3.8 s, 3 x the fit's) under the
    controller tuned for the spread: its alignment swings about the wall's angle until ALIGN
    times out in most trials; halving its alignment output after ALIGN_LEARN_SWINGS swings
    (align_learn_swings, as tuned) docks most of them."""
    from dataclasses import replace

    from nodes.sim.robot import MotorConfig

    config = _vc200_with_motors(
        MotorConfig(255.0, 0.40, 3.8, coast_time_constant_s=3.4),
        MotorConfig(316.0, 0.133, 3.8, coast_time_constant_s=3.4),
    )
    ctrl = config.default_controller
    assert ctrl.steering.align_learn_swings > 0
    docked = {}
    for swings in (0, ctrl.steering.align_learn_swings):
        steering = replace(ctrl.steering, align_learn_swings=swings)
        learning = replace(config, default_controller=replace(ctrl, steering=steering))
        docked[swings] = _straight_docked(learning, 24)
    assert docked[0] <= 12 < 18 <= docked[ctrl.steering.align_learn_swings]


def test_a_spread_s_quickest_draws_dock_once_their_wheels_learn_from_their_swings() -> None:
    """A robot of the VC200 spread's quick end (lags of 0.29 s, 0.22 x the fit's; gains 1.5 /
    2.4 x, dead zones 92 / 182 PWM above the fit's) under the wheel loops tuned for the
    spread: its loops limit-cycle and a third of its straight trials time out in ALIGN;
    halving a wheel's PI gains after GAIN_LEARN_SWINGS quick swings about its setpoint
    (gain_learn_swings, as tuned) docks most of them."""
    from dataclasses import replace

    from nodes.sim.robot import MotorConfig

    config = _vc200_with_motors(
        MotorConfig(398.0, 0.715, 0.29, coast_time_constant_s=0.26),
        MotorConfig(607.0, 0.544, 0.29, coast_time_constant_s=0.26),
    )
    wheels = config.wheels
    swings = wheels.left.gain_learn_swings
    assert swings > 0 and wheels.right.gain_learn_swings == swings
    docked = {}
    for learnt in (0, swings):
        sides = {
            side: replace(getattr(wheels, side), gain_learn_swings=learnt)
            for side in ("left", "right")
        }
        docked[learnt] = _straight_docked(replace(config, wheels=replace(wheels, **sides)), 48)
    assert docked[0] <= 36 < 40 <= docked[swings]  # (30 and 45 as tuned now)


def test_a_stops_heading_scatter_predicts_the_dockings_angle(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """stop_scatter_rad: none without speed noise, about proportional to it, seeded; on the
    identified motors with their measured speed noise twice it is the p95 angle at rest that
    our controller's straight dockings reach stopping while moving (within 30 %; the trim at
    rest, which their tune turns on, off); tune prints it and writes it into the profile's
    header."""
    from dataclasses import replace

    from nodes.simrun.sweep import run_sweep, sample_sweep
    from pipeline.tune import stop_scatter_rad, tuned_controller

    config = load_config(Path("config/robots/vc200-identified.yaml"))
    robot = config.sim.robot
    assert robot.speed_noise_rad_s > 0.5
    tuned = tuned_controller(robot, sensor=config.sim.pololu)
    scatter = stop_scatter_rad(robot, tuned)
    assert scatter == stop_scatter_rad(robot, tuned)  # seeded
    assert stop_scatter_rad(replace(robot, speed_noise_rad_s=0.0), tuned) == 0.0
    half = stop_scatter_rad(replace(robot, speed_noise_rad_s=0.5 * robot.speed_noise_rad_s), tuned)
    assert half == pytest.approx(0.5 * scatter, rel=0.2)
    controller = config.default_controller
    moving = replace(controller, trim=replace(controller.trim, trim_enabled=False))
    config = replace(config, default_controller=moving)
    (res,), _ = run_sweep(config, sample_sweep(config, ["straight"], 200, 0), noise=True)
    docked = np.array(res.outcome) == "docked"
    assert docked.sum() >= 20
    p95 = float(np.quantile(np.abs(res.angle_error_rad[docked]), 0.95))
    assert 0.7 < p95 / (2.0 * scatter) < 1.3
    # the CLI says it, the header holds it
    out = tmp_path / "tuned.yaml"
    assert main(["tune", "config/robots/vc200-identified.yaml", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert f"a stop scatters the heading by {scatter:.4f} rad" in err
    assert "beyond the stop's 0.006 rad band" in err
    assert f"# tune: a stop scatters the heading by {scatter:.4f} rad" in out.read_text()
