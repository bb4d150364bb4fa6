"""Topic names, message layouts and trial metadata shared by every driver (pure).

The ROS nodes publish these topics, the trial runner records them, and the headless engine
writes the same layout with rosbags, so learning has one input format. Names default to the
legacy robot's (DESIGN section 4) and are remappable in ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Tuple

POLOLU_TOPIC = "/mega_driver/pololu/scan_{}"
TFMINI_TOPIC = "/mega_driver/tfmini/scan_{}"
JOINT_STATES = "/joint_states"
SCAN = "/scan"
GROUND_TRUTH = "/ground_truth/odom"
LEFT_PWM = "left_velocity/command"
RIGHT_PWM = "right_velocity/command"
LEFT_SETPOINT = "/docking/left_wheel_setpoint"
RIGHT_SETPOINT = "/docking/right_wheel_setpoint"
PHASE = "/docking/phase"
TELEMETRY = "/docking/telemetry"
PREDICTED_DISTANCE = "/docking/predicted_distance"  # low, median, high docking distance [mm]
COLLISION = "/sim/collision"  # std_msgs/Bool, latched: the simulated robot touched a wall
METADATA = "/trial/metadata"
RESULT = "/trial/result"
CLOCK = "/clock"
# Services: the simulator's reset and the docking node's start/cancel (std_srvs/Trigger)
SIM_RESET = "/sim_node/reset"
DOCKING_START = "/docking_node/start"
DOCKING_CANCEL = "/docking_node/cancel"

JOINT_NAMES = ("left_wheel_joint", "right_wheel_joint")
# The ROS simulator's /joint_states header.seq: a bit per range kind whose four readings it
# sent in the same step, before the joint states and with their stamp. Each Range topic has
# its own connection (and thread) in a subscriber, so a reading sent first may still be
# processed after the joint states; the docking node in lockstep waits for the flagged ones
# before its control step, which keeps a ROS trial the headless engine's step for step.
STEP_RANGE_BITS = {"pololu": 1, "tfmini": 2}
# How /docking_node/start's refusal begins while a Range topic has not delivered a reading
# yet; the trial runner retries such a start (subscriptions may still be connecting).
START_NOT_READY = "no reading yet from"
RANGE_FRAMES = ("front_left", "front_right", "side_front", "side_rear")

# Order of the values in a /docking/telemetry Float64MultiArray (its layout label holds them).
TELEMETRY_FIELDS = (
    "front_mm",
    "rear_mm",
    "angle_rad",
    "distance_mm",
    "angle_setpoint_rad",
    "distance_setpoint_mm",
    "distance_error_mm",
    "front_distance_mm",
    "front_setpoint_mm",
    "align_output_rad_s",
    "phase_code",  # nodes.control.docking.Phase value after the step (1-3 while docking)
)

SCHEMA_VERSION = 1


def range_topics(kind: str) -> Tuple[str, ...]:
    """The four Range topics of sensor kind ``pololu`` or ``tfmini``."""
    pattern = POLOLU_TOPIC if kind == "pololu" else TFMINI_TOPIC
    return tuple(pattern.format(i) for i in range(4))


@dataclass(frozen=True)
class Message:
    """One message in driver-neutral form: ``kind`` names the ROS type, ``fields`` its values.

    kinds: range, joint_state, laser_scan, odometry, float64, string, float64_array, clock.
    """

    topic: str
    stamp_ns: int
    kind: str
    fields: Dict[str, Any]


MSGTYPES = {
    "range": "sensor_msgs/msg/Range",
    "joint_state": "sensor_msgs/msg/JointState",
    "laser_scan": "sensor_msgs/msg/LaserScan",
    "odometry": "nav_msgs/msg/Odometry",
    "float64": "std_msgs/msg/Float64",
    "string": "std_msgs/msg/String",
    "float64_array": "std_msgs/msg/Float64MultiArray",
    "clock": "rosgraph_msgs/msg/Clock",
}


def telemetry_label() -> str:
    return ",".join(TELEMETRY_FIELDS)


def all_topics() -> List[str]:
    """Every topic a trial bag holds."""
    return [
        *range_topics("pololu"),
        *range_topics("tfmini"),
        JOINT_STATES,
        SCAN,
        GROUND_TRUTH,
        LEFT_PWM,
        RIGHT_PWM,
        LEFT_SETPOINT,
        RIGHT_SETPOINT,
        PHASE,
        TELEMETRY,
        METADATA,
        RESULT,
        CLOCK,
    ]
