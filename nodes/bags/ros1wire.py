"""ROS 1 wire format of the driver-neutral messages, packed with ``struct`` (pure, fast).

rosbags' generic serializer builds a message object per sample and walks its fields; for
thousands of trials that dominates a sweep's time. These packers write the same bytes
directly (tests compare them with rosbags' ``serialize_ros1`` for every kind).
"""

from __future__ import annotations

import struct
from typing import Any, Callable, Dict, NamedTuple, Sequence

import numpy as np

from nodes.common.topics import Message

_U32 = struct.Struct("<I")
_HEADER = struct.Struct("<III")
_RANGE = struct.Struct("<Bffff")
_F64 = struct.Struct("<d")
_CLOCK = struct.Struct("<II")
_LASER = struct.Struct("<fffffff")
_ODOM_POSE = struct.Struct("<7d")
_ZEROS_36 = bytes(36 * 8)
_TWIST = struct.Struct("<6d")


def _string(text: str) -> bytes:
    raw = text.encode()
    return _U32.pack(len(raw)) + raw


def _header(stamp_ns: int, frame_id: str, seq: int = 0) -> bytes:
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return _HEADER.pack(seq, sec, nsec) + _string(frame_id)


def _f64_array(values: Sequence[float]) -> bytes:
    data = np.asarray(values, dtype="<f8")
    return _U32.pack(len(data)) + data.tobytes()


def _range(msg: Message, seq: int) -> bytes:
    f = msg.fields
    body = _RANGE.pack(
        f["radiation_type"], f["field_of_view"], f["min_range"], f["max_range"], f["range"]
    )
    return _header(msg.stamp_ns, f["frame_id"], seq) + body


def _joint_state(msg: Message, seq: int) -> bytes:
    f = msg.fields
    names = _U32.pack(len(f["name"])) + b"".join(_string(n) for n in f["name"])
    arrays = _f64_array(f["position"]) + _f64_array(f["velocity"]) + _U32.pack(0)
    return _header(msg.stamp_ns, f["frame_id"], seq) + names + arrays


def _laser_scan(msg: Message, seq: int) -> bytes:
    f = msg.fields
    ranges = np.asarray(f["ranges"], dtype="<f4")
    head = _LASER.pack(
        f["angle_min"],
        f["angle_max"],
        f["angle_increment"],
        0.0,
        f["scan_time"],
        f["range_min"],
        f["range_max"],
    )
    body = head + _U32.pack(len(ranges)) + ranges.tobytes() + _U32.pack(0)
    return _header(msg.stamp_ns, f["frame_id"], seq) + body


def _odometry(msg: Message, seq: int) -> bytes:
    f = msg.fields
    pose = _ODOM_POSE.pack(f["x"], f["y"], 0.0, 0.0, 0.0, f["qz"], f["qw"])
    twist = _TWIST.pack(f["v"], 0.0, 0.0, 0.0, 0.0, f["w"])
    head = _header(msg.stamp_ns, f["frame_id"], seq) + _string(f["child_frame_id"])
    return head + pose + _ZEROS_36 + twist + _ZEROS_36


class OdometryFields(NamedTuple):
    """What a trial's result needs of a serialized nav_msgs/Odometry (SI units)."""

    stamp_ns: int
    x_m: float
    y_m: float
    qz: float
    qw: float
    v_m_s: float
    w_rad_s: float


_POSITION_XY = struct.Struct("<2d")
_QUATERNION_ZW = struct.Struct("<2d")


def read_odometry(buff: bytes) -> OdometryFields:
    """Stamp, planar pose and twist of a serialized nav_msgs/Odometry, read in place (a
    recorder at idle priority keeps up with every step: no message object is built)."""
    _, sec, nsec = _HEADER.unpack_from(buff, 0)
    at = 12 + 4 + _U32.unpack_from(buff, 12)[0]  # past the frame_id
    at += 4 + _U32.unpack_from(buff, at)[0]  # past the child_frame_id
    x, y = _POSITION_XY.unpack_from(buff, at)
    qz, qw = _QUATERNION_ZW.unpack_from(buff, at + 40)
    twist = at + 56 + 36 * 8
    v = _F64.unpack_from(buff, twist)[0]
    w = _F64.unpack_from(buff, twist + 40)[0]
    return OdometryFields(sec * 1_000_000_000 + nsec, x, y, qz, qw, v, w)


def _float64_array(msg: Message, seq: int) -> bytes:
    f = msg.fields
    data = f["data"]
    dim = _string(f["label"]) + _CLOCK.pack(len(data), len(data))
    return _U32.pack(1) + dim + _U32.pack(0) + _f64_array(data)


def _clock(msg: Message, seq: int) -> bytes:
    return _CLOCK.pack(*divmod(msg.stamp_ns, 1_000_000_000))


# Each packer takes the message and the header's seq (ignored by kinds without a header).
_PACKERS: Dict[str, Callable[[Message, int], bytes]] = {
    "range": _range,
    "joint_state": _joint_state,
    "laser_scan": _laser_scan,
    "odometry": _odometry,
    "float64": lambda msg, seq: _F64.pack(msg.fields["data"]),
    "string": lambda msg, seq: _string(msg.fields["data"]),
    "float64_array": _float64_array,
    "clock": _clock,
}


def serialize(msg: Message, seq: int = 0) -> bytes:
    """The ROS 1 serialized bytes of ``msg``; ``seq`` goes into its header (if it has one):
    a publisher's message count, as rospy's own publishers fill it in; 0 in bags."""
    try:
        packer = _PACKERS[msg.kind]
    except KeyError:
        raise ValueError(f"unknown message kind {msg.kind!r} on {msg.topic}") from None
    return packer(msg, seq)


def kinds() -> Any:
    """Every message kind this module packs."""
    return tuple(_PACKERS)
