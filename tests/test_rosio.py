"""Node parameter parsing (pure) and message conversion (rospy message classes, no master)."""

import math

import pytest

from nodes.errors import ConfigError
from nodes.rosio.params import campaign_settings, docking_settings, sim_settings, trial_pose


def getter(values: dict):
    return lambda name, default: values.get(name, default)


def test_defaults_are_the_legacy_robot_s() -> None:
    s = docking_settings(getter({}))
    assert (s.sensor, s.range_scale, s.controller, s.trigger) == (
        "pololu",
        1.0,
        "default",
        "joint_states",
    )
    assert sim_settings(getter({"range_units": "m"})).range_scale == 0.001


@pytest.mark.parametrize(
    ("values", "culprit"),
    [
        ({"wall": "U"}, "~wall"),
        ({"distance_setpoint_mm": "far"}, "~distance_setpoint_mm"),
        ({"base_speed_rad_s": math.nan}, "~base_speed_rad_s"),
        ({"autostart": "yes"}, "~autostart"),
        ({"range_units": "inch"}, "~range_units"),
        ({"config": "/nonexistent/agv.yaml"}, "~config"),
    ],
)
def test_bad_docking_params_name_themselves(values: dict, culprit: str) -> None:
    with pytest.raises(ConfigError, match=culprit):
        docking_settings(getter(values))


def test_trial_pose_takes_a_64_bit_seed_as_a_string() -> None:
    pose = trial_pose(getter({"noise_seed": str(2**63 + 5), "wall": "L"}))
    assert pose.noise_seed == 2**63 + 5 and pose.wall == "L"
    with pytest.raises(ConfigError, match="~noise_seed"):
        trial_pose(getter({"noise_seed": -1}))


def test_campaign_needs_an_output_folder() -> None:
    with pytest.raises(ConfigError, match="~out_dir"):
        campaign_settings(getter({}))


def test_range_conversion_units_and_validity() -> None:
    rospy_msgs = pytest.importorskip("sensor_msgs.msg")
    from nodes.rosio.convert import range_mm, wheel_speeds

    msg = rospy_msgs.Range(min_range=0.01, max_range=2.0, range=0.456)
    assert range_mm(msg, 0.001) == pytest.approx(456.0)
    for bad in (math.nan, math.inf, 0.0, 2.0, 3.0):
        msg.range = bad
        assert range_mm(msg, 0.001) is None
    joints = rospy_msgs.JointState(velocity=[1.5, 2.5])
    assert wheel_speeds(joints) == (1.5, 2.5)
    assert wheel_speeds(rospy_msgs.JointState(velocity=[1.0])) is None
