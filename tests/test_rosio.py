"""Node parameter parsing (pure) and message conversion (rospy message classes, no master)."""

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from nodes.common.errors import ConfigError
from nodes.rosio.params import cpu_set, docking_settings, wheel_settings
from nodes.rosio.sim_params import campaign_settings, sim_settings, trial_pose

ROOT = Path(__file__).resolve().parents[1]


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


def test_loop_params_publishing_and_sensor_order() -> None:
    """~queue_size 0 (default) is synchronous publishing (rospy's queue_size None), N a queue;
    ~controller_sensor picks the range kinds sent before /joint_states; ~idle_priority."""
    assert sim_settings(getter({})).queue_size is None
    assert docking_settings(getter({"queue_size": 5})).queue_size == 5
    assert sim_settings(getter({})).controller_sensor == "both"
    assert sim_settings(getter({"controller_sensor": "tfmini"})).controller_sensor == "tfmini"
    assert campaign_settings(getter({"out_dir": "/tmp/x"})).idle_priority is True
    assert not docking_settings(getter({})).lockstep  # a robot's joint-state seq is its own
    assert wheel_settings(getter({"lockstep": True})).lockstep
    for settings, values, culprit in (
        (sim_settings, {"queue_size": -1}, "~queue_size"),
        (docking_settings, {"queue_size": 2.5}, "~queue_size"),
        (sim_settings, {"controller_sensor": "sonar"}, "~controller_sensor"),
        (campaign_settings, {"out_dir": "/tmp/x", "idle_priority": "no"}, "~idle_priority"),
        (wheel_settings, {"lockstep_timeout_s": 0}, "~lockstep_timeout_s"),
    ):
        with pytest.raises(ConfigError, match=culprit):
            settings(getter(values))


def _main_and_later_thread(setup: str, probe: str, expected: str) -> subprocess.CompletedProcess:
    """In a child process: run ``setup``, then print whether ``probe`` equals ``expected``
    in the main thread and in a thread started after it."""
    code = (
        f"import os, threading\n{setup}"
        "seen = []\n"
        f"t = threading.Thread(target=lambda: seen.append({probe}))\n"
        "t.start(); t.join()\n"
        f"print({probe} == {expected}, seen == [{expected}])\n"
    )
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60
    )


@pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="Linux scheduling classes")
def test_idle_priority_covers_the_threads_started_later() -> None:
    """In a child process: after idle_priority() the main thread and a thread it starts later
    are both SCHED_IDLE (the trial runner's subscriber threads start after it)."""
    setup = "from nodes.node_entry import idle_priority\nassert idle_priority()\n"
    done = _main_and_later_thread(setup, "os.sched_getscheduler(0)", "os.SCHED_IDLE")
    assert done.stdout.split() == ["True", "True"], done.stderr


def test_cpus_param_forms_and_errors() -> None:
    assert cpu_set(getter({})) is None and cpu_set(getter({"cpus": ""})) is None
    assert cpu_set(getter({"cpus": "any"})) is None
    assert cpu_set(getter({"cpus": 1})) == {1}  # roslaunch types "1" as an integer
    assert cpu_set(getter({"cpus": "0, 2-4"})) == {0, 2, 3, 4}
    assert cpu_set(getter({"cpus": [3, 1]})) == {1, 3}
    for bad in ("one", "3-1", "1-", True, 2.0, "-1"):
        with pytest.raises(ConfigError, match="~cpus"):
            cpu_set(getter({"cpus": bad}))


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="Linux CPU affinity")
def test_pin_to_cpus_covers_later_threads_and_ignores_missing_cpus() -> None:
    """In a child process: the main thread and a thread it starts later run on the pinned
    CPU; CPUs this process may not use are dropped, and with none left nothing changes."""
    setup = (
        "from nodes.node_entry import pin_to_cpus\n"
        "first = min(os.sched_getaffinity(0))\n"
        "before = os.sched_getaffinity(0)\n"
        "assert pin_to_cpus({10**6}) is None and os.sched_getaffinity(0) == before\n"
        "assert pin_to_cpus({first, 10**6}) == {first}\n"
    )
    done = _main_and_later_thread(setup, "os.sched_getaffinity(0)", "{first}")
    assert done.stdout.split() == ["True", "True"], done.stderr


def test_trial_pose_takes_a_64_bit_seed_as_a_string() -> None:
    pose = trial_pose(getter({"noise_seed": str(2**63 + 5), "wall": "L"}))
    assert pose.noise_seed == 2**63 + 5 and pose.wall == "L"
    with pytest.raises(ConfigError, match="~noise_seed"):
        trial_pose(getter({"noise_seed": -1}))


def test_campaign_needs_an_output_folder() -> None:
    with pytest.raises(ConfigError, match="~out_dir"):
        campaign_settings(getter({}))


def test_a_campaign_trial_lasts_as_long_as_its_profile_s_horizon() -> None:
    """~trial_timeout_s defaults to 120 s, or to a longer sim.max_time_s in ~config (a profile
    that trims at rest: 270 s); set, it wins."""
    from pathlib import Path

    profile = str(Path(__file__).resolve().parent.parent / "config/robots/vc200.yaml")
    assert campaign_settings(getter({"out_dir": "/tmp/x"})).trial_timeout_s == 120.0
    long = campaign_settings(getter({"out_dir": "/tmp/x", "config": profile}))
    assert long.trial_timeout_s == long.config.sim.max_time_s == 270.0
    set_ = campaign_settings(
        getter({"out_dir": "/tmp/x", "config": profile, "trial_timeout_s": 60})
    )
    assert set_.trial_timeout_s == 60.0


def test_range_conversion_units_and_validity() -> None:
    rospy_msgs = pytest.importorskip("sensor_msgs.msg")
    from nodes.rosio.convert import joint_pair, range_mm, wheel_speeds

    msg = rospy_msgs.Range(min_range=0.01, max_range=2.0, range=0.456)
    assert range_mm(msg, 0.001) == pytest.approx(456.0)
    for bad in (math.nan, math.inf, 0.0, 2.0, 3.0):
        msg.range = bad
        assert range_mm(msg, 0.001) is None
    names = ("vc200/left_wheel_joint", "vc200/right_wheel_joint")
    joints = rospy_msgs.JointState(velocity=[1.5, 2.5])  # no names: legacy order
    assert wheel_speeds(joints, names) == (1.5, 2.5)
    assert wheel_speeds(rospy_msgs.JointState(velocity=[1.0]), names) is None
    # by name, whatever the order; other joints are not wheels
    named = rospy_msgs.JointState(name=["arm", names[1], names[0]], velocity=[9.0, 2.5, 1.5])
    assert wheel_speeds(named, names) == (1.5, 2.5)
    other = rospy_msgs.JointState(name=["left_wheel_joint", "right_wheel_joint"], velocity=[1, 2])
    assert wheel_speeds(other, names) is None
    assert wheel_speeds(other, ("left_wheel_joint", "right_wheel_joint")) == (1.0, 2.0)
    assert wheel_speeds(rospy_msgs.JointState(velocity=[math.nan, 1.0]), names) is None
    # a lockstep answer: the PWM pair as effort, by name
    answer = rospy_msgs.JointState(name=[names[1], names[0]], effort=[-300.0, 450.0])
    assert joint_pair(answer, names, "effort") == (450.0, -300.0)
    assert joint_pair(answer, names, "velocity") is None


def test_joint_names_and_frames_are_params_with_the_legacy_robot_s_defaults() -> None:
    assert docking_settings(getter({})).joint_names == (
        "vc200/left_wheel_joint",
        "vc200/right_wheel_joint",
    )
    assert wheel_settings(getter({"joint_names": ["l", "r"]})).joint_names == ("l", "r")
    sim = sim_settings(getter({}))
    assert sim.laser_frame == "vc200/lidar_link" and sim.joint_names[0] == "vc200/left_wheel_joint"
    for bad in (["only_one"], "l,r", ["l", ""], [1, 2]):
        with pytest.raises(ConfigError, match="~joint_names"):
            docking_settings(getter({"joint_names": bad}))
    with pytest.raises(ConfigError, match="~laser_frame"):
        sim_settings(getter({"laser_frame": ""}))
    assert sim.range_frames == ("front_left", "front_right", "side_front", "side_rear")
    with pytest.raises(ConfigError, match="~range_frames: must be a list of 4"):
        sim_settings(getter({"range_frames": ["a", "b"]}))


def test_labelled_arrays_name_their_values() -> None:
    pytest.importorskip("std_msgs.msg")
    from std_msgs.msg import Int64MultiArray

    from nodes.common import topics
    from nodes.rosio.convert import labelled_layout, labelled_values

    layout = labelled_layout(topics.STEP_RANGES_FIELDS)
    msg = Int64MultiArray(layout=layout, data=[2_000_000_000, 1, 0, 1])
    assert labelled_values(msg, topics.STEP_RANGES_FIELDS) == {
        "stamp_ns": 2_000_000_000,
        "pololu": 1,
        "tfmini": 0,
        "laser": 1,
    }
    assert labelled_values(msg, topics.RESET_FIELDS) is None  # another layout
    assert labelled_values(Int64MultiArray(data=[1, 2]), topics.RESET_FIELDS) is None


def test_wire_messages_read_back_in_rospy() -> None:
    """What the nodes publish (to_wire: ros1wire's bytes in an AnyMsg) deserialises in rospy's
    own message classes to the values it was built from."""
    pytest.importorskip("sensor_msgs.msg")
    import numpy as np

    from nodes.bags import messages as m
    from nodes.rosio.convert import ROSPY_TYPES, to_wire
    from nodes.sim.settings import AgvConfig

    sim = AgvConfig().sim
    stamp = 12_345_678_901
    ranges = m.range_messages("pololu", stamp, np.array([412.0, 0.0, 655.0, 2000.0]), sim.pololu, 1)
    built = [
        *ranges,
        m.joint_state_message(stamp, np.array([0.5, -0.25]), np.array([2.5, 2.75])),
        m.laser_message(stamp, np.full(sim.laser.beams, 1500.0), sim.laser),
        m.odometry_message(stamp, [100.0, -500.0, 0.1], 120.0, 0.05),
        m.telemetry_message(stamp, [1.0, 2.5, float("nan")]),
        m.clock_message(stamp),
    ]
    for seq, msg in enumerate(built):
        back = ROSPY_TYPES[msg.kind]().deserialize(to_wire(msg, seq)._buff)
        if msg.kind == "clock":
            assert back.clock.to_nsec() == stamp
        elif msg.kind == "float64_array":
            np.testing.assert_array_equal(back.data, msg.fields["data"])
            assert back.layout.dim[0].label == msg.fields["label"]
        else:  # the header counts the publisher's messages
            assert back.header.stamp.to_nsec() == stamp and back.header.seq == seq
    assert [ROSPY_TYPES["range"]().deserialize(to_wire(r)._buff).range for r in ranges] == [
        pytest.approx(r.fields["range"]) for r in ranges
    ]
    joints = ROSPY_TYPES["joint_state"]().deserialize(to_wire(built[4])._buff)
    assert list(joints.velocity) == [2.5, 2.75] and list(joints.position) == [0.5, -0.25]
    odom = ROSPY_TYPES["odometry"]().deserialize(to_wire(built[6])._buff)
    assert odom.pose.pose.position.y == pytest.approx(built[6].fields["y"])
    assert odom.twist.twist.angular.z == 0.05
    scan = ROSPY_TYPES["laser_scan"]().deserialize(to_wire(built[5])._buff)
    assert len(scan.ranges) == sim.laser.beams and scan.ranges[0] == pytest.approx(1.5)
    # the legacy robot's scan geometry and frame (rides_500_2 bags)
    assert scan.header.frame_id == "vc200/lidar_link"
    assert scan.angle_min == pytest.approx(-3.1241391, abs=1e-6)
    assert scan.angle_max == pytest.approx(math.pi, abs=1e-6)
    assert list(joints.name) == ["vc200/left_wheel_joint", "vc200/right_wheel_joint"]
