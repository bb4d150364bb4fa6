"""Topic-mapping profiles: where a bag keeps the signals a trial row and steps table need.

``agv`` is this project's bag layout (both drivers, nodes.common.topics). ``legacy-vc200`` maps the
legacy robot's full recordings (``/robot_driver/laser_ruler/scan_0..7`` in metres, joint
names ``vc200/*``); those bags hold no trial metadata, result or ground truth, so the profile
says what the legacy campaign used (straight wall, 500 mm setpoint) and the docking distance
comes from wheel odometry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Tuple

from dataset.errors import DatasetError
from nodes.common import topics


@dataclass(frozen=True)
class TopicProfile:
    name: str
    side_front: str  # Range topic of the front side sensor
    side_rear: str  # Range topic of the rear side sensor
    range_scale_mm: float  # Range.range value -> mm
    joint_states: str
    joint_names: Tuple[str, str]  # left, right
    wheel_radius_mm: float
    metadata: Optional[str] = None
    result: Optional[str] = None
    telemetry: Optional[str] = None
    ground_truth: Optional[str] = None
    setpoints: Tuple[str, str] = ("", "")
    pwm: Tuple[str, str] = ("", "")
    phase: Optional[str] = None
    wall_type: str = "straight"  # used when the bag has no metadata
    # the long-range forward sensors (left, right): their first valid readings at the start
    # are the trial's initial_front_distance (what the robot can measure before it moves)
    forward: Tuple[str, str] = ("", "")
    forward_scale_mm: float = 1.0  # their Range.range value -> mm
    distance_setpoint_mm: float = 500.0  # used when the bag has no metadata

    def required(self) -> Tuple[str, ...]:
        """Topics without which a bag is skipped."""
        if self.metadata is not None:
            need = [self.metadata, self.result, self.telemetry]
            return tuple(t for t in need if t)
        return (self.side_front, self.side_rear, self.joint_states)

    def wanted(self) -> Tuple[str, ...]:
        """Every topic the build reads (and the raw benchmark loop deserialises)."""
        names = [
            self.metadata,
            self.result,
            self.telemetry,
            self.ground_truth,
            self.joint_states,
            *self.setpoints,
            *self.pwm,
            self.phase,
            *self.forward,
        ]
        if self.telemetry is None:
            names += [self.side_front, self.side_rear]
        return tuple(dict.fromkeys(n for n in names if n))


AGV = TopicProfile(
    name="agv",
    side_front=topics.POLOLU_TOPIC.format(2),
    side_rear=topics.POLOLU_TOPIC.format(3),
    range_scale_mm=1.0,
    joint_states=topics.JOINT_STATES,
    joint_names=topics.JOINT_NAMES,
    wheel_radius_mm=47.3,
    metadata=topics.METADATA,
    result=topics.RESULT,
    telemetry=topics.TELEMETRY,
    ground_truth=topics.GROUND_TRUTH,
    setpoints=(topics.LEFT_SETPOINT, topics.RIGHT_SETPOINT),
    pwm=(topics.LEFT_PWM, topics.RIGHT_PWM),
    phase=topics.PHASE,
    forward=(topics.TFMINI_TOPIC.format(0), topics.TFMINI_TOPIC.format(1)),
)

LEGACY_VC200 = TopicProfile(
    name="legacy-vc200",
    side_front="/robot_driver/laser_ruler/scan_4",  # frame SideFirst
    side_rear="/robot_driver/laser_ruler/scan_5",  # frame SideSecond
    range_scale_mm=1000.0,
    joint_states="/joint_states",
    joint_names=("vc200/left_wheel_joint", "vc200/right_wheel_joint"),
    wheel_radius_mm=47.3,
)

PROFILES: Dict[str, TopicProfile] = {p.name: p for p in (AGV, LEGACY_VC200)}


def get_profile(name: str) -> TopicProfile:
    try:
        return PROFILES[name]
    except KeyError:
        known = ", ".join(PROFILES)
        raise DatasetError(f"unknown profile {name!r} (known: {known})") from None
