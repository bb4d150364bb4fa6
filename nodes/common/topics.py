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
# std_msgs/Bool, latched: the docking node asks the motor driver to cut the motors (a tracking
# fault: the wheel loop cannot be trusted to stop them); false again at the next start
MOTOR_STOP = "/docking/motor_stop"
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

# Frame ids and joint names default to the legacy robot's recorded ones
# (shared/data/legacy-robot/README.md); the nodes take them as params.
JOINT_NAMES = ("vc200/left_wheel_joint", "vc200/right_wheel_joint")  # left, right
LASER_FRAME = "vc200/lidar_link"
WORLD_FRAME, BASE_FRAME = "world", "base_link"  # ground truth: parent, child
RANGE_FRAMES = ("front_left", "front_right", "side_front", "side_rear")
# The four channels of a range kind (scan_0..3), as column slices of a (N, 4) reading array
FORWARD_CHANNELS = slice(0, 2)  # forward left, forward right (the L corner's end wall)
SIDE_CHANNELS = slice(2, 4)  # side front, side rear (the side wall)
# Lockstep (simulation only): before each step's readings the ROS simulator publishes on STEP_RANGES
# which range kinds' four readings, and whether a laser scan, go out in that step
# (std_msgs/Int64MultiArray, STEP_RANGES_FIELDS). Each Range topic has its own connection (and
# thread) in a subscriber, so a reading sent before the joint states may still be processed after
# them; the docking node in lockstep waits for the announced ones before its control step, which
# keeps a ROS trial the headless engine's step for step.
STEP_RANGES = "/sim/step_ranges"
STEP_RANGES_FIELDS = ("stamp_ns", "pololu", "tfmini", "laser")
# Lockstep: after each PWM pair it computes, the wheel node names the step it answers
# (sensor_msgs/JointState: header.stamp the stamp of the step's /joint_states it used, effort
# the PWM pair by joint name). The PWM topics are plain Float64s on two connections: a late
# pair could pass for the answer to the next step and leave the loop a step out of phase, a
# stamped answer cannot. The simulator steps on the answer to its step, the docking node
# waits for the answer to its last one (each once it has seen one answer: a controller that
# only sends PWM still drives them, by PWM pairs).
STEP_ANSWER = "/sim/step_answer"
# Lockstep: the docking node's setpoint pair of each control step, stamped with the step's
# /joint_states (sensor_msgs/JointState: velocity the pair [rad/s] by joint name), beside the
# plain Float64 setpoints. Unstamped, a wheel node that once took one extra pair (a stop sent
# between steps, a pair that reached it before the joint states it belongs to) answers every
# step from then on with the setpoints of the step before: a step of latency the headless
# engine does not have. Stamped, it computes each answer from the setpoints of that step.
STEP_SETPOINTS = "/docking/step_setpoints"
# Latched std_msgs/Bool of the docking node: every Range topic it reads has delivered a
# reading (a start before that is refused; the trial runner waits for it).
SENSORS_READY = "/docking/sensors_ready"
# std_msgs/Int64MultiArray the simulator publishes (latched) at each ~reset: RESET_FIELDS.
# reset_id is the ~reset_id param the caller set before the call, stamp_ns the stamp from
# which every message shows the robot after the reset.
RESET_DONE = "/sim/reset_done"
RESET_FIELDS = ("reset_id", "stamp_ns")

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
