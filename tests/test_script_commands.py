"""The legacy script's wheel commands rebuilt from a log, and motors driven by them open loop
(pipeline/script_commands.py: agv-sim calibrate's wheel-trajectory term)."""

from dataclasses import replace
from pathlib import Path
from typing import Dict, List

import numpy as np
import pytest

from nodes.sim.engine import Engine, StepRecord
from nodes.sim.robot import MotorConfig
from nodes.sim.settings import AgvConfig, resolve_noise
from nodes.sim.trials import TrialSet, trial_seeds
from pipeline.rides import load_rides, replay_config
from pipeline.script_commands import (
    WheelLog,
    command_range,
    open_loop_batch,
    open_loop_many,
    open_loop_rms,
    open_loop_speeds,
    script_pwm,
    script_pwm_limit,
    wheel_logs,
)

RIDES = Path(__file__).resolve().parents[2] / "shared" / "data" / "legacy-robot" / "rides_500_2"
needs_rides = pytest.mark.skipif(not RIDES.is_dir(), reason="no shared legacy rides")

PAUSE_S = 2.0
BASE = 2.5


def _robot_config() -> AgvConfig:
    """Slow motors that coast longer than they drive, behind a 2-step delay and a ramp; side
    readings that never drop out (a dropped reading makes the legacy preset stand still for
    a step, which the script, reading on through its median, did not do)."""
    config = AgvConfig()
    pololu = replace(config.sim.pololu, dropout_probability=0.0)
    robot = replace(
        config.sim.robot,
        left_motor=MotorConfig(455.0, 0.12, 0.5, coast_time_constant_s=1.0),
        right_motor=MotorConfig(435.0, 0.15, 0.7, coast_time_constant_s=1.2),
        actuation_delay_s=2 * config.sim.dt_s,
        pwm_slew_per_s=3000.0,
    )
    return replace(config, sim=replace(config.sim, robot=robot, pololu=pololu))


def _legacy_run(config: AgvConfig) -> Dict[str, np.ndarray]:
    """One straight legacy docking as a replay runs it (the script's pause, no monitor), its
    steps recorded: time, the controller's angle and setpoint, the encoders, the PWM and the
    true wheel speeds at each step's start, until the controller stops."""
    cfg = resolve_noise(replay_config(config, "legacy", pause_s=PAUSE_S), True)
    engine = Engine(cfg.sim, cfg.controller("legacy"), cfg.wheel_loops("legacy"))
    trials = TrialSet(
        "straight",
        np.array([0]),
        trial_seeds(3, "straight", np.array([0])),
        np.array([700.0]),
        np.array([0.1]),
        np.array([BASE]),
        np.array([500.0]),
        np.array([np.nan]),
        np.array([0.0]),
    )
    rows: List[Dict[str, np.ndarray]] = []

    def record(rec: StepRecord) -> None:
        if rec.running[0]:
            rows.append(
                {
                    "time_s": np.array(rec.time_s),
                    "angle_rad": rec.telemetry.angle_rad[0].copy(),
                    "angle_setpoint_rad": rec.telemetry.angle_setpoint_rad[0].copy(),
                    "encoders": rec.encoders[0].copy(),
                    "setpoints": rec.setpoints[0].copy(),
                    "pwm": rec.pwm[0].copy(),
                    "wheel_rad_s": rec.wheel_rad_s[0].copy(),
                }
            )

    engine.run(trials, recorder=record)
    stop = next(i for i, r in enumerate(rows) if np.all(r["setpoints"] == 0.0))
    return {k: np.array([r[k] for r in rows[:stop]]) for k in rows[0]}  # (logged until it stops)


def test_the_scripts_pwm_is_rebuilt_from_what_it_logged() -> None:
    """Fed the angle, angle setpoint and wheel speeds a legacy docking logged, script_pwm
    gives back the PWM its wheel loops sent, step for step (the first step over the pause)."""
    config = _robot_config()
    run = _legacy_run(config)
    assert len(run["time_s"]) > 100 and np.any(run["pwm"] == 0.0)  # (cut outputs included)

    def rebuilt(pause_s: float) -> np.ndarray:
        angles = (run["angle_rad"], run["angle_setpoint_rad"])
        return script_pwm(config, run["time_s"], *angles, run["encoders"], BASE, pause_s)

    np.testing.assert_allclose(rebuilt(PAUSE_S), run["pwm"], atol=1e-9)
    # another pause is another first step: the start's PWM differs
    other = rebuilt(0.5)
    assert abs(other[0, 1] - run["pwm"][0, 1]) > 5.0


def test_the_scripts_commands_beyond_our_loops_range_are_cut_and_counted() -> None:
    """A stalled start whose pause winds the wheel PIDs to their limit: the script sent its
    limit plus the offsets (1480 / 1450), our loops send ±1000, and command_range counts
    every such row."""
    config = AgvConfig()
    n = 50
    time_s, zeros, stalled = np.arange(n) * 0.015, np.zeros(n), np.zeros((n, 2))
    args = (config, time_s, zeros, zeros, stalled, BASE, 100.0)
    sent = script_pwm(*args, limited=False)
    cut = script_pwm(*args)
    assert (sent == [1480.0, 1450.0]).all() and (cut == 1000.0).all()
    wheels = config.wheel_loops("legacy")
    assert [script_pwm_limit(w) for w in (wheels.left, wheels.right)] == [1480.0, 1450.0]
    log = WheelLog("stalled", time_s, cut, stalled, sent)
    reached = command_range(config, [log])
    assert reached == {"peak_pwm": 1480.0, "rows": n, "beyond_rows": n, "limit_pwm": 1000.0}
    # a row within the limit on both wheels is not counted; a log without them: None
    within = WheelLog("half", time_s, cut, stalled, np.where(time_s[:, None] < 0.3, 500.0, sent))
    assert command_range(config, [within])["beyond_rows"] == n - 20
    assert command_range(config, [replace(log, sent_pwm=None)]) is None


def test_motors_driven_open_loop_turn_as_the_simulators_do() -> None:
    """open_loop_speeds, fed a docking's PWM, gives the wheel speeds the simulator's motors
    had (command delay, driver ramp, driven and coasting lags); other motors miss them."""
    config = _robot_config()
    run = _legacy_run(config)
    log = WheelLog("run", run["time_s"], run["pwm"], run["wheel_rad_s"])
    robot = config.sim.robot
    np.testing.assert_allclose(open_loop_speeds(robot, log), run["wheel_rad_s"], atol=1e-9)
    assert open_loop_rms(robot, [log]) == pytest.approx(0.0, abs=1e-9)
    same_lag = replace(robot, left_motor=replace(robot.left_motor, coast_time_constant_s=0.0))
    assert open_loop_rms(same_lag, [log]) > 0.05
    assert open_loop_rms(replace(robot, pwm_slew_per_s=0.0), [log]) > 0.01
    assert np.isnan(open_loop_rms(robot, []))


def test_robots_in_one_open_loop_batch_each_get_their_own_run() -> None:
    """open_loop_many: robots of other motors, delays and ramps (none included) batched
    together give each exactly the speeds its own batch gives, log by log."""
    config = _robot_config()
    run = _legacy_run(config)
    logs = [
        WheelLog("run", run["time_s"], run["pwm"], run["wheel_rad_s"]),
        WheelLog("half", run["time_s"][::2], run["pwm"][::2], run["wheel_rad_s"][::2]),
    ]
    robot = config.sim.robot
    robots = [
        robot,
        replace(robot, actuation_delay_s=0.3, pwm_slew_per_s=0.0),
        replace(robot, left_motor=MotorConfig(470.0, 0.2, 0.3), pwm_slew_per_s=12000.0),
    ]
    together = open_loop_many(robots, logs)
    assert [len(per_robot) for per_robot in together] == [2, 2, 2]
    for alone, batched in zip((open_loop_batch(r, logs) for r in robots), together):
        for a, b in zip(alone, batched):
            assert np.array_equal(a, b)
    assert not np.array_equal(together[0][0], together[1][0])


@needs_rides
def test_identify_steps_its_differences_in_one_batch_and_fits_as_scipy_does(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """identify hands least_squares a map that runs every finite-difference step of a
    Jacobian in one open-loop batch: the fit, its standard errors and its misses are exactly
    those of scipy's own step-by-step differences."""
    import scipy.optimize  # type: ignore[import-untyped]

    import pipeline.calibrate as calibrate

    monkeypatch.setattr(calibrate, "IDENTIFY_STARTS", ())
    monkeypatch.setattr(calibrate, "IDENTIFY_EVALUATIONS", 8)
    rides, _ = load_rides([RIDES / "ride_10.csv", RIDES / "ride_4.csv"])
    config = _robot_config()
    logs = wheel_logs(rides, config)
    batched = calibrate.identify(config, logs)
    plain = scipy.optimize.least_squares

    def step_by_step(*args: object, **kwargs: object) -> object:
        assert callable(kwargs.pop("workers"))
        return plain(*args, **kwargs)

    monkeypatch.setattr(scipy.optimize, "least_squares", step_by_step)
    assert calibrate.identify(config, logs) == batched
    params = calibrate.IDENTIFY_PARAMS
    assert batched.values != calibrate.decode(calibrate._encode(config, params), params)


def test_a_coasting_wheel_keeps_its_own_lag() -> None:
    """MotorConfig.coast_time_constant_s: an undriven wheel (PWM within the dead zone) slows
    with it; 0 keeps the driven lag (the built-in robot)."""
    from nodes.sim.robot import Drive

    config = _robot_config()
    drive = Drive(config.sim.robot, np.zeros((1, 3)))
    drive.wheel_rad_s[:] = 4.0
    drive.step(np.array([[400.0, 0.0]]), 0.5)  # both inside their dead zones
    np.testing.assert_allclose(drive.wheel_rad_s[0], 4.0 * np.exp(-0.5 / np.array([1.0, 1.2])))
    built_in = AgvConfig().sim.robot
    assert built_in.left_motor.coast_lag_s == built_in.left_motor.time_constant_s
    drive = Drive(built_in, np.zeros((1, 3)))
    drive.wheel_rad_s[:] = 4.0
    drive.step(np.zeros((1, 2)), 0.1)
    lag = built_in.left_motor.time_constant_s
    np.testing.assert_allclose(drive.wheel_rad_s[0], 4.0 * np.exp(-0.1 / lag))


@needs_rides
def test_the_rides_wheel_logs_tell_a_relay_motor_from_a_slow_one() -> None:
    """On a shared ride, a motor thrown to its top speed by a few PWM above its dead zone (a
    closed-loop fit that only matched the wheels' averages) misses the logged speeds by far
    more than slow motors near those the script's commands identify."""
    rides, _ = load_rides([RIDES / "ride_10.csv", RIDES / "ride_4.csv"])
    logs = wheel_logs(rides, AgvConfig())
    assert [log.name for log in logs] == ["rides_500_2/ride_10", "rides_500_2/ride_4"]
    assert logs[0].pwm.shape == logs[0].speed_rad_s.shape == (len(logs[0].time_s), 2)
    robot = AgvConfig().sim.robot
    relay = replace(
        robot,
        left_motor=MotorConfig(435.0, 0.94, 0.055),
        right_motor=MotorConfig(362.0, 0.18, 0.055),
    )
    slow = replace(
        robot,
        left_motor=MotorConfig(454.0, 0.12, 0.55, coast_time_constant_s=0.9),
        right_motor=MotorConfig(434.0, 0.15, 0.8, coast_time_constant_s=1.05),
        actuation_delay_s=0.15,
    )
    assert open_loop_rms(relay, logs) > 5.0
    assert open_loop_rms(slow, logs) < 1.2


@needs_rides
def test_identify_writes_a_profile_of_the_motors_the_wheel_logs_show(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """agv-sim identify on two shared rides: a profile whose motors, driven open loop by the
    script's commands, miss the logged wheel speeds by far less than the built-in motors it
    starts from, with its provenance, each value's standard error and our controller tuned
    for them; it refuses to
    overwrite, and rides that log no wheel speeds (rides_new_500) or a missing file are
    named."""
    import pipeline.calibrate
    from nodes.sim.settings import load_config
    from nodes.simrun.cli import main

    # (two of the nine starts, to keep the test short: the built-in motors' own is a third)
    monkeypatch.setattr(pipeline.calibrate, "IDENTIFY_STARTS", ((0.0, 0.5), (0.15, 0.1)))
    rides = [str(RIDES / "ride_10.csv"), str(RIDES / "ride_4.csv")]
    out = tmp_path / "robot.yaml"
    assert main(["identify", *rides, "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith(f"wrote {out}")
    text = out.read_text()
    assert text.startswith("# Robot profile identified by agv-sim identify")
    assert '"rides_500_2/ride_10", "rides_500_2/ride_4"' in text
    profile = load_config(str(out))
    logs = wheel_logs(load_rides([Path(r) for r in rides])[0], profile)
    found = open_loop_rms(profile.sim.robot, logs)
    start = open_loop_rms(AgvConfig().sim.robot, logs)
    assert found < 1.2 < 3.0 < start
    assert f'"wheel_trajectory_rms_rad_s": {round(found, 4)}' in printed
    # each value's standard error: positive, or None where the fit holds it at a bound or the
    # residuals do not depend on it (the ramp, on two rides), in the output and the header
    import json

    result = json.loads(printed[printed.index("{") :])
    # the fit started from the built-in motors and from every IDENTIFY_STARTS pair, and kept
    # the start whose fit misses least (the profile written from its values, rounded)
    misses = [start["rms_rad_s"] for start in result["starts"]]
    assert len(misses) == 3
    assert found == pytest.approx(min(misses), abs=0.01)
    errors = result["standard_errors"]
    assert all(e is None or 0.0 < e < float("inf") for e in errors.values())
    assert errors["left_gain"] is not None and errors["left_dead_zone"] is not None
    assert f"#   left_gain: {profile.sim.robot.left_motor.gain_rad_s_per_pwm:.4g} +- " in text
    assert profile.sim.robot.left_motor.coast_time_constant_s > 0.0
    from pipeline.tune import tuned_controller

    tuned = tuned_controller(profile.sim.robot)["wheels"]["left"]  # (tuned for its motors)
    assert profile.wheels.left.dead_zone_offset_pwm == tuned["dead_zone_offset_pwm"]
    assert profile.wheels.left.pid.kp == tuned["pid"]["kp"] != AgvConfig().wheels.left.pid.kp
    assert profile.sim.robot.motor_spread.any is False
    # the speed noise measured from the wheels' scatter in closed loop: replayed as the script
    # ran, the profile's robot leaves as much of its turn unexplained by its motors as the
    # rides' wheels do (pipeline.closed_loop_noise), and the feedback's turn gain below 1
    # like theirs; open loop the same noise scatters at least as far (pipeline.wheel_turns)
    from pipeline.wheel_turns import wheel_turns

    noise = result["speed_noise"]
    assert profile.sim.robot.speed_noise_rad_s == pytest.approx(noise["speed_noise_rad_s"])
    assert 0.2 < noise["speed_noise_rad_s"] < 5.0
    assert noise["replayed_unexplained_rad"] == pytest.approx(
        noise["real_unexplained_rad"], rel=0.15
    )
    assert noise["replayed_turn_gain"] < 0.9 and noise["real_turn_gain"] < 0.9
    assert noise["speed_noise_rad_s"] >= noise["open_loop_rad_s"]
    assert f"with a speed noise of {noise['speed_noise_rad_s']:g} rad/s they leave" in text
    turns = wheel_turns(profile.sim.robot, logs)
    assert turns is not None and 0.8 < turns["ratio"] < 1.6
    before = out.read_text()
    new_rides = RIDES.parent / "rides_new_500"
    cases = [
        (["identify", *rides, "-o", str(out)], "already exists"),
        (["identify", str(new_rides), "-o", str(tmp_path / "x.yaml")], "none of the given rides"),
        (["identify", str(tmp_path / "nope.csv"), "-o", str(tmp_path / "x.yaml")], "nope.csv"),
    ]
    for argv, message in cases:
        assert main(argv) != 0
        assert message in capsys.readouterr().err
    assert out.read_text() == before and not (tmp_path / "x.yaml").exists()
    # --no-speed-noise: the motors alone, the same motors
    alone = tmp_path / "alone.yaml"
    assert main(["identify", *rides, "-o", str(alone), "--no-speed-noise"]) == 0
    assert json.loads(capsys.readouterr().out.split("\n", 1)[1])["speed_noise"] is None
    calm = load_config(str(alone)).sim.robot
    assert calm.speed_noise_rad_s == 0.0 and calm.left_motor == profile.sim.robot.left_motor
    assert "(the motors alone, no scatter)" in alone.read_text()
