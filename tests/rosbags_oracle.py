"""The test oracle for ``nodes.bags.ros1wire``: the same driver-neutral messages built as
rosbags message objects and serialised by rosbags' own ROS 1 serialiser."""

from __future__ import annotations

from typing import Any

import numpy as np

from nodes.bags.bagfile import typestore
from nodes.common.topics import MSGTYPES, Message


class RosbagsEncoder:
    """Driver-neutral messages -> rosbags message objects for ROS 1 (Noetic) types."""

    def __init__(self) -> None:
        self.store = typestore()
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
