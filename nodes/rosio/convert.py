"""Driver-neutral messages <-> rospy messages (the ROS adapter; needs Debian's ROS 1)."""

from __future__ import annotations

import math
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np
import rospy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan, Range
from std_msgs.msg import (
    Float64,
    Float64MultiArray,
    MultiArrayDimension,
    MultiArrayLayout,
    String,
)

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


def to_wire(msg: Message, seq: int = 0) -> Any:
    """A driver-neutral message ready for any rospy Publisher of its type: its ROS 1 bytes
    (nodes.bags.ros1wire, the bytes the headless bags hold) in a rospy.AnyMsg, which rospy
    writes out as they are; rospy does not count a raw message, so its header gets ``seq``
    (the publisher's count, nodes.rosio.convert.SeqCounter)."""
    out = rospy.AnyMsg()
    out._buff = ros1wire.serialize(msg, seq)
    return out


def labelled_layout(fields: Sequence[str]) -> Any:
    """A MultiArrayLayout naming each value of a 1-D array (one dimension per field)."""
    dims = [MultiArrayDimension(label=name, size=1, stride=1) for name in fields]
    return MultiArrayLayout(dim=dims, data_offset=0)


def labelled_values(msg: Any, fields: Sequence[str]) -> Optional[Dict[str, int]]:
    """``{field: value}`` of a labelled 1-D array, None when its labels are not ``fields``."""
    labels = tuple(d.label for d in msg.layout.dim)
    if labels != tuple(fields) or len(msg.data) != len(fields):
        return None
    return dict(zip(fields, (int(v) for v in msg.data)))


class SeqCounter:
    """Header seq per topic, counted as rospy counts its own publishers' messages."""

    def __init__(self) -> None:
        self.counts: Dict[str, int] = {}

    def __call__(self, topic: str) -> int:
        seq = self.counts.get(topic, 0)
        self.counts[topic] = seq + 1
        return seq


def range_mm(msg: Any, scale: float) -> Optional[float]:
    """A Range reading in mm, or None when invalid (NaN, inf, outside [min, max] or at it)."""
    value, low, high = msg.range, msg.min_range, msg.max_range
    if not (math.isfinite(value) and low < value < high):
        return None
    return float(value) / scale


def wheel_speeds(msg: Any, joint_names: Sequence[str]) -> Optional[Tuple[float, float]]:
    """(left, right) rad/s from /joint_states, read by ``joint_names`` (left, right); a
    message without names is read in the legacy order (velocity[0] left, [1] right). None
    when the message does not name both wheels or has no finite speeds for them."""
    return joint_pair(msg, joint_names, "velocity")


def joint_pair(msg: Any, joint_names: Sequence[str], field: str) -> Optional[Tuple[float, float]]:
    """(left, right) of a JointState's ``field`` (velocity, effort), as ``wheel_speeds``."""
    names = list(msg.name)
    if names:
        if joint_names[0] not in names or joint_names[1] not in names:
            return None
        at = (names.index(joint_names[0]), names.index(joint_names[1]))
    else:
        at = (0, 1)
    values = getattr(msg, field)
    if len(values) <= max(at):
        return None
    left, right = float(values[at[0]]), float(values[at[1]])
    if not (math.isfinite(left) and math.isfinite(right)):
        return None
    return left, right


def scan_mm(msg: Any, resolution_mm: float) -> Any:
    """A LaserScan's ranges in mm (float64, (1, beams)): its float32 metres rounded back to
    the scanner's ``resolution_mm`` (0: as they are); NaN and inf stay (invalid beams)."""
    ranges = np.asarray(msg.ranges, dtype=np.float64)[None, :] * 1000.0
    if resolution_mm > 0:
        with np.errstate(invalid="ignore"):
            ranges = np.where(
                np.isfinite(ranges), np.round(ranges / resolution_mm) * resolution_mm, ranges
            )
    return ranges


def scan_geometry_problem(msg: Any, angle_min_rad: float, increment_rad: float) -> Optional[str]:
    """Why a LaserScan's beams are not where the fit's config puts them, or None."""
    if abs(msg.angle_min - angle_min_rad) > 1e-4 or abs(msg.angle_increment - increment_rad) > 1e-6:
        return (
            f"angle_min {msg.angle_min:.5f} / angle_increment {msg.angle_increment:.6f} rad, but "
            f"controllers.<preset>.laser says {angle_min_rad:.5f} / {increment_rad:.6f}"
        )
    return None
