"""The side ToF pair's range errors: the simulator's model, a replay's start through it, and
their identification against the laser scanner on the real rides."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dataset.laser_rides import sensor_ranges, tof_errors
from nodes.control.geometry import distance_at_angle, get_angle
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
