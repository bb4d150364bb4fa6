import numpy as np

from nodes.control.geometry import get_angle, get_distance_from_wall
from nodes.sim.robot import RobotConfig
from nodes.sim.sensors import cast_from_mounts
from nodes.sim.world import WorldConfig, build_segments


def test_seed_formulas_are_exact_for_the_sensor_layout() -> None:
    """Ray-cast the side sensors of the simulated robot over a grid of poses: the seed's
    angle and distance formulas recover the true yaw and axle-centre distance."""
    robot = RobotConfig()
    distance = np.linspace(350.0, 900.0, 36)  # every sensor in front of the wall at |a| <= 0.5
    yaw = np.linspace(-0.5, 0.5, 41)
    d, a = (g.ravel() for g in np.meshgrid(distance, yaw))
    pose = np.stack([np.zeros_like(d), -d, a], axis=1)
    readings = cast_from_mounts(
        pose, robot.range_mounts()[2:4], build_segments(WorldConfig(), "straight")
    )
    front, rear = readings[:, 0], readings[:, 1]
    assert np.abs(get_distance_from_wall(front, rear) - d).max() < 0.01
    assert np.abs(get_angle(rear - front) - a).max() < 1e-9


def test_get_angle_is_atan_of_error_over_spacing() -> None:
    e = np.linspace(-100, 100, 11)
    assert np.allclose(get_angle(e), np.arctan(e / 195.0))
    assert get_angle(0.0) == 0.0
