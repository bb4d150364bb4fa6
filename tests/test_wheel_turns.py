"""The turn a ride's wheels make beyond what its commands predict, against the one a profile's
speed noise makes (pipeline/wheel_turns.py: agv-sim compare's ``wheel_turns``)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from nodes.sim.robot import MotorConfig, RobotConfig
from pipeline.script_commands import WheelLog, open_loop_batch, open_loop_speeds
from pipeline.wheel_turns import matching_speed_noise, turn_rate, wheel_turns, window_turns

RIDES = Path(__file__).resolve().parents[2] / "shared" / "data" / "legacy-robot"
needs_rides = pytest.mark.skipif(not (RIDES / "rides_500_2").is_dir(), reason="no shared rides")


def _robot(noise: float = 0.0) -> RobotConfig:
    return replace(
        RobotConfig(),
        left_motor=MotorConfig(450.0, 0.12, 0.45),
        right_motor=MotorConfig(430.0, 0.12, 0.45),
        actuation_delay_s=0.1,
        speed_noise_rad_s=noise,
    )


def _logs(robot: RobotConfig, rides: int = 6) -> list:
    """Rides of a script that weaves: PWM about 480 each, a slow differential swing, at a
    jittered ~70 Hz; each log's speeds are the robot's own open-loop ones (no scatter)."""
    rng = np.random.default_rng(4)
    logs = []
    for k in range(rides):
        time_s = np.cumsum(rng.uniform(0.01, 0.02, 600))
        swing = 15.0 * np.sin(2.0 * np.pi * 0.4 * time_s + k)
        pwm = np.stack([480.0 - swing, 470.0 + swing], axis=1)
        log = WheelLog(f"ride_{k}", time_s, pwm, np.zeros((600, 2)))
        logs.append(replace(log, speed_rad_s=open_loop_speeds(robot, log)))
    return logs


def test_window_turns_integrate_the_yaw_rate_over_moving_windows() -> None:
    time_s = np.arange(200) * 0.0625  # (steps a binary float holds exactly)
    rate = np.full(len(time_s), 0.5)
    moving = np.ones(len(time_s), dtype=bool)
    turns = window_turns(time_s, rate, moving, 0.625)
    np.testing.assert_allclose(turns, 0.3125)
    assert len(turns) == len(time_s) - 10
    moving[100] = False  # a stop: every window over it is left out
    held = window_turns(time_s, rate, moving, 0.625)
    assert len(held) == len(turns) - 11
    assert len(window_turns(time_s[:1], rate[:1], moving[:1])) == 0


def test_turn_rate_is_the_differential_drives_yaw_rate() -> None:
    robot = RobotConfig()
    speeds = np.array([[2.0, 2.0], [1.0, 3.0]])
    expected = robot.wheel_radius_mm * 2.0 / robot.track_width_mm
    np.testing.assert_allclose(turn_rate(speeds, robot), [0.0, expected])


def test_a_ride_that_its_motors_explain_leaves_no_turn_unexplained() -> None:
    robot = _robot()
    turns = wheel_turns(robot, _logs(robot))
    assert turns is not None
    assert turns["turn_gain"] == pytest.approx(1.0, abs=1e-6)
    assert turns["real_unexplained_rad"] == pytest.approx(0.0, abs=1e-9)
    assert turns["simulated_rad"] == 0.0  # (no speed noise)
    assert wheel_turns(robot, []) is None


def test_a_scatter_like_the_profiles_own_matches_its_speed_noise() -> None:
    """Logs whose wheels scatter as a 0.6 rad/s speed noise makes them (one seed) give an
    unexplained turn that the profile with that noise reproduces (another seed), one with a
    tenth of it does not."""
    noisy = _robot(0.6)
    quiet = _logs(noisy)
    scattered = open_loop_batch(noisy, quiet, noise_seed=11)
    logs = [replace(log, speed_rad_s=s) for log, s in zip(quiet, scattered)]
    turns = wheel_turns(noisy, logs)
    assert turns is not None
    assert turns["turn_gain"] == pytest.approx(1.0, abs=0.1)
    assert turns["real_unexplained_rad"] > 0.01
    assert 0.8 < turns["ratio"] < 1.25
    assert wheel_turns(noisy, logs) == turns  # seeded
    calm = wheel_turns(_robot(0.06), logs)
    assert calm is not None and calm["ratio"] < 0.2


def test_the_matching_speed_noise_is_the_one_that_scattered_the_logs() -> None:
    """Logs scattered by a 0.6 rad/s speed noise (one seed): matching_speed_noise finds about
    0.6 rad/s from the motors alone (other seeds), and the noise it finds reproduces their
    unexplained turn; logs its motors explain have none to match."""
    noisy = _robot(0.6)
    quiet = _logs(noisy)
    scattered = open_loop_batch(noisy, quiet, noise_seed=11)
    logs = [replace(log, speed_rad_s=s) for log, s in zip(quiet, scattered)]
    found = matching_speed_noise(_robot(), logs)
    assert found is not None
    assert found["speed_noise_rad_s"] == pytest.approx(0.6, rel=0.15)
    assert found["simulated_rad"] == pytest.approx(found["real_unexplained_rad"], rel=0.02)
    assert matching_speed_noise(_robot(), _logs(_robot())) is None
    assert matching_speed_noise(_robot(), []) is None


def test_a_robot_that_turns_half_as_hard_reads_a_turn_gain_of_a_half() -> None:
    """Logged wheels that keep the motors' mean speed but half their difference: the real turn
    is half the predicted one, and nothing else is left unexplained."""
    robot = _robot()
    logs = []
    for log in _logs(robot):
        mean = log.speed_rad_s.mean(axis=1, keepdims=True)
        half = 0.25 * (log.speed_rad_s[:, 1:] - log.speed_rad_s[:, :1])
        logs.append(replace(log, speed_rad_s=np.hstack([mean - half, mean + half])))
    turns = wheel_turns(robot, logs)
    assert turns is not None
    assert turns["turn_gain"] == pytest.approx(0.5, abs=1e-6)
    assert turns["real_unexplained_rad"] == pytest.approx(0.0, abs=1e-9)


@needs_rides
def test_the_shared_rides_wheels_scatter_beyond_the_shipped_profiles_noise() -> None:
    """On the shared rides the identified motors leave a turn of several hundredths of a
    radian per 0.6 s unexplained, which their profile's measured speed noise makes too, and
    far more than the calibrated profile's speed noise makes."""
    from nodes.sim.settings import load_config
    from pipeline.rides import load_rides
    from pipeline.script_commands import wheel_logs

    profiles = Path(__file__).resolve().parents[1] / "config" / "robots"
    rides, _ = load_rides([RIDES / "rides_500_2", RIDES / "rides_new_500"])
    identified = load_config(profiles / "vc200-identified.yaml")
    logs = wheel_logs(rides, identified)
    assert len(logs) == 12
    turns = wheel_turns(identified.sim.robot, logs)
    assert turns is not None
    assert 0.03 < turns["real_unexplained_rad"] < 0.1
    assert 0.3 < turns["turn_gain"] < 0.8
    assert 0.8 < turns["ratio"] < 1.25  # (its speed noise measured so: agv-sim identify)
    shipped = load_config(profiles / "vc200.yaml")
    ours = wheel_turns(shipped.sim.robot, wheel_logs(rides, shipped))
    assert ours is not None and ours["ratio"] < 0.2


def _identified_rides() -> tuple:
    from nodes.sim.settings import load_config
    from pipeline.rides import load_rides

    profiles = Path(__file__).resolve().parents[1] / "config" / "robots"
    rides, _ = load_rides([RIDES / "rides_500_2"])
    return load_config(profiles / "vc200-identified.yaml"), rides[:6]


def _with_noise(config: object, sigma: float) -> object:
    robot = replace(config.sim.robot, speed_noise_rad_s=sigma)  # type: ignore[attr-defined]
    return replace(config, sim=replace(config.sim, robot=robot))  # type: ignore[attr-defined, type-var]


@needs_rides
def test_a_closed_loop_on_scattering_wheels_reads_a_turn_gain_below_one() -> None:
    """Replays of the rides logged as the script logged (closed_loop_noise.replayed_logs) on
    motors that are exactly the predictor's: without speed noise the motors explain every
    turn; with it the wheel PIDs answer the scatter, so the commands carry part of it and
    the real turn follows the predicted one by well under 1, as the rides' does."""
    from pipeline.closed_loop_noise import replayed_logs

    config, rides = _identified_rides()
    quiet = replace(config.sim.robot, speed_noise_rad_s=0.0)
    calm = wheel_turns(quiet, replayed_logs(_with_noise(config, 0.0), rides, repeats=1))
    assert calm is not None and calm["turn_gain"] == pytest.approx(1.0, abs=1e-6)
    assert calm["real_unexplained_rad"] == pytest.approx(0.0, abs=1e-9)
    noisy = wheel_turns(quiet, replayed_logs(_with_noise(config, 1.2), rides, repeats=2))
    assert noisy is not None and noisy["turn_gain"] < 0.8 and noisy["real_unexplained_rad"] > 0.02


@needs_rides
def test_the_closed_loop_measure_finds_the_noise_that_made_the_logs() -> None:
    """Logs replayed with a speed noise of 0.8 rad/s (their own seed) stand for the rides:
    the open-loop match reads it near (0.80 on these replays, each step as long as the
    campaign's script's; 0.74 when every step was one length), and replayed_speed_noise,
    started well below it, finds it."""
    from pipeline.closed_loop_noise import replayed_logs, replayed_speed_noise

    config, rides = _identified_rides()
    made = replayed_logs(_with_noise(config, 0.8), rides, repeats=1, seed=7)
    logs = [replace(log, name=ride.name) for log, ride in zip(made, rides)]
    quiet = replace(config.sim.robot, speed_noise_rad_s=0.0)
    start = matching_speed_noise(quiet, logs)
    assert start is not None and 0.7 < start["speed_noise_rad_s"] < 0.9
    found = replayed_speed_noise(config, rides, logs, 0.6)
    assert found is not None
    assert found["speed_noise_rad_s"] == pytest.approx(0.8, rel=0.12)
    assert replayed_speed_noise(config, rides, [], 1.0) is None
