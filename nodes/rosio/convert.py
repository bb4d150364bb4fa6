"""Driver-neutral messages <-> rospy messages (the ROS adapter; needs Debian's ROS 1)."""

from __future__ import annotations

import math
from typing import Any, Dict, Optional, Tuple

import rospy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan, Range
from std_msgs.msg import Float64, Float64MultiArray, String

from nodes.bags import ros1wire
from nodes.common.topics import Message

ROSPY_TYPES: Dict[str, Any] = {
    "range": Range,
    "joint_state": JointState,
    "laser_scan": LaserScan,
    "odometry": Odometry,
    "float64": Float64,
    "string": String,
    "float64_array": Float64MultiArray,
    "clock": Clock,
}


def to_wire(msg: Message) -> Any:
    """A driver-neutral message ready for any rospy Publisher of its type: its ROS 1 bytes
    (nodes.bags.ros1wire, the bytes the headless bags hold) in a rospy.AnyMsg, which rospy
    writes out as they are. Header seq is the message's own (0, as in the headless bags, but
    for the simulator's /joint_states step flags), not rospy's counter."""
    out = rospy.AnyMsg()
    out._buff = ros1wire.serialize(msg)
    return out


def range_mm(msg: Any, scale: float) -> Optional[float]:
    """A Range reading in mm, or None when invalid (NaN, inf, outside [min, max] or at it)."""
    value, low, high = msg.range, msg.min_range, msg.max_range
    if not (math.isfinite(value) and low < value < high):
        return None
    return float(value) / scale


def wheel_speeds(msg: Any) -> Optional[Tuple[float, float]]:
    """(left, right) rad/s from /joint_states: velocity[0] left, [1] right (legacy)."""
    if len(msg.velocity) < 2:
        return None
    left, right = float(msg.velocity[0]), float(msg.velocity[1])
    if not (math.isfinite(left) and math.isfinite(right)):
        return None
    return left, right
