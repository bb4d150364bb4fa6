"""Driver-neutral messages (``nodes.common.topics.Message``) built from plain values (pure).

Both the headless bag writer (rosbags) and the ROS nodes (rospy) turn these into real
messages, so the two drivers publish and record the same fields in the same units. Sensor
geometry comes in as any object with the named attributes (the simulator's sensor configs),
so this module imports nothing of the simulator.
"""

from __future__ import annotations

import math
from typing import List, Protocol, Sequence

import numpy as np

from nodes.common import topics
from nodes.common.topics import Message
from nodes.control.pid import FloatArray


class RangeLimits(Protocol):
    """What a Range message needs of its sensor: the valid span [mm]."""

    @property
    def min_range_mm(self) -> float: ...

    @property
    def max_range_mm(self) -> float: ...


class ScanGeometry(Protocol):
    """What a LaserScan message needs of its scanner."""

    @property
    def beams(self) -> int: ...

    @property
    def angle_min_rad(self) -> float: ...

    @property
    def rate_hz(self) -> float: ...

    @property
    def min_range_mm(self) -> float: ...

    @property
    def max_range_mm(self) -> float: ...


BASE_STAMP_NS = 1_000_000_000  # sim time starts at 1 s (rospy treats time 0 as "unset")
FIELD_OF_VIEW_RAD = {"pololu": 0.44, "tfmini": 0.04}
INFRARED = 1


def stamp_ns(time_s: float) -> int:
    """Bag/ROS stamp of a simulation time."""
    return BASE_STAMP_NS + int(round(time_s * 1e9))


def stamps_ns(times_s: FloatArray) -> np.ndarray:
    """``stamp_ns`` of each of ``times_s`` (int64; np.rint rounds half to even, as round)."""
    return BASE_STAMP_NS + np.rint(np.asarray(times_s) * 1e9).astype(np.int64)


def range_messages(
    kind: str,
    stamp: int,
    readings_mm: Sequence[float],
    config: RangeLimits,
    unit_scale: float = 1.0,
    frames: Sequence[str] = topics.RANGE_FRAMES,
) -> List[Message]:
    """The four Range messages of one sample; ``unit_scale`` 1 = mm (legacy), 0.001 = m;
    frame ids ``<kind>_<frame>`` of ``frames`` (channels 0..3)."""
    out = []
    for topic, frame, value in zip(topics.range_topics(kind), frames, readings_mm):
        fields = {
            "frame_id": f"{kind}_{frame}",
            "radiation_type": INFRARED,
            "field_of_view": FIELD_OF_VIEW_RAD[kind],
            "min_range": config.min_range_mm * unit_scale,
            "max_range": config.max_range_mm * unit_scale,
            "range": float(value) * unit_scale,
        }
        out.append(Message(topic, stamp, "range", fields))
    return out


def joint_state_message(
    stamp: int,
    position_rad: Sequence[float],
    velocity_rad_s: Sequence[float],
    joint_names: Sequence[str] = topics.JOINT_NAMES,
) -> Message:
    """/joint_states: velocity[0] left, velocity[1] right (legacy order), rad/s, under the
    legacy robot's joint names unless ``joint_names`` (left, right) says otherwise."""
    fields = {
        "frame_id": "",
        "name": list(joint_names),
        "position": [float(p) for p in position_rad],
        "velocity": [float(v) for v in velocity_rad_s],
    }
    return Message(topics.JOINT_STATES, stamp, "joint_state", fields)


def laser_message(
    stamp: int, ranges_mm: FloatArray, config: ScanGeometry, frame_id: str = topics.LASER_FRAME
) -> Message:
    """/scan in metres; ``inf`` where no wall is within range."""
    step = 2 * math.pi / config.beams
    fields = {
        "frame_id": frame_id,
        "angle_min": config.angle_min_rad,
        "angle_max": config.angle_min_rad + step * (config.beams - 1),
        "angle_increment": step,
        "scan_time": 1.0 / config.rate_hz,
        "range_min": config.min_range_mm / 1000.0,
        "range_max": config.max_range_mm / 1000.0,
        "ranges": (np.asarray(ranges_mm) / 1000.0).astype(np.float32),
    }
    return Message(topics.SCAN, stamp, "laser_scan", fields)


def odometry_message(stamp: int, pose: Sequence[float], v_mm_s: float, w_rad_s: float) -> Message:
    """Ground-truth pose in the world frame [m]; the side wall lies on y = 0."""
    x, y, yaw = (float(p) for p in pose)
    fields = {
        "frame_id": topics.WORLD_FRAME,
        "child_frame_id": topics.BASE_FRAME,
        "x": x / 1000.0,
        "y": y / 1000.0,
        "yaw": yaw,
        "qz": math.sin(yaw / 2),
        "qw": math.cos(yaw / 2),
        "v": v_mm_s / 1000.0,
        "w": w_rad_s,
    }
    return Message(topics.GROUND_TRUTH, stamp, "odometry", fields)


def scalar_message(topic: str, stamp: int, value: float) -> Message:
    return Message(topic, stamp, "float64", {"data": float(value)})


def text_message(topic: str, stamp: int, text: str) -> Message:
    return Message(topic, stamp, "string", {"data": text})


def telemetry_message(stamp: int, values: Sequence[float]) -> Message:
    fields = {"label": topics.telemetry_label(), "data": [float(v) for v in values]}
    return Message(topics.TELEMETRY, stamp, "float64_array", fields)


def prediction_message(stamp: int, values: Sequence[float]) -> Message:
    """/docking/predicted_distance: low, median, high docking distance [mm]."""
    fields = {"label": "low_mm,median_mm,high_mm", "data": [float(v) for v in values]}
    return Message(topics.PREDICTED_DISTANCE, stamp, "float64_array", fields)


def clock_message(stamp: int) -> Message:
    return Message(topics.CLOCK, stamp, "clock", {})
