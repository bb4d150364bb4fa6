"""The side-wall fit from a laser scan: exact on ideal scans, robust to clutter and invalid
beams, honest about its uncertainty, and checked on the simulator's noisy scans."""

from __future__ import annotations

import numpy as np
import pytest

from nodes.control.laser import LaserFitConfig, WallTracker, fit_end_wall, fit_side_wall
from nodes.sim.settings import AgvConfig
from nodes.sim.simulator import Simulator

# the scanner at the axle centre, as the simulator's laser (sim.laser.mount_x_mm 0)
CFG = LaserFitConfig(mount_x_mm=0.0, mount_y_mm=0.0, mount_yaw_rad=0.0)


def ideal_scan(distance_mm: np.ndarray, angle_rad: np.ndarray, beams: int = 360) -> np.ndarray:
    """Ranges to an infinite straight wall on the left (robot frame line
    sin(a) x + cos(a) y = D), inf where a beam never meets it."""
    theta = CFG.angle_min_rad + CFG.angle_increment_rad * np.arange(beams)
    a = angle_rad[:, None]
    toward = np.sin(a) * np.cos(theta) + np.cos(a) * np.sin(theta)
    with np.errstate(divide="ignore"):
        r = distance_mm[:, None] / toward
    return np.where(toward > 1e-6, r, np.inf)


def test_an_ideal_wall_is_fitted_exactly() -> None:
    d = np.array([300.0, 500.0, 800.0, 1200.0])
    a = np.array([0.0, 0.2, -0.3, 0.45])
    fit = fit_side_wall(ideal_scan(d, a), CFG)
    np.testing.assert_allclose(fit.distance_mm, d, atol=1e-6)
    np.testing.assert_allclose(fit.angle_rad, a, atol=1e-9)
    assert fit.ok.all() and (fit.residual_mm < 1e-4).all()


def test_clutter_and_invalid_beams_do_not_move_the_line() -> None:
    rng = np.random.default_rng(1)
    d, a = np.full(50, 600.0), rng.uniform(-0.3, 0.3, 50)
    ranges = ideal_scan(d, a) + rng.normal(0.0, 10.0, (50, 360))
    clutter = rng.random((50, 360)) < 0.15  # a box, a person: nearer than the wall
    ranges = np.where(clutter, ranges * rng.uniform(0.3, 0.9, (50, 360)), ranges)
    ranges[rng.random((50, 360)) < 0.1] = 0.0  # invalid beams
    fit = fit_side_wall(ranges, CFG, seed=3)
    assert fit.ok.mean() >= 0.95
    assert np.abs(fit.distance_mm - d)[fit.ok].max() < 8.0
    assert np.abs(fit.angle_rad - a)[fit.ok].max() < 0.02


def test_no_wall_no_fit() -> None:
    ranges = np.full((3, 360), np.inf)
    ranges[1, :] = 0.0
    ranges[2, 80:100] = np.random.default_rng(0).uniform(500, 3000, 20)  # scattered points
    fit = fit_side_wall(ranges, CFG)
    assert not fit.ok.any()


def test_the_uncertainty_tracks_the_noise() -> None:
    rng = np.random.default_rng(2)
    d, a = np.full(400, 700.0), np.full(400, 0.1)
    ranges = ideal_scan(d, a) + rng.normal(0.0, 10.0, (400, 360))
    fit = fit_side_wall(ranges, CFG, seed=5)
    errors = fit.angle_rad - a
    ratio = errors.std() / np.median(fit.angle_sigma_rad)
    assert 0.6 < ratio < 1.6, ratio
    ratio = (fit.distance_mm - d).std() / np.median(fit.distance_sigma_mm)
    assert 0.6 < ratio < 1.6, ratio


@pytest.mark.parametrize("wall", ["straight", "L"])
def test_the_simulator_s_scans_give_the_true_pose(wall: str) -> None:
    config = AgvConfig().sim
    n = 64
    rng = np.random.default_rng(4)
    pose = np.stack(
        [rng.uniform(0, 3000, n), -rng.uniform(300, 900, n), rng.uniform(-0.3, 0.3, n)], axis=1
    )
    sim = Simulator(config, wall, pose, np.arange(n))
    fit = fit_side_wall(sim.scan(0), LaserFitConfig())  # the simulated scanner's mount
    assert fit.ok.all()
    assert np.abs(fit.distance_mm + pose[:, 1]).max() < 3.0
    assert np.abs(fit.angle_rad - pose[:, 2]).max() < 0.006


def test_the_end_wall_of_an_l_corner_along_the_heading() -> None:
    config = AgvConfig().sim
    n = 32
    rng = np.random.default_rng(7)
    x = rng.uniform(3200, 5500, n)  # the end wall well within max_end_range_mm (4 m)
    pose = np.stack([x, -rng.uniform(300, 800, n), rng.uniform(-0.25, 0.25, n)], axis=1)
    sim = Simulator(config, "L", pose, np.arange(n))
    fit = fit_end_wall(sim.scan(0), LaserFitConfig())
    along = (config.world.end_wall_x_mm - x) / np.cos(pose[:, 2])
    assert fit.ok.all()
    assert np.abs(fit.distance_mm - along).max() < 5.0
    far = Simulator(config, "L", pose - [3500.0, 0.0, 0.0], np.arange(n))
    assert not fit_end_wall(far.scan(0), LaserFitConfig()).ok.any()  # out of reach
    assert np.abs(fit.angle_rad + pose[:, 2]).max() < 0.006


def test_the_tracker_gates_jumps_stale_scans_and_bad_fits() -> None:
    tracker = WallTracker(CFG, 3)
    d, a = np.array([500.0, 500.0, 500.0]), np.zeros(3)
    first = fit_side_wall(ideal_scan(d, a), CFG)
    dist, _ = tracker.update(first, np.zeros(3))
    assert np.isfinite(dist).all()
    moved = fit_side_wall(ideal_scan(np.array([505.0, 700.0, 505.0]), a), CFG)
    dist, ang = tracker.update(moved, np.array([0.0, 0.0, 1.0]))  # robot 2's scan is old
    assert dist[0] == pytest.approx(505.0) and np.isnan(dist[1]) and np.isnan(dist[2])
    for _ in range(WallTracker.REACQUIRE - 1):
        dist, _ = tracker.update(moved, np.zeros(3))
    assert dist[1] == pytest.approx(700.0)  # the wall really moved: taken after 5 jumps


def test_rows_get_their_scan_by_order_or_by_nearest_record_time() -> None:
    from dataset.laser_rides import match

    rows = np.array([10.0, 10.1, 10.2])
    np.testing.assert_array_equal(match(rows, np.array([9.9, 10.05, 10.3])), [0, 1, 2])
    scans = np.array([9.95, 10.12, 10.25, 10.5])
    np.testing.assert_array_equal(match(rows, scans), [0, 1, 2])
    np.testing.assert_array_equal(match(rows, np.array([10.0])), [0, 0, 0])
