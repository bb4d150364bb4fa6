"""Write driver-neutral messages into a ROS 1 bag with rosbags (no ROS installation needed).

A bag is written to ``NAME.bag.part`` and renamed to ``NAME.bag`` only when it is complete,
so an interrupted run never leaves a half-written bag that looks finished. Messages are packed
by ``ros1wire`` and appended to rosbags' open chunk directly (``_append``): rosbags' own
``Writer.write`` searches its connection list per message, which dominated a sweep's time.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any, Dict, Optional

import numpy as np

from nodes.errors import DockingError
from nodes.sim import ros1wire
from nodes.topics import MSGTYPES, Message

PART_SUFFIX = ".part"
_MSGDATA = 2  # rosbag 1 record opcode of a message
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<II")


class BagWriteError(DockingError, OSError):
    """A trial bag could not be written."""


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC)


class RosbagsEncoder:
    """Driver-neutral messages -> rosbags message objects for ROS 1 (Noetic) types."""

    def __init__(self) -> None:
        self.store = _typestore()
        self.t = self.store.types

    def header(self, msg: Message, frame_id: str = "") -> Any:
        sec, nsec = divmod(msg.stamp_ns, 1_000_000_000)
        stamp = self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        return self.t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame_id)

    def encode(self, msg: Message) -> Any:
        f, t = msg.fields, self.t
        kind = msg.kind
        if kind == "range":
            return t["sensor_msgs/msg/Range"](
                header=self.header(msg, f["frame_id"]),
                radiation_type=f["radiation_type"],
                field_of_view=f["field_of_view"],
                min_range=f["min_range"],
                max_range=f["max_range"],
                range=f["range"],
            )
        if kind == "joint_state":
            return t["sensor_msgs/msg/JointState"](
                header=self.header(msg),
                name=f["name"],
                position=np.array(f["position"], dtype=np.float64),
                velocity=np.array(f["velocity"], dtype=np.float64),
                effort=np.zeros(0, dtype=np.float64),
            )
        if kind == "laser_scan":
            return t["sensor_msgs/msg/LaserScan"](
                header=self.header(msg, f["frame_id"]),
                angle_min=f["angle_min"],
                angle_max=f["angle_max"],
                angle_increment=f["angle_increment"],
                time_increment=0.0,
                scan_time=f["scan_time"],
                range_min=f["range_min"],
                range_max=f["range_max"],
                ranges=np.asarray(f["ranges"], dtype=np.float32),
                intensities=np.zeros(0, dtype=np.float32),
            )
        if kind == "odometry":
            return self._odometry(msg)
        if kind in ("float64", "string"):
            return t[MSGTYPES[kind]](data=f["data"])
        if kind == "float64_array":
            data = np.array(f["data"], dtype=np.float64)
            dim = t["std_msgs/msg/MultiArrayDimension"](
                label=f["label"], size=len(data), stride=len(data)
            )
            layout = t["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
            return t["std_msgs/msg/Float64MultiArray"](layout=layout, data=data)
        if kind == "clock":
            return t["rosgraph_msgs/msg/Clock"](clock=self.header(msg).stamp)
        raise ValueError(f"unknown message kind {kind!r} on {msg.topic}")

    def _odometry(self, msg: Message) -> Any:
        f, t = msg.fields, self.t
        point = t["geometry_msgs/msg/Point"](x=f["x"], y=f["y"], z=0.0)
        quat = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=f["qz"], w=f["qw"])
        pose = t["geometry_msgs/msg/PoseWithCovariance"](
            pose=t["geometry_msgs/msg/Pose"](position=point, orientation=quat),
            covariance=np.zeros(36),
        )
        vec = t["geometry_msgs/msg/Vector3"]
        twist = t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](
                linear=vec(x=f["v"], y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=f["w"])
            ),
            covariance=np.zeros(36),
        )
        return t["nav_msgs/msg/Odometry"](
            header=self.header(msg, f["frame_id"]),
            child_frame_id=f["child_frame_id"],
            pose=pose,
            twist=twist,
        )

    def serialize(self, msg: Message) -> bytes:
        return bytes(self.store.serialize_ros1(self.encode(msg), MSGTYPES[msg.kind]))


class TrialBagWriter:
    """One trial bag, written to ``<path>.part`` and renamed when closed."""

    def __init__(self, path: Path, encoder: Optional[RosbagsEncoder] = None) -> None:
        from rosbags.rosbag1 import Writer

        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + PART_SUFFIX)
        self.encoder = encoder or RosbagsEncoder()
        if self.part.exists():
            self.part.unlink()
        try:
            self.writer = Writer(self.part)
            self.writer.open()
        except Exception as err:
            raise BagWriteError(f"{self.part}: cannot open bag for writing ({err})") from err
        self.connections: Dict[str, Any] = {}
        self.prefix: Dict[str, bytes] = {}
        self.messages = 0

    def write(self, msg: Message) -> None:
        prefix = self.prefix.get(msg.topic)
        if prefix is None:
            prefix = self._connect(msg)
        self._append(self.connections[msg.topic].id, prefix, msg.stamp_ns, ros1wire.serialize(msg))
        self.messages += 1

    def _connect(self, msg: Message) -> bytes:
        conn = self.writer.add_connection(
            msg.topic,
            MSGTYPES[msg.kind],
            typestore=self.encoder.store,
            latching=1 if msg.kind == "string" else None,
        )
        self.connections[msg.topic] = conn
        # The record header rosbags writes for a message: op, conn, time (as Header.write).
        fields = [b"op=" + bytes([_MSGDATA]), b"conn=" + _U32.pack(conn.id)]
        head = b"".join(_U32.pack(len(f)) + f for f in fields) + _U32.pack(13) + b"time="
        prefix = _U32.pack(len(head) + 8) + head
        self.prefix[msg.topic] = prefix
        return prefix

    def _append(self, conn_id: int, prefix: bytes, stamp_ns: int, data: bytes) -> None:
        """What rosbags' ``Writer.write`` does, without its per-message connection search."""
        writer = self.writer
        chunk = writer.chunks[-1]
        chunk.connections[conn_id].append((stamp_ns, chunk.data.tell()))
        chunk.start = min(stamp_ns, chunk.start)
        chunk.end = max(stamp_ns, chunk.end)
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        chunk.data.write(prefix + _TIME.pack(sec, nsec) + _U32.pack(len(data)) + data)
        if chunk.data.tell() > writer.chunk_threshold:
            writer.write_chunk(chunk)

    def close(self) -> Path:
        """Finish the bag and give it its final name."""
        self.writer.close()
        self.part.replace(self.path)
        return self.path

    def abort(self) -> None:
        """Drop an unfinished bag."""
        try:
            self.writer.close()
        finally:
            self.part.unlink(missing_ok=True)
