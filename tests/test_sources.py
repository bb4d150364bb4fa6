"""Sensor sources (laser, fused), imperfect worlds and the laser's simulation."""

import dataclasses
import math

import numpy as np
import pytest

from nodes.control.geometry import SideSensorLayout, distance_at_angle, get_angle
from nodes.control.laser import LaserFitConfig, LaserWalls, scan_beams
from nodes.control.sources import FusionConfig, ReadingSource, forward_readings, side_readings
from nodes.sim.engine import Engine
from nodes.sim.faults import FaultConfig
from nodes.sim.settings import AgvConfig, world_config
from nodes.sim.simulator import Simulator, true_front_mm
from nodes.sim.world import WORLDS, WorldConfig, build_segments, with_world
from nodes.simrun.sweep import RecordOptions, run_sweep, sample_sweep

LAYOUT = SideSensorLayout()
FORWARD = (120.0, 100.0)


def source(kind: str, n: int) -> ReadingSource:
    return ReadingSource(kind, n, 5, LAYOUT, FORWARD, LaserFitConfig(), FusionConfig())


def test_virtual_side_readings_invert_the_seed_geometry() -> None:
    d = np.array([300.0, 512.5, 850.0, 640.0])
    a = np.array([0.0, 0.12, -0.3, 0.45])
    front, rear = side_readings(d, a, LAYOUT).T
    angle = get_angle(rear - front, LAYOUT.spacing_mm)
    assert np.allclose(angle, a, atol=1e-12)
    assert np.allclose(distance_at_angle(front, angle, LAYOUT), d, atol=1e-9)


def test_a_noise_free_scan_gives_the_true_pose_and_front_distance() -> None:
    quiet = AgvConfig().sim.without_noise()
    sim_cfg = dataclasses.replace(quiet, laser=dataclasses.replace(quiet.laser, resolution_mm=0.0))
    rng = np.random.default_rng(2)
    n = 40
    x = rng.uniform(3300, 5800, n)  # the end wall within reach (max_end_range_mm)
    pose = np.stack([x, -rng.uniform(300, 850, n), rng.uniform(-0.3, 0.3, n)], axis=1)
    sim = Simulator(sim_cfg, "L", pose, np.arange(n))
    src = source("laser", n)
    src.push_scan(sim.scan(0), np.arange(n), np.ones(n, dtype=bool))
    value = src.value()
    front, rear = value[:, 2], value[:, 3]
    angle = get_angle(rear - front, LAYOUT.spacing_mm)
    # exact but for the beams at the corner that lie on both walls
    assert np.abs(angle - pose[:, 2]).max() < 1e-3
    assert np.abs(distance_at_angle(front, angle, LAYOUT) + pose[:, 1]).max() < 0.5
    # the controller's front distance: the forward pair's mean along the side wall
    seen = 0.5 * (value[:, 0] + value[:, 1]) * np.cos(angle)
    assert np.abs(seen - true_front_mm(pose, sim_cfg)).max() < 1.0
    assert src.arrived.all() and (src.misses == 0).all()


def test_forward_readings_lean_with_a_skewed_end_wall() -> None:
    left, right = forward_readings(np.array([1000.0]), np.array([0.1]), *FORWARD)[0]
    # the normal turned toward +y: the wall is nearer on the left
    assert left < right
    assert 0.5 * (left + right) == pytest.approx(1000.0 - FORWARD[0])


def _fused_side(tof_d: float, tof_a: float, laser: bool = True) -> np.ndarray:
    """A fused source's side (distance, angle) from a ToF pair at (tof_d, tof_a) and, with
    ``laser``, a laser fit at 500 mm, 0.02 rad."""
    src = source("fused", 1)
    readings = np.full((1, 4), np.nan)
    readings[0, 2:] = side_readings(np.array([tof_d]), np.array([tof_a]), LAYOUT)
    ok = np.isfinite(readings)
    src.push_ranges(readings, ok, np.ones((1, 4), dtype=bool))
    if laser:
        assert src.walls is not None
        src.walls.side[0] = [500.0, 0.02, 0.1, 0.0001]
    front, rear = src._fuse(src.tof.value())[0, 2:]  # type: ignore[union-attr]
    angle = get_angle(rear - front, LAYOUT.spacing_mm)
    return np.array([distance_at_angle(front, angle, LAYOUT), angle])


def test_fused_weighs_agreeing_sources_and_drops_a_disagreeing_tof() -> None:
    fusion = FusionConfig()
    w_d = fusion.tof_distance_sigma_mm**2 / (
        fusion.tof_distance_sigma_mm**2 + fusion.laser_distance_sigma_mm**2
    )
    d, a = _fused_side(504.0, 0.03)  # within the gates: a weighted mean
    assert d == pytest.approx(w_d * 500.0 + (1 - w_d) * 504.0, abs=1e-6)
    assert 0.02 < a < 0.021
    d, a = _fused_side(440.0, 0.02)  # a box in front of the wall: the ToF reads 60 mm short
    assert d == pytest.approx(500.0) and a == pytest.approx(0.02)
    d, a = _fused_side(520.0, 0.1, laser=False)  # no laser fit: the ToF alone
    assert d == pytest.approx(520.0) and a == pytest.approx(0.1)


def test_the_tracked_fit_keeps_the_wall_behind_a_box() -> None:
    config = world_config(AgvConfig(), "box").sim
    # robots beside the box (60 mm deep at x 1.4-2.0 m), at various distances and angles
    pose = np.array([[1700.0, -400.0, 0.0], [1600.0, -650.0, 0.05], [1900.0, -320.0, -0.04]])
    sim = Simulator(config, "straight", pose, np.arange(3))
    ideal = Simulator(AgvConfig().sim, "straight", pose, np.arange(3))
    walls = LaserWalls(LaserFitConfig(), 3)
    walls.update(ideal.scan(0), np.arange(3), np.zeros(3, dtype=bool))  # the wall found first
    walls.update(sim.scan(1), np.arange(3), np.zeros(3, dtype=bool))
    assert np.abs(walls.side[:, 0] + pose[:, 1]).max() < 3.0  # the wall, not the box (60 mm)
    assert np.abs(walls.side[:, 1] - pose[:, 2]).max() < 0.01


def test_a_robot_beside_a_doorway_still_sees_the_wall() -> None:
    config = world_config(AgvConfig(), "gap").sim
    pose = np.array([[1650.0, -300.0, 0.0], [1650.0, -850.0, 0.1]])  # mid-doorway
    sim = Simulator(config, "straight", pose, np.arange(2))
    walls = LaserWalls(LaserFitConfig(), 2)
    walls.update(sim.scan(0), np.arange(2), np.zeros(2, dtype=bool))
    assert np.abs(walls.side[:, 0] + pose[:, 1]).max() < 3.0


def test_the_worlds_are_what_they_say() -> None:
    base = WorldConfig()
    gap = build_segments(with_world(base, "gap"), "straight")
    # the side wall stops at the doorway and resumes 0.9 m on
    assert sorted(gap[:, :, 0].ravel().tolist()) == [-1500.0, 1200.0, 2100.0, 9000.0]
    box = build_segments(with_world(base, "box"), "straight")
    assert len(box) == 4 and box[1:, :, 1].min() == -60.0
    uneven = with_world(base, "uneven")
    wall = build_segments(uneven, "straight")
    levels = wall[np.isclose(wall[:, 0, 1], wall[:, 1, 1]), 0, 1]
    assert np.abs(levels).max() <= uneven.uneven_amplitude_mm / 2
    assert len(np.unique(levels)) > 10
    skew = with_world(base, "corner-85")
    end = build_segments(skew, "L")[-1]
    angle = math.degrees(math.atan2(-(end[1, 1] - end[0, 1]), -(end[1, 0] - end[0, 0])))
    assert angle == pytest.approx(85.0)
    # the front error's truth follows the leaning wall: at y = -1000 it is 87.5 mm nearer
    assert skew.end_wall_x_at(np.array([-1000.0]))[0] == pytest.approx(
        6500.0 - 1000.0 * math.cos(math.radians(85)) / math.sin(math.radians(85))
    )
    clutter = build_segments(with_world(base, "clutter"), "straight")
    assert len(clutter) == 1 + 4 * WORLDS["clutter"]["clutter_count"]
    assert clutter[1:, :, 1].max() < -1700.0  # out of the robots' way
    with pytest.raises(ValueError, match="world: must be one of"):
        with_world(base, "swamp")


def test_a_sector_cast_holds_exactly_the_full_scan_s_beams() -> None:
    sim_cfg = AgvConfig().sim
    pose = np.array([[0.0, -500.0, 0.1], [3000.0, -700.0, -0.2]])
    sim = Simulator(sim_cfg, "L", pose, np.array([5, 9]))
    beams = scan_beams(LaserFitConfig(), sim_cfg.laser.beams, True)
    full = sim.scan(3)
    part = sim.scan(3, beams=beams, rows=np.array([1]))
    assert np.array_equal(full[1, beams], part[0, beams])
    assert np.isnan(np.delete(part[0], beams)).all()
    # the realistic scanner: whole millimetres, 1.68 mm scatter, a few invalid beams
    finite = full[np.isfinite(full)]
    assert np.array_equal(finite, np.round(finite))


@pytest.mark.parametrize("sensor", ["laser", "fused"])
def test_laser_sweeps_are_precise_and_the_same_in_any_batch(sensor: str) -> None:
    config = AgvConfig()
    sets = sample_sweep(config, ["straight", "L"], 60, 4)
    # (three batches, refilled from the queue)
    one, _ = run_sweep(config, sets, sensor=sensor, batch=23)
    two, _ = run_sweep(config, sets, sensor=sensor, batch=60, recording=RecordOptions(jobs=2))
    for a, b in zip(one, two):
        assert a.outcome == b.outcome
        assert np.array_equal(a.docking_distance_mm, b.docking_distance_mm)
        assert a.docked.all(), a.outcome
        assert np.percentile(np.abs(a.distance_error_mm), 95) < 2.0
        assert np.percentile(np.abs(a.angle_error_rad), 95) < 0.008


def test_a_silent_scanner_stops_the_laser_docking_and_fused_carries_on() -> None:
    config = AgvConfig()
    silent = FaultConfig("laser-silent", onset_s=(1.0, 2.0))
    faulty = dataclasses.replace(config.sim, faults=(silent,))
    sets = sample_sweep(config, ["straight"], 40, 1)
    outcomes = {}
    for sensor in ("laser", "fused"):
        engine = Engine(faulty, config.default_controller, config.wheels, sensor)
        res = engine.run(sets[0])
        outcomes[sensor] = res
    laser = outcomes["laser"]
    assert set(laser.outcome) == {"sensor_fault"}
    assert not laser.collided.any()
    assert np.nanmax(laser.travel_after_fault_mm) < 150.0  # the watchdog holds at once
    assert outcomes["fused"].docked.mean() > 0.9
