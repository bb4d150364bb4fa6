"""The side ToF pair's range errors: the simulator's model, a replay's start through it, and
their identification against the laser scanner on the real rides."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dataset.laser_rides import tof_errors
from nodes.control.geometry import distance_at_angle, get_angle, sensor_ranges
from nodes.control.sources import RangeCorrection
from nodes.sim.settings import AgvConfig
from pipeline.rides import Ride, ride_trials, true_start

RIDES = Path(__file__).resolve().parents[2] / "shared" / "data" / "legacy-robot" / "rides_500_2"


def _ride(distance_mm: float, angle_rad: float) -> Ride:
    return Ride("c/r", distance_mm, angle_rad, 2.5, 500.0, 1000.0, 5.0, 500.0, 0.0)


def _with_tof(gain: tuple, offset: tuple) -> AgvConfig:
    config = AgvConfig()
    pololu = replace(config.sim.pololu, gain=gain, offset_mm=offset)
    return replace(config, sim=replace(config.sim, pololu=pololu))


def test_sensor_ranges_are_what_the_scripts_distance_and_angle_come_from() -> None:
    layout = AgvConfig().sim.robot.side_sensors
    distance, angle = np.array([250.0, 500.0, 880.0]), np.array([0.05, -0.3, 0.2])
    front, rear = sensor_ranges(distance, angle, layout)
    back = get_angle(rear - front, layout.spacing_mm)
    assert np.allclose(back, angle)
    assert np.allclose(distance_at_angle(front, back, layout), distance)


@pytest.mark.parametrize("distance_mm, angle_rad", [(900.0, 0.06), (300.0, -0.02), (520.0, -0.4)])
def test_a_replay_starts_where_the_misreading_pair_reads_the_logged_start(
    distance_mm: float, angle_rad: float
) -> None:
    """The logged start is what the script computed from its readings; on a pair that reads
    gain x seen + offset, the replay's true pose must make them read exactly that."""
    gain, offset = (1.0, 1.0, 0.94, 0.97), (0.0, 0.0, 25.0, 15.0)
    config = _with_tof(gain, offset)
    d, a = true_start(_ride(distance_mm, angle_rad), config)
    front, rear = sensor_ranges(np.array(d), np.array(a), config.sim.robot.side_sensors)
    read_front, read_rear = gain[2] * front + offset[2], gain[3] * rear + offset[3]
    layout = config.legacy_controller.layout
    logged_angle = get_angle(read_rear - read_front, layout.spacing_mm)
    assert float(logged_angle) == pytest.approx(angle_rad, abs=1e-9)
    assert float(distance_at_angle(read_front, logged_angle, layout)) == pytest.approx(
        distance_mm, abs=1e-6
    )
    assert abs(a - angle_rad) > 1e-3  # the pair's errors moved it


def test_exact_sensors_replay_the_logged_start_as_it_is() -> None:
    ride = _ride(812.3, 0.0571)
    assert true_start(ride, AgvConfig()) == (812.3, 0.0571)
    trials = ride_trials([ride], 2, 0, AgvConfig())
    assert trials.distance_mm.tolist() == [812.3, 812.3]
    moved = ride_trials([ride], 2, 0, _with_tof((1.0, 1.0, 0.94, 0.97), (0.0, 0.0, 25.0, 15.0)))
    assert not math.isclose(moved.angle_rad[0], 0.0571)


@pytest.mark.skipif(not RIDES.is_dir(), reason="no shared legacy rides")
def test_the_real_pair_reads_a_compressed_range_its_front_more_than_its_rear() -> None:
    """On the 12 rides with scans: the front sensor reads 0.94 x, the rear 0.97 x the
    scanner's range (jackknife over rides +- 0.009 / 0.007, their difference 0.030 +-
    0.004), so the pair's angle errs by ~0.03 x range / spacing away from its crossing."""
    csvs = sorted(RIDES.glob("ride_*.csv"))
    found = tof_errors(csvs)
    front, rear = found["gain"]
    assert 0.90 < front < 0.97 and 0.94 < rear < 1.0
    assert rear - front > 0.02
    assert max(found["residual_mm"]) < 10.0
    assert found["rows"] > 2000
    with pytest.raises(ValueError, match="usable rows"):
        tof_errors([])


def test_the_controller_s_correction_takes_the_pair_s_errors_out_of_its_readings() -> None:
    from nodes.control.sources import RangeCorrection
    from nodes.sim.noise import CounterNoise
    from nodes.sim.sensors import RangeSensorConfig, range_readings

    gain, offset = (1.0, 0.98, 0.94, 0.97), (0.0, 3.0, 25.0, 15.0)
    exact = dict(noise_sigma_mm=0.0, dropout_probability=0.0, spike_probability=0.0)
    sensor = RangeSensorConfig(gain=gain, offset_mm=offset, resolution_mm=1e-9, **exact)
    true = np.array([[900.0, 880.0, 712.5, 698.0], [300.0, 310.0, 101.0, 95.5]])
    read = range_readings(true, sensor, CounterNoise(np.arange(2)), 10, 0)
    correction = RangeCorrection(gain=gain, offset_mm=offset)
    assert np.allclose(correction.apply(read), true, atol=1e-6)
    assert correction.apply_one(2, float(read[0, 2])) == pytest.approx(712.5, abs=1e-6)
    assert correction.apply_one(3, None) is None
    assert np.isnan(correction.apply(np.full((1, 4), np.nan))).all()
    with pytest.raises(ValueError, match="gain"):
        RangeCorrection(gain=(1.0, 1.0, -0.9, 1.0))


def test_a_misreading_pair_docks_once_the_controller_corrects_it() -> None:
    """A pair whose front reads 6 % less of the range than its rear turns the angle it reads
    with the distance (0.06 x (range - 350 mm) / 195 mm): our controller on it, reading it as
    it is, times out on a quarter of the straight dockings (15 of 60); corrected (what agv-sim
    tune and calibrate write for such a profile), it docks every one of them."""
    from nodes.simrun.sweep import run_sweep, sample_sweep

    config = _with_tof((1.0, 1.0, 0.97, 1.03), (0.0, 0.0, 10.5, -10.5))
    corrected = replace(
        config.default_controller,
        range_correction=RangeCorrection(
            gain=(1.0, 1.0, 0.97, 1.03), offset_mm=(0.0, 0.0, 10.5, -10.5)
        ),
    )
    trials = sample_sweep(config, ["straight"], 60, 0)
    (as_read,), _ = run_sweep(config, trials, noise=True)
    (fixed,), _ = run_sweep(replace(config, default_controller=corrected), trials, noise=True)
    assert fixed.outcome.count("docked") == 60
    assert as_read.outcome.count("docked") <= 50 and "timeout" in as_read.outcome


def test_tune_makes_the_controller_correct_a_profile_s_misreading_pair(tmp_path: Path) -> None:
    from nodes.sim.settings import load_config
    from nodes.simrun.cli import main

    profile = tmp_path / "robot.yaml"
    profile.write_text(
        "sim:\n  robot:\n    right_motor: {gain_rad_s_per_pwm: 0.06}\n"
        "  pololu: {gain: [1.0, 1.0, 0.94, 0.97], offset_mm: [0.0, 0.0, 25.0, 15.0]}\n"
    )
    out = tmp_path / "tuned.yaml"
    assert main(["tune", str(profile), "-o", str(out)]) == 0
    correction = load_config(str(out)).default_controller.range_correction
    assert tuple(correction.gain) == (1.0, 1.0, 0.94, 0.97)
    assert tuple(correction.offset_mm) == (0.0, 0.0, 25.0, 15.0)
    assert load_config(str(out)).legacy_controller.range_correction.gain == (1.0,) * 4
