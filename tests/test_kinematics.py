"""Differential-drive kinematics and the at-rest rule (one definition for every part)."""

import numpy as np
import pytest

from nodes.control.kinematics import (
    REST_SPEED_RAD_S,
    at_rest,
    body_twist,
    wheel_difference,
    wheel_speeds,
)


def test_body_twist_by_hand() -> None:
    speed, yaw = body_twist(np.array([[2.0, 4.0], [3.0, 3.0]]), 50.0, 300.0)
    np.testing.assert_allclose(speed, [150.0, 150.0])
    np.testing.assert_allclose(yaw, [50.0 * 2.0 / 300.0, 0.0])  # right faster: toward the wall


def test_wheel_speeds_invert_body_twist() -> None:
    rng = np.random.default_rng(0)
    wheels = rng.uniform(-20, 20, (100, 2))
    speed, yaw = body_twist(wheels, 47.3, 317.0)
    np.testing.assert_allclose(wheel_speeds(speed, yaw, 47.3, 317.0), wheels, atol=1e-9)
    diff = wheel_difference(yaw, 47.3, 317.0)
    np.testing.assert_allclose(diff, wheels[:, 1] - wheels[:, 0], atol=1e-9)


@pytest.mark.parametrize(
    ("left", "right", "rest"),
    [(0.0, 0.0, True), (0.049, -0.049, True), (0.051, 0.0, False), (0.0, -REST_SPEED_RAD_S, False)],
)
def test_at_rest_needs_both_wheels_still(left: float, right: float, rest: bool) -> None:
    assert bool(at_rest(np.array([[left, right]]))[0]) is rest
    assert bool(at_rest(np.array([left, right]))) is rest
