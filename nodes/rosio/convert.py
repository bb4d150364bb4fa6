"""Driver-neutral messages <-> rospy messages (the ROS adapter; needs Debian's ROS 1)."""

from __future__ import annotations

import math
from typing import Any, Dict, Optional, Tuple

import rospy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan, Range
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, String

from nodes.topics import Message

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


def stamp(ns: int) -> rospy.Time:
    return rospy.Time(nsecs=int(ns))


def to_rospy(msg: Message) -> Any:
    """The rospy message of a driver-neutral one."""
    f = msg.fields
    if msg.kind == "range":
        out = Range(
            radiation_type=f["radiation_type"],
            field_of_view=f["field_of_view"],
            min_range=f["min_range"],
            max_range=f["max_range"],
            range=f["range"],
        )
        out.header.stamp, out.header.frame_id = stamp(msg.stamp_ns), f["frame_id"]
        return out
    if msg.kind == "joint_state":
        out = JointState(
            name=list(f["name"]), position=list(f["position"]), velocity=list(f["velocity"])
        )
        out.header.stamp = stamp(msg.stamp_ns)
        return out
    if msg.kind == "laser_scan":
        out = LaserScan(
            angle_min=f["angle_min"],
            angle_max=f["angle_max"],
            angle_increment=f["angle_increment"],
            scan_time=f["scan_time"],
            range_min=f["range_min"],
            range_max=f["range_max"],
            ranges=[float(r) for r in f["ranges"]],
        )
        out.header.stamp, out.header.frame_id = stamp(msg.stamp_ns), f["frame_id"]
        return out
    if msg.kind == "odometry":
        out = Odometry(child_frame_id=f["child_frame_id"])
        out.header.stamp, out.header.frame_id = stamp(msg.stamp_ns), f["frame_id"]
        out.pose.pose.position.x, out.pose.pose.position.y = f["x"], f["y"]
        out.pose.pose.orientation.z, out.pose.pose.orientation.w = f["qz"], f["qw"]
        out.twist.twist.linear.x, out.twist.twist.angular.z = f["v"], f["w"]
        return out
    if msg.kind == "float64":
        return Float64(data=f["data"])
    if msg.kind == "string":
        return String(data=f["data"])
    if msg.kind == "float64_array":
        out = Float64MultiArray(data=list(f["data"]))
        n = len(f["data"])
        out.layout.dim = [MultiArrayDimension(label=f["label"], size=n, stride=n)]
        return out
    if msg.kind == "clock":
        return Clock(clock=stamp(msg.stamp_ns))
    raise ValueError(f"unknown message kind {msg.kind!r} on {msg.topic}")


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
