"""agv-sim compare: real rides' starts replayed in the simulator and scored against them."""

import json
from pathlib import Path

import numpy as np
import pytest

from nodes.simrun.cli import main
from pipeline.rides import compare, load_rides, overshoot_mm

RIDES = Path(__file__).resolve().parents[2] / "shared" / "data" / "legacy-robot" / "rides_500_2"
needs_rides = pytest.mark.skipif(not RIDES.is_dir(), reason="no shared legacy rides")


def test_overshoot_is_measured_past_the_setpoint_away_from_the_start() -> None:
    # from 700 down to a 500 setpoint: 430 is 70 mm past it
    assert overshoot_mm(np.array([700, 600, 430, 480, 505.0]), 500, 700) == pytest.approx(70)
    # from 300 up: never past 500, so the largest value is how short it stayed (negative)
    assert overshoot_mm(np.array([300, 420, 495, np.nan]), 500, 300) == pytest.approx(-5)


@needs_rides
def test_compare_scores_each_ride_and_the_mean_predictor(tmp_path: Path) -> None:
    from nodes.sim.settings import AgvConfig

    rides, skipped = load_rides([RIDES / "ride_11.csv", RIDES / "ride_2.csv"])
    assert skipped == [] and [r.name for r in rides] == [
        "rides_500_2/ride_11",
        "rides_500_2/ride_2",
    ]
    # ride 11 swings 216 mm past the setpoint (beyond the 50 mm band), ride 2 only 11 mm
    assert rides[0].overshoot_mm > 200 and rides[1].overshoot_mm < 50
    summary = compare(AgvConfig(), rides, repeats=3, seed=0)
    assert [row["ride"] for row in summary["per_ride"]] == [r.name for r in rides]
    for row in summary["per_ride"]:
        assert sum(row["outcomes"].values()) == 3
        q = row["docking_distance_mm"]
        assert q["p05"] <= q["p50"] <= q["p95"]
    # two rides: each one's mean predictor is the other ride
    real = [r.docking_distance_mm for r in rides]
    assert summary["docking_distance"]["mean_predictor_mae_mm"] == pytest.approx(
        abs(real[0] - real[1])
    )
    sims = [row["docking_distance_mm"]["p50"] for row in summary["per_ride"]]
    mae = np.mean(np.abs(np.array(sims) - real))
    assert summary["docking_distance"]["mae_mm"] == pytest.approx(mae)
    assert summary["overshoot_share"]["real"] == 0.5
    assert 0.0 <= summary["coverage_90"] <= 1.0
    again = compare(AgvConfig(), rides, repeats=3, seed=0)
    assert again == summary  # seeded
    # the built-in motors driven by the script's own commands, against the logged wheels
    from pipeline.rides import format_comparison

    assert summary["wheel_trajectory_rms_rad_s"] > 0
    assert "miss the logged wheel speeds by" in format_comparison(summary)
    # and the turn the commands leave unexplained (the built-in robot has no speed noise)
    turns = summary["wheel_turns"]
    assert turns["windows"] > 0 and turns["real_unexplained_rad"] > 0
    assert turns["simulated_rad"] == 0.0
    # how far the script's own commands reached: these rides never past our loops' ±1000
    sent = summary["script_commands"]
    assert sent["rows"] > 0 and sent["limit_pwm"] == 1000.0
    assert 0 < sent["peak_pwm"] < 1000 and sent["beyond_rows"] == 0
    assert "iterations beyond the ±1000" in format_comparison(summary)
    assert "beyond what the motors predict" in format_comparison(summary)


@needs_rides
def test_compare_cli_json_and_bad_paths(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["compare", str(RIDES / "ride_2.csv"), "--repeats", "2", "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("docking_distance", "docking_time_mae_s", "final_distance_mae_mm", "coverage_90"):
        assert key in out
    assert out["controller"] == "legacy" and out["rides"] == 1
    assert main(["compare", str(tmp_path / "nowhere")]) != 0
    assert "nowhere: no such file or folder" in capsys.readouterr().err
    (tmp_path / "empty.csv").write_text("")
    assert main(["compare", str(tmp_path / "empty.csv"), "--quiet"]) != 0
    err = capsys.readouterr().err
    assert "skipped" in err and "empty.csv" in err and "no usable rides" in err


def test_the_engine_reports_each_trial_s_overshoot_in_any_number_of_processes() -> None:
    from nodes.sim.settings import AgvConfig
    from nodes.simrun.sweep import RecordOptions, run_sweep, sample_sweep

    config = AgvConfig()
    sets = sample_sweep(config, ["straight"], 6, 3)
    (one,), _ = run_sweep(config, sets, batch=4)
    (two,), _ = run_sweep(config, sets, batch=4, recording=RecordOptions(jobs=2))
    assert one.overshoot_mm is not None and np.isfinite(one.overshoot_mm).all()
    np.testing.assert_array_equal(one.overshoot_mm, two.overshoot_mm)
    # the default controller docks without swinging through the band (5 % of the setpoint)
    assert (one.overshoot_mm < 0.05 * sets[0].distance_setpoint_mm).all()


def test_params_map_the_unit_cube_onto_their_bounds_and_back() -> None:
    from nodes.sim.settings import AgvConfig
    from pipeline.calibrate import IDENTIFY_PARAMS, PARAMS, _encode, decode, with_params

    config = AgvConfig()
    values = decode(_encode(config))
    motor = config.sim.robot.left_motor
    assert values["left_gain"] == pytest.approx(motor.gain_rad_s_per_pwm)
    assert values["left_dead_zone"] == pytest.approx(motor.dead_zone_pwm)
    assert values["time_constant"] == pytest.approx(motor.time_constant_s)
    assert values["pwm_slew"] == pytest.approx(30000.0)  # the built-in 0 (no ramp): the top
    for p in PARAMS:
        assert p.value(0.0) == pytest.approx(p.low) and p.value(1.0) == pytest.approx(p.high)
    assert values["speed_noise"] == pytest.approx(0.05)  # the built-in 0: the low bound
    values.update(right_gain=0.2, time_constant=0.3, pwm_slew=2000.0, speed_noise=0.7)
    robot = with_params(config, values).sim.robot
    assert robot.right_motor.gain_rad_s_per_pwm == 0.2
    assert robot.left_motor.time_constant_s == robot.right_motor.time_constant_s == 0.3
    assert robot.pwm_slew_per_s == 2000.0 and robot.speed_noise_rad_s == 0.7
    # identify (open loop) does not fit the speed noise, which its least squares cannot see
    assert "speed_noise" not in {p.name for p in IDENTIFY_PARAMS}


def test_folds_cover_every_ride_once() -> None:
    from nodes.common.errors import DockingError
    from pipeline.calibrate import folds_of

    folds = folds_of(7, 3, seed=1)
    assert sorted(np.concatenate(folds).tolist()) == list(range(7))
    assert all(np.array_equal(a, b) for a, b in zip(folds, folds_of(7, 3, seed=1)))
    with pytest.raises(DockingError, match="--folds 9"):
        folds_of(7, 9, seed=1)


@needs_rides
def test_calibrate_writes_a_profile_every_config_loads(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from nodes.sim.settings import load_config

    out = tmp_path / "robot.yaml"
    argv = ["calibrate", *(str(RIDES / f"ride_{i}.csv") for i in (2, 8, 11)), "-o", str(out)]
    small = ["--folds", "2", "--generations", "2", "--popsize", "3", "--repeats", "1"]
    assert main([*argv, *small, "--score-repeats", "2"]) == 0
    printed = capsys.readouterr()
    assert "generation 2/2" in printed.err and "fold 2/2" in printed.err
    assert "docking_distance_mae_mm" in printed.out
    text = out.read_text()
    assert "rides_500_2/ride_11" in text and "commit:" in text and "+-" in text
    robot = load_config(str(out)).sim.robot  # a --config like any other
    report = json.loads((tmp_path / "robot.report.json").read_text())
    left_gain = report["values"]["left_gain"]
    assert robot.left_motor.gain_rad_s_per_pwm == pytest.approx(left_gain, abs=1e-6)
    delay = report["values"]["actuation_delay"]
    assert robot.actuation_delay_s == pytest.approx(delay, abs=1e-6)
    cv = report["cross_validation"]
    assert [row["ride"] for row in cv["per_ride"]] == [f"rides_500_2/ride_{i}" for i in (2, 8, 11)]
    assert len(cv["fits"]) == 2
    # every fit has the wheels' speed noise and the coasting lag, and the profile carries them
    assert all(f["speed_noise"] > 0 and f["coast_time_constant"] > 0 for f in cv["fits"])
    assert robot.speed_noise_rad_s == pytest.approx(report["values"]["speed_noise"], abs=1e-6)
    # the side ToF pair's errors, measured against these rides' scans, fitted with and
    # carried by the profile (sensors 2 and 3: front and rear side)
    tof = report["tof_errors"]
    assert tof["rides"] == [f"rides_500_2/ride_{i}" for i in (2, 8, 11)]
    pololu = load_config(str(out)).sim.pololu
    assert list(pololu.gain[2:]) == pytest.approx(tof["gain"], abs=1e-4)
    assert list(pololu.offset_mm[2:]) == pytest.approx(tof["offset_mm"], abs=0.01)
    assert pololu.gain[2] < 0.99 and "side ToF pair against the scanner" in printed.err
    assert "the scanner on 3 rides" in report["provenance"]["tof_errors"]
    # the fit on every ride starts from the folds' fit that fits them best, never worse
    started = report["provenance"]["started_from"]
    assert started["fold"] in (1, 2) and f"from fold {started['fold']}'s fit" in printed.err
    assert report["provenance"]["loss"] <= started["loss"]
    # the final distance scored per held-out ride: the MAE of the rows' medians
    rows = cv["per_ride"]
    finals = [abs(r["final_distance_mm"]["p50"] - r["real_final_distance_mm"]) for r in rows]
    assert cv["final_distance_mae_mm"] == pytest.approx(np.mean(finals))
    # the folds' spread: drawn per trial by the profile, and scored the same way
    spread = report["motor_spread"]
    assert cv["with_spread"]["motor_spread"] == spread
    assert len(spread["modes"]) == 2  # one per fold
    # the motors driven by the script's commands: the profile's, each fold's and the
    # identified ones' miss of the logged wheel speeds (the identified miss least)
    identified = report["identified"]["wheel_trajectory_rms_rad_s"]
    assert report["wheel_turns"]["windows"] > 0 and report["wheel_turns"]["simulated_rad"] > 0
    assert 0 < identified <= report["wheel_trajectory_rms_rad_s"]
    assert all(f["wheel_trajectory_rms_rad_s"] > 0 for f in cv["fits"])
    assert report["identified"]["coast_time_constant"] > 0
    np.testing.assert_allclose(robot.motor_spread.modes, spread["modes"])
    assert len(cv["with_spread"]["per_ride"]) == 3
    # ... and our default controller tuned for the fitted motors (pipeline/tune.py)
    from pipeline.tune import BELOW_SDS

    config = load_config(str(out))
    sd_left = robot.motor_spread.dead_zone_sds()[0]  # (offsets below the drawn dead zones)
    assert config.wheels.left.dead_zone_offset_pwm == pytest.approx(
        robot.left_motor.dead_zone_pwm - BELOW_SDS * sd_left, abs=1e-3
    )
    from pipeline.tune import tuned_controller

    tuned = tuned_controller(robot)["controllers"]["default"]["stop"]  # (braked or coasting)
    assert config.default_controller.stop.stop_time_s == pytest.approx(tuned["stop_time_s"])
    assert list(config.default_controller.stop.wheel_coast_s) == tuned["wheel_coast_s"]
    assert "# tune: " in text
    # the report's figures, and the profile's in-sample scores
    figures = tmp_path / "robot.report"
    names = sorted(p.name for p in figures.iterdir())
    assert names == [
        "angle.png",
        "distance.png",
        "docking_distance.png",
        "time_overshoot.png",
        "wheels.png",
        "wheels_open_loop.png",
    ]
    assert report["figures"] == [str(figures / name) for name in names]
    assert report["in_sample"]["rides"] == 3 and "coverage_90" in report["in_sample"]
    # the profile is never overwritten by accident
    assert main([*argv, *small]) != 0
    assert "exists" in capsys.readouterr().err


def test_ride_spread_pairs_only_rides_from_nearly_the_same_start() -> None:
    import math

    from pipeline.rides import Ride, ride_spread

    def ride(name: str, d: float, a: float, dist: float, t: float, final: float) -> Ride:
        return Ride(name, d, a, 2.5, 500.0, dist, t, final, 0.0)

    rides = [
        ride("a/1", 600, 0.0, 1000, 10.0, 505.0),
        ride("a/2", 650, 0.02, 1300, 14.0, 480.0),
        ride("a/3", 300, 0.3, 9, 99.0, 0.0),
    ]
    spread = ride_spread(rides)  # only 1 and 2 are near: 50 mm and 0.02 rad apart
    assert spread["pairs"] == 1 and spread["mean_abs_difference_mm"] == 300.0
    assert spread["sigma_mm"] == pytest.approx(300.0 * math.sqrt(math.pi) / 2)
    assert spread["mae_floor_mm"] == pytest.approx(300.0 / math.sqrt(2))
    # (one pair: every resample is that pair, so the floor's 90 % range is the floor)
    assert spread["mae_floor_90_mm"] == pytest.approx([300.0 / math.sqrt(2)] * 2)
    time_spread = spread["motion_time_s"]
    assert time_spread["pairs"] == 1 and time_spread["mean_abs_difference_s"] == 4.0
    assert time_spread["mae_floor_s"] == pytest.approx(4.0 / math.sqrt(2))
    assert spread["final_distance_mm"]["mean_abs_difference_mm"] == 25.0
    alone = ride_spread(rides[2:])
    assert alone["pairs"] == 0 and alone["motion_time_s"]["mae_floor_s"] is None


def test_the_folds_fits_give_the_motor_spread_each_trial_draws() -> None:
    """motor_spread_of: one mode per fold fit, its deviation from the fits' mean (log gains,
    dead zones, log lag) over sqrt(fits - 1), so the draws have the fits' covariance and move
    the values together; a profile with that spread gives each seed its own motors (none
    without noise), the same ones whatever the batch."""
    import math
    from dataclasses import replace

    import numpy as np

    from nodes.sim.robot import MODE_FIELDS, MotorSpread
    from nodes.sim.settings import AgvConfig
    from nodes.sim.simulator import Simulator
    from pipeline.calibrate import motor_spread_of, with_spread

    fits = [
        dict(left_gain=0.5, right_gain=0.2, left_dead_zone=400, right_dead_zone=420,
             time_constant=0.1),
        dict(left_gain=0.5 * math.e, right_gain=0.2 * math.e, left_dead_zone=440,
             right_dead_zone=440, time_constant=0.1 * math.e**2),
    ]  # fmt: skip
    spread = motor_spread_of(fits)
    # (x - mean) / sqrt(2 - 1): half the fits' difference each
    np.testing.assert_allclose(
        spread["modes"], [[-0.5, -0.5, -20, -10, -1.0], [0.5, 0.5, 20, 10, 1.0]], atol=1e-4
    )
    assert len(MODE_FIELDS) == 5
    # the modes' covariance is the fits' sample covariance
    modes = np.array(spread["modes"])
    x = np.array([[math.log(f["left_gain"]), math.log(f["right_gain"]), f["left_dead_zone"],
                   f["right_dead_zone"], math.log(f["time_constant"])] for f in fits])  # fmt: skip
    np.testing.assert_allclose(modes.T @ modes, np.cov(x.T), atol=1e-3)
    assert motor_spread_of(fits[:1]) == {}
    # a mode moves its values together: a higher gain with a higher dead zone, never apart
    one = MotorSpread(modes=((0.2, 0.0, 30.0, 0.0, 0.0),))
    step = one.deviations(np.zeros((3, 5)), np.array([[1.0], [-1.0], [2.0]]))
    np.testing.assert_allclose(step[:, 2] / step[:, 0], 150.0)
    assert not MotorSpread().any and one.any

    config = with_spread(AgvConfig(), spread).sim
    pose = np.zeros((3, 3))

    def motors(cfg: object, seeds: list) -> np.ndarray:
        return Simulator(cfg, "straight", pose[: len(seeds)], np.array(seeds)).drive._motors

    drawn = motors(config, [1, 2, 3])
    assert not np.allclose(drawn[0], drawn[1])  # each seed its own motors
    np.testing.assert_array_equal(motors(config, [2]), drawn[1:2])  # whatever the batch
    nominal = motors(AgvConfig().sim, [1]).repeat(2, 0)
    np.testing.assert_array_equal(motors(replace(config, noise=False), [1, 2]), nominal)
    # in the simulator too: each seed's left motor moves along the one mode
    robot = replace(AgvConfig().sim.robot, motor_spread=one)
    drawn = motors(replace(AgvConfig().sim, robot=robot), [1, 2, 3])
    ratio = (drawn[:, 0, 0] - nominal[0, 0, 0]) / np.log(drawn[:, 1, 0] / nominal[0, 1, 0])
    np.testing.assert_allclose(ratio, 150.0)
    np.testing.assert_array_equal(drawn[:, :, 1], nominal[:1, :, 1].repeat(3, 0))  # the right


def test_a_replay_runs_the_legacy_loop_at_the_rides_rate_on_the_latest_reading() -> None:
    """A ride's loop rate is its rows over their span; a legacy replay runs the campaign's
    rate (a kHz busy loop at MAX_REPLAY_RATE_HZ) and the median over the latest reading, and
    leaves the default preset and a rate it does not know alone."""
    import math

    import numpy as np

    from nodes.sim.settings import AgvConfig
    from pipeline.rides import MAX_REPLAY_RATE_HZ, loop_rate_hz, replay_config

    assert loop_rate_hz(np.array([0.0, 0.01, 0.03, 0.04, np.nan])) == pytest.approx(75.0)
    assert math.isnan(loop_rate_hz(np.array([1.0])))
    base = AgvConfig()
    fast = replay_config(base, "legacy", 2.0, 1800.0)
    assert fast.sim.control_rate_hz == MAX_REPLAY_RATE_HZ
    assert fast.legacy_controller.estimator.median_window == 1
    assert fast.legacy_controller.align_pid.first_dt_s == 2.0
    assert replay_config(base, "legacy", 0.0, 63.0).sim.control_rate_hz == 63.0
    assert replay_config(base, "legacy").sim.control_rate_hz == base.sim.control_rate_hz
    assert replay_config(base, "default", 2.0, 63.0) == base
    # the script's distance gain, where the rides show it
    gained = replay_config(base, "legacy", 0.0, 63.0, 0.002).legacy_controller.distance_pid
    assert gained.kp == 0.002
    kept = replay_config(base, "legacy", 0.0, 63.0).legacy_controller.distance_pid.kp
    assert kept == base.legacy_controller.distance_pid.kp
    # the rides' ToF dropouts, where they show them (the config's elsewhere)
    quiet = replay_config(base, "legacy", 0.0, 63.0, 0.002, 0.0).sim.pololu
    assert quiet.dropout_probability == 0.0 and base.sim.pololu.dropout_probability > 0
    assert replay_config(base, "legacy", 0.0, 63.0).sim.pololu == base.sim.pololu


def test_a_replay_draws_each_step_from_the_campaign_s_logged_step_lengths() -> None:
    """loop_steps_s: LOOP_STEP_QUANTILES quantiles of a log's times between rows (repeated
    stamps are no step; too few steps: none); a campaign takes their quantile-wise median;
    a legacy replay draws each step from them, but not a busy loop's (stepped at
    MAX_REPLAY_RATE_HZ) nor the default preset's."""
    from dataclasses import replace

    from nodes.sim.settings import AgvConfig
    from pipeline.rides import (
        LOOP_MIN_STEPS,
        LOOP_STEP_QUANTILES,
        Ride,
        campaigns,
        loop_steps_s,
        replay_config,
    )

    steps = np.tile([0.003, 0.008, 0.013, 0.0, 0.018], 40)  # (a repeated stamp in each five)
    found = loop_steps_s(np.concatenate([[0.0], np.cumsum(steps)]))
    assert len(found) == LOOP_STEP_QUANTILES
    assert found[0] == 0.003 and found[-1] == 0.018 and found[10] == pytest.approx(0.0105)
    assert list(found) == sorted(found)
    assert loop_steps_s(np.arange(LOOP_MIN_STEPS) * 0.01) == ()
    base = AgvConfig()
    replay = replay_config(base, "legacy", 0.0, 63.0, loop_steps_s=found)
    assert replay.sim.loop_step_quantiles_s == found
    assert replay_config(base, "legacy", 0.0, 1800.0, loop_steps_s=found).sim == replace(
        base.sim, control_rate_hz=200.0
    )
    assert replay_config(base, "default", 0.0, 63.0, loop_steps_s=found) == base

    def ride(name: str, steps: tuple) -> Ride:
        return Ride(name, 600, 0.0, 2.5, 500.0, 1000, 10.0, 500.0, 0.0, loop_steps_s=steps)

    rides = [ride("a/1", (0.002, 0.01, 0.03)), ride("a/2", (0.004, 0.012, 0.05)), ride("a/3", ())]
    rides.append(ride("a/4", (0.003, 0.02, 0.04)))
    (campaign,) = campaigns(rides, repeats=1)
    assert campaign.loop_steps_s == (0.003, 0.012, 0.04)
    assert campaign.config(base, "legacy").sim.loop_step_quantiles_s == (0.003, 0.012, 0.04)
    assert campaigns(rides[2:3], repeats=1)[0].loop_steps_s == ()


def test_the_rides_dropouts_are_read_from_their_logs() -> None:
    """dropout_share: the rows from the first valid pair of side readings on where either
    reading is blank, 0 or at the sensor's maximum range; the zero-filled rows before the
    first valid one do not count."""
    import math

    from pipeline.rides import dropout_share

    front = np.array([0.0, 0.0, 300.0, 301.0, 0.0, 302.0, 2000.0, 303.0, np.nan, 304.0])
    rear = np.full(10, 310.0)
    assert dropout_share(front, rear) == pytest.approx(3 / 8)
    assert dropout_share(rear, front) == pytest.approx(3 / 8)
    assert dropout_share(np.full(3, 320.0), rear[:3]) == 0.0
    assert math.isnan(dropout_share(np.zeros(3), rear[:3]))


def test_the_scripts_distance_gain_is_read_from_its_log() -> None:
    """angle setpoint / distance error on rows off the setpoint, neither zeroed (stop band)
    nor at the setpoint's limit; NaN where too few rows show it."""
    import math

    from pipeline.rides import GAIN_MIN_ROWS, distance_gain

    distance = np.linspace(900.0, 300.0, 61)
    error = distance - 500.0
    setpoint = np.clip(0.002 * error, -0.3, 0.3)  # saturates beyond +-150 mm
    setpoint[np.abs(error) < 50] = 0.0  # the stop band
    steps = {
        "distance_mm": distance,
        "distance_setpoint_mm": np.full(61, 500.0),
        "angle_setpoint_rad": setpoint,
    }
    assert distance_gain(steps) == pytest.approx(0.002)
    few = {k: v[25 : 25 + GAIN_MIN_ROWS] for k, v in steps.items()}  # mostly in the band
    assert math.isnan(distance_gain(few))
    assert math.isnan(distance_gain({"distance_mm": distance}))


def test_a_rides_track_holds_the_last_logged_value_until_its_log_ends() -> None:
    import math

    from pipeline.rides import TRACK_TIMES_S, track

    t = np.array([0.0, 0.4, 0.9, 1.2, 1.6])
    v = np.array([10.0, 11.0, np.nan, 13.0, 14.0])
    out = track(t, v)
    assert len(out) == len(TRACK_TIMES_S) and TRACK_TIMES_S[:3] == (0.5, 1.0, 1.5)
    assert out[:3] == (11.0, 11.0, 13.0)  # (the NaN row at 0.9 s is skipped)
    assert all(math.isnan(x) for x in out[3:])  # past the log's last row (1.6 s)
    assert all(math.isnan(x) for x in track(t, np.zeros(0)))


def test_each_campaign_replays_with_its_own_rides_distance_gain() -> None:
    import math

    from pipeline.rides import Ride, campaigns

    def ride(name: str, gain: float) -> Ride:
        return Ride(name, 600, 0.0, 2.5, 500.0, 1000, 10.0, 500.0, 0.0, distance_gain=gain)

    rides = [ride("a/1", 0.001), ride("a/2", math.nan), ride("b/1", 0.002), ride("c/1", math.nan)]
    found = campaigns(rides, repeats=2)
    assert [c.trials.tolist() for c in found] == [[0, 1, 2, 3], [4, 5], [6, 7]]
    assert found[0].distance_gain == 0.001 and found[1].distance_gain == 0.002
    assert math.isnan(found[2].distance_gain)
    base = __import__("nodes.sim.settings", fromlist=["AgvConfig"]).AgvConfig()
    assert found[1].config(base, "legacy").legacy_controller.distance_pid.kp == 0.002


@needs_rides
def test_the_fit_scores_the_distance_and_angle_over_time() -> None:
    """loss_terms' track terms: the squared miss of the simulated distance and angle (mean
    over repeats) at TRACK_TIMES_S, over SCALES; a ride that logged nothing there is skipped."""
    import math
    from dataclasses import replace

    from nodes.sim.settings import AgvConfig
    from pipeline.calibrate import SCALES, loss_terms, simulate

    (ride,), _ = load_rides([RIDES / "ride_2.csv"])
    assert len(ride.track_distance_mm) == len(ride.track_angle_rad) > 0
    sim = simulate(AgvConfig(), [ride], 2, 0)
    own = np.nanmean(sim.track, axis=1)[0]  # (times, 2)
    assert np.isfinite(own).all()
    same = replace(ride, track_distance_mm=tuple(own[:, 0]), track_angle_rad=tuple(own[:, 1]))
    terms = loss_terms(sim, [same], 0.1)
    assert terms["track_distance"] == pytest.approx(0.0) and terms["track_angle"] == 0.0
    off = replace(same, track_distance_mm=tuple(own[:, 0] + SCALES["track_distance"]))
    assert loss_terms(sim, [off], 0.1)["track_distance"] == pytest.approx(1.0)
    unlogged = replace(same, track_angle_rad=(math.nan,) * len(own))
    assert loss_terms(sim, [unlogged], 0.1)["track_angle"] == 0.0


def test_each_wheels_peak_and_cruise_are_read_from_the_log() -> None:
    """ride_features keeps the wheels apart: a left wheel that runs at twice the right's shows
    in each wheel's peak and cruise ratio, while the time to move is the wheels' mean's."""
    import math

    from pipeline.rides import CRUISE_S, MOVING_RAD_S, START_WINDOW_S, ride_features

    t = np.arange(0.0, 7.0, 0.01)
    right = np.where(t < 0.2, 0.0, 2.0)
    right[(t > 0.5) & (t < 0.6)] = 3.0  # the start's peak, inside START_WINDOW_S
    left = 2.0 * right
    peak, moving, cruise = ride_features(t, left, right, base_speed=2.5)
    assert START_WINDOW_S > 0.6 and CRUISE_S[0] > 0.6
    assert peak == (6.0, 3.0)
    assert cruise == pytest.approx((4.0 / 2.5, 2.0 / 2.5))
    assert moving == pytest.approx(0.2) and MOVING_RAD_S < 3.0
    nothing = ride_features(t, np.full_like(t, np.nan), right, 2.5)
    assert all(math.isnan(x) for x in (*nothing[0], nothing[1], *nothing[2]))


def test_the_wheels_cycle_is_read_from_the_log_over_the_cruise() -> None:
    """cruise_spread: over CRUISE_S each wheel's standard deviation and that of the right less
    the left: a left wheel saw-toothing +-1 rad/s beside a steady right one turns the robot
    as much as it cycles; the start's peak, outside CRUISE_S, does not count."""
    import math

    from pipeline.rides import CRUISE_S, cruise_spread

    t = np.arange(0.0, 7.0, 0.01)
    right = np.where(t < 1.0, 6.0, 2.5)
    left = right + np.where(np.floor(t / 0.25) % 2 == 0, 1.0, -1.0)
    (left_sd, right_sd), turn_sd = cruise_spread(t, left, right)
    assert CRUISE_S[0] > 1.0
    assert left_sd == pytest.approx(1.0, abs=0.01) and right_sd == pytest.approx(0.0)
    assert turn_sd == pytest.approx(left_sd)
    # both wheels cycling together do not turn the robot
    (sd, _), together = cruise_spread(t, left, left)
    assert sd == pytest.approx(1.0, abs=0.01) and together == pytest.approx(0.0)
    sds, turn = cruise_spread(t, np.full_like(t, np.nan), right)
    assert math.isnan(turn) and all(math.isnan(x) for x in sds)


@needs_rides
def test_the_fit_scores_the_wheels_cycle_against_the_log() -> None:
    """The replay's wheel cycle (WheelFeatures: each wheel's and the turn's standard deviation
    over CRUISE_S, from the encoders) is what the fit compares with the log's: a ride given
    its own replay's values costs nothing, one a SCALE off costs 1."""
    from dataclasses import replace

    from nodes.sim.settings import AgvConfig
    from pipeline.calibrate import SCALES, loss_terms, simulate

    (ride,), _ = load_rides([RIDES / "ride_2.csv"])
    assert np.isfinite(ride.turn_sd_rad_s) and np.isfinite(ride.cruise_sd_rad_s).all()
    sim = simulate(AgvConfig(), [ride], 2, 0)
    assert sim.cruise_sd.shape == (1, 2, 2) and sim.turn_sd.shape == (1, 2)
    assert (sim.turn_sd > 0).all() and (sim.cruise_sd > 0).all()
    own_sd = tuple(np.nanmean(sim.cruise_sd, axis=1)[0])
    own_turn = float(np.nanmean(sim.turn_sd))
    same = replace(ride, cruise_sd_rad_s=own_sd, turn_sd_rad_s=own_turn)
    terms = loss_terms(sim, [same], 0.1)
    assert terms["cruise_sd"] == pytest.approx(0.0) and terms["turn_sd"] == pytest.approx(0.0)
    off = replace(same, turn_sd_rad_s=own_turn + SCALES["turn_sd"])
    assert loss_terms(sim, [off], 0.1)["turn_sd"] == pytest.approx(1.0)


@needs_rides
def test_the_fit_scores_each_wheel_apart() -> None:
    """loss_terms' wheel terms compare each wheel's simulated peak and cruise ratio with the
    log's: a miss on the left wheel alone costs half a squared miss over its SCALE."""
    from dataclasses import replace

    from nodes.sim.settings import AgvConfig
    from pipeline.calibrate import SCALES, loss_terms, simulate

    (ride,), _ = load_rides([RIDES / "ride_2.csv"])
    sim = simulate(AgvConfig(), [ride], 2, 0)
    assert sim.peak.shape == sim.cruise_ratio.shape == (1, 2, 2)
    own_peak = tuple(np.nanmean(sim.peak, axis=1)[0])
    own_cruise = tuple(np.nanmean(sim.cruise_ratio, axis=1)[0])
    same = replace(ride, start_peak_rad_s=own_peak, cruise_ratio=own_cruise)
    terms = loss_terms(sim, [same], 0.1)
    assert terms["peak"] == pytest.approx(0.0) and terms["cruise"] == pytest.approx(0.0)
    left_off = replace(same, start_peak_rad_s=(own_peak[0] + SCALES["peak"], own_peak[1]))
    assert loss_terms(sim, [left_off], 0.1)["peak"] == pytest.approx(0.5)


def test_a_folds_fit_starts_from_its_identified_motors(monkeypatch: pytest.MonkeyPatch) -> None:
    """fold_start: the motors identify finds on the training rides' wheel logs, with the
    config's speed noise (SPEED_NOISE_START where it has none); None without wheel logs."""
    from dataclasses import replace

    import pipeline.calibrate as calibrate
    from nodes.sim.settings import AgvConfig

    found = {"left_gain": 0.2, "time_constant": 0.6}
    seen = []

    def fake_identify(config: AgvConfig, logs: list) -> calibrate.Identified:
        seen.append(len(logs))
        return calibrate.Identified(dict(found), {}, [])

    monkeypatch.setattr(calibrate, "identify", fake_identify)
    config = AgvConfig()
    assert calibrate.fold_start(config, []) is None and seen == []
    start = calibrate.fold_start(config, ["log"])  # type: ignore[list-item]
    assert start == {**found, "speed_noise": calibrate.SPEED_NOISE_START} and seen == [1]
    noisy = replace(
        config, sim=replace(config.sim, robot=replace(config.sim.robot, speed_noise_rad_s=0.4))
    )
    assert calibrate.fold_start(noisy, ["log"])["speed_noise"] == 0.4  # type: ignore[index,list-item]


@needs_rides
def test_identify_cross_validates_each_fold_on_its_own_wheel_logs(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """identify --folds K: each fold's motors are identified from its training rides' wheel
    logs alone (never a held-out ride's), its held-out rides replayed with them and scored
    against the training folds' mean; the scores go into the output and the header; a
    --folds the rides cannot fill is refused before anything is written."""
    import pipeline.calibrate as calibrate
    from nodes.sim.settings import load_config

    profiles = Path(__file__).resolve().parents[1] / "config" / "robots"
    motors = load_config(profiles / "vc200-identified.yaml").sim.robot
    values = {
        "left_gain": motors.left_motor.gain_rad_s_per_pwm,
        "right_gain": motors.right_motor.gain_rad_s_per_pwm,
        "left_dead_zone": motors.left_motor.dead_zone_pwm,
        "right_dead_zone": motors.right_motor.dead_zone_pwm,
        "time_constant": motors.left_motor.time_constant_s,
        "actuation_delay": motors.actuation_delay_s,
        "pwm_slew": motors.pwm_slew_per_s,
        "coast_time_constant": motors.left_motor.coast_time_constant_s,
    }
    seen: list = []

    def fake_identify(config: object, logs: list, say: object = None) -> calibrate.Identified:
        seen.append(sorted(log.name for log in logs))
        return calibrate.Identified(dict(values), {p: None for p in values}, [])

    monkeypatch.setattr(calibrate, "identify", fake_identify)
    out = tmp_path / "robot.yaml"
    argv = ["identify", str(RIDES), "-o", str(out), "--no-speed-noise", "--folds", "3"]
    assert main([*argv, "--score-repeats", "2"]) == 0
    printed = capsys.readouterr().out
    cv = json.loads(printed[printed.index("{") :])["cross_validation"]
    rides, _ = load_rides([RIDES])
    assert [len(f["held_out"]) for f in cv["fits"]] == [4, 4, 4]
    for fold, logs in zip(cv["fits"], seen[:3]):
        assert not set(fold["held_out"]) & set(logs)  # (its motors: its training rides')
        assert len(logs) == len(rides) - 4
    assert len(seen) == 4 and len(seen[3]) == len(rides)  # (then the profile: every ride)
    assert cv["docking_distance_mae_mm"] > 0 and cv["mean_predictor_mae_mm"] > 0
    assert cv["ratio"] == pytest.approx(cv["docking_distance_mae_mm"] / cv["mean_predictor_mae_mm"])
    assert 0.0 <= cv["coverage_90"] <= 1.0 and len(cv["per_ride"]) == len(rides)
    assert "with_spread" in cv and "motor_spread" not in cv["fits"][0]
    text = out.read_text()
    assert "# Cross-validated by ride (3 folds" in text
    assert f"docking distance MAE {cv['docking_distance_mae_mm']:.0f} mm" in text
    bad = tmp_path / "bad.yaml"
    assert main(["identify", str(RIDES), "-o", str(bad), "--no-speed-noise", "--folds", "1"]) != 0
    assert "--folds 1" in capsys.readouterr().err and not bad.exists()
