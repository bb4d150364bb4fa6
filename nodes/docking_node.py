#!/usr/bin/env python3
"""docking_node: the docking controller (PID cascade and phases) as a ROS 1 node.

Subscribes
  /mega_driver/<~sensor>/scan_{0..3}  sensor_msgs/Range  (mm, or m with ~range_units m);
      0/1 forward left/right (L corner), 2/3 side front/rear
  /mega_driver/tfmini/scan_{0,1}  sensor_msgs/Range  the long-range forward sensors: with
      ~model_path, their reading at the start is the prediction's initial_front_distance
  /joint_states  sensor_msgs/JointState  the wheels' speeds [rad/s], by ~joint_names (a
      message without names: velocity[0] left, [1] right)
  /sim/step_ranges  std_msgs/Int64MultiArray  with ~lockstep only (the simulator's step
      announcements, nodes.common.topics.STEP_RANGES_FIELDS)
  left_velocity/command, right_velocity/command  std_msgs/Float64  the wheel node's PWM: the
      fault monitor (nodes.control.monitor) watches that it keeps coming and answering
  /sim/step_answer  sensor_msgs/JointState  with ~lockstep only: the wheel node's stamped
      answer to each step (nodes.common.topics.STEP_ANSWER), its PWM pair as effort
Publishes
  /docking/left_wheel_setpoint, /docking/right_wheel_setpoint  std_msgs/Float64 [rad/s]
  /docking/step_setpoints  sensor_msgs/JointState  with ~lockstep only: each control step's
      pair again, stamped with its /joint_states (nodes.common.topics.STEP_SETPOINTS)
  /docking/phase      std_msgs/String  latched: idle, approach, align, final, docked, timeout,
                      wall_lost, collision, cancelled, unaligned, fault, sensor_fault,
                      tracking_fault (the reason goes to the log), backoff (a retry); and
                      undocking, undocked (or how an undocking failed)
  /docking/motor_stop std_msgs/Bool  latched: true on a tracking fault or fault, and while a
                      docking is held on the wheel node's late PWM (the motor
                      driver should cut the motors), false at each start
  /docking/telemetry  std_msgs/Float64MultiArray  nodes.common.topics.TELEMETRY_FIELDS, every step
  /docking/predicted_distance  std_msgs/Float64MultiArray  latched, with ~model_path only
  /docking/sensors_ready  std_msgs/Bool  latched: every Range topic has delivered a reading
      (a start before that waits, then is refused)
Services
  ~start   std_srvs/Trigger  begin a docking with the params as they are now, at the next
           control step once each Range topic has delivered a reading (refused after 2 s);
           refused while a docking runs (call ~cancel first) or another start is pending
           a goal the preset's safety limits refuse (controllers.<preset>.safety: a
           distance setpoint below 180 mm, a base speed outside (0, 20] rad/s) is refused
  ~cancel  std_srvs/Trigger  stop (phase cancelled, setpoints 0)
Actions
  ~dock    agv_docking/DockAction (action/Dock.action): goal, feedback, result with an error
           code; cancel or a new goal preempts (nodes.rosio.dock_server)
  ~undock  agv_docking/UndockAction (action/Undock.action): back away from the wall to a
           staging distance (nodes.control.undock); refused unless docked
  /diagnostics  diagnostic_msgs/DiagnosticArray: Range topics, wheel loop, controller
           (nodes.rosio.diagnostics)
Params (read at start; units in the names)
  ~config (str, "")  ~controller (default|legacy)  ~wall (straight|L)
  ~sensor (pololu|tfmini|laser|fused): where the readings come from (README "Sensor
      sources"); laser and fused read /scan (sensor_msgs/LaserScan, metres; beams, mount and
      fit thresholds: controllers.<preset>.laser); fixed while the node runs
  ~distance_setpoint_mm (500)  ~front_setpoint_mm (250, L)  ~base_speed_rad_s (2.5)
  ~range_units (mm|m)  ~autostart (false: start when the first readings arrive, as legacy;
      a start, ~start or autostart, also waits until a node subscribes to both setpoints)
  ~trigger (joint_states|timer, joint_states): run a control step on each /joint_states
      message (dt from their arrival) or on a ~control_rate_hz timer
  ~control_rate_hz (50)  ~stale_timeout_s (0.3): a Range topic silent that long is invalid
  ~fault_timeout_s (1.0): no joint states that long -> phase fault, wheels stopped
  ~max_retries (int, 0): approaches after a failed one (nodes.control.docking.RetryConfig;
      a Dock goal's max_retries, when not 0, replaces it)
  ~model_path (str, ""): TorchScript docking-distance model (agv-model train's model.ts);
      when set, each start predicts the docking distance and publishes it on
      /docking/predicted_distance (Float64MultiArray low_mm, median_mm, high_mm); a start is
      refused when the upper bound exceeds ~max_docking_distance_mm (float, 20000)
  ~lockstep (bool, false; docking.launch: true) in simulation, before a control step wait
      (at most ~lockstep_timeout_s wall seconds, 0.1) for the simulator's announcement of
      this step (/sim/step_ranges) and for the Range readings it announces; false on a robot
  ~joint_names ([str, str], [vc200/left_wheel_joint, vc200/right_wheel_joint]): left, right
  ~queue_size (int, 0): 0 publishes synchronously (lowest latency); N > 0 uses rospy's
      queued publishing with N-message queues (a slow subscriber can then not hold it up)
  ~cpus (str, ""): CPUs this node runs on ("1", "0,2", "1-3"); "" or "any" leaves it to
      the OS (docking.launch: 1)
Invalid readings (NaN, inf, outside (min_range, max_range)) never reach the PIDs.
"""

import math
import sys
import threading
from typing import List, Optional

if __name__ == "__main__":
    from node_entry import fix_path  # type: ignore[import-not-found]

    fix_path(__file__)


import numpy as np
import rospy
from sensor_msgs.msg import JointState, LaserScan, Range
from std_msgs.msg import Bool, Float64, Float64MultiArray, Header, Int64MultiArray, String
from std_srvs.srv import Trigger, TriggerResponse

from nodes.bags import messages as m
from nodes.common import topics
from nodes.common.topics import FORWARD_CHANNELS as FORWARD
from nodes.common.topics import SIDE_CHANNELS as SIDE
from nodes.control.docking import DockingController, DockingTargets, Phase, undocking_for
from nodes.control.geometry import side_pose
from nodes.control.kinematics import body_twist
from nodes.control.monitor import MonitorInputs
from nodes.control.sources import range_kind
from nodes.control.undock import Undocking, UndockPhase
from nodes.node_entry import (
    every,
    latest_time,
    private_getter,
    publisher,
    run,
    send_last,
    step_dt,
)
from nodes.prediction import DockingPrediction, PredictionUnavailable
from nodes.rosio.convert import (
    joint_pair,
    labelled_values,
    range_mm,
    scan_geometry_problem,
    scan_mm,
    to_wire,
    wheel_speeds,
)
from nodes.rosio.diagnostics import Counters, DockingDiagnostics
from nodes.rosio.dock_goal import LIMIT_PARAM, DockCode, GoalRefused, UndockCode
from nodes.rosio.dock_server import DockServer, UndockServer
from nodes.rosio.params import DockingSettings, Getter, docking_settings

START_WAIT_S = 2.0  # wall seconds a start call waits for the control step that begins it


class StartRequest:
    """A start (~start or a Dock goal) waiting for the control step that carries it out;
    ``limit_name`` names the prediction gate's limit in a refusal."""

    def __init__(self, settings: DockingSettings, limit_name: str = LIMIT_PARAM) -> None:
        self.settings = settings
        self.limit_name = limit_name
        self.done = threading.Event()
        self.refusal: Optional[str] = None
        self.code = DockCode.NONE  # why it was refused (DockResult.error_code)


class DockingNode:
    """The node around one DockingController; ``settings`` are the parsed params, ``get``
    reads them afresh at each ~start."""

    def __init__(self, settings: DockingSettings, get: Getter) -> None:
        self.get = get
        self.settings = settings
        self.lock = threading.Lock()
        self.latest = np.full((1, 4), np.nan)  # the last single reading of each channel
        self.range_time: List[Optional[rospy.Time]] = [None] * 4  # arrival of each one
        self.arrivals = np.zeros((1, 4), dtype=bool)  # a reading came since the last step
        self.pwm = np.zeros((1, 2))  # the wheel node's last PWM
        self.pwm_arrived = False  # since the last step
        self.pwm_seen = [False, False]  # each wheel's PWM since the last step (lockstep)
        self.answer_mode = False  # lockstep: the wheel node answers steps (STEP_ANSWER)
        self.answered_ns = -1  # the stamp of the last step it answered
        self.setpoints_sent = False  # lockstep: from then on every step's PWM pair is due
        self.pending_start: Optional[StartRequest] = None
        self.range_stamp_ns = [-1] * 4  # header stamp of each channel's last reading
        self.ranges_in = threading.Condition(self.lock)
        # lockstep: the last step the simulator announced, and whether our sensor's four
        # readings go out in it
        self.announced_ns = -1
        self.announced_ranges = False
        self.announced_scan = False
        self.scan_stamp_ns = -1  # header stamp of the last scan (a laser source)
        self.scan_time: Optional[rospy.Time] = None  # its arrival
        self.last_scan: Optional[np.ndarray] = None  # (1, beams) mm, to seed a new start
        self.heard: dict = {}  # topic -> delivered since the node started
        self.counts = Counters()  # messages per topic, for /diagnostics
        self._build(self.settings)
        self.wheels: Optional[np.ndarray] = None
        self.wheels_time: Optional[rospy.Time] = None
        self.left = publisher(topics.LEFT_SETPOINT, Float64, self.settings.queue_size)
        self.right = publisher(topics.RIGHT_SETPOINT, Float64, self.settings.queue_size)
        self.step_setpoints = (
            publisher(topics.STEP_SETPOINTS, JointState, self.settings.queue_size)
            if self.settings.lockstep
            else None
        )
        self.phase_pub = publisher(topics.PHASE, String, self.settings.queue_size, latch=True)
        self.telemetry = publisher(topics.TELEMETRY, Float64MultiArray, self.settings.queue_size)
        self.predicted = publisher(
            topics.PREDICTED_DISTANCE, Float64MultiArray, self.settings.queue_size, latch=True
        )
        self.prediction = self._prediction(self.settings)
        self.ready_pub = publisher(topics.SENSORS_READY, Bool, None, latch=True)
        self.motor_stop_pub = publisher(topics.MOTOR_STOP, Bool, None, latch=True)
        self.motor_stop_pub.publish(Bool(data=False))
        self.motor_stopped = False
        self.ready_pub.publish(Bool(data=False))
        self.stopped = False  # shutdown began: only zero setpoints go out from now on
        rospy.on_shutdown(self._shutdown)
        self.published_phase = -1
        self.published_undock = int(UndockPhase.IDLE)
        self.undock_started_at: Optional[rospy.Time] = None
        self.pending_autostart = self.settings.autostart
        # what the Dock action reports: the last docking's telemetry row, path driven and
        # times, and whether the robot sits docked (the last docking ended docked)
        self.docked = False
        self.last_row: Optional[np.ndarray] = None
        self.path_mm = 0.0
        self.started_at: Optional[rospy.Time] = None
        self.ended_at: Optional[rospy.Time] = None
        self.last_prediction = [math.nan, math.nan, math.nan]
        self.last_fault = ""
        # last: a message may arrive at once, and its callback needs all of the above
        # the node's sensor source is fixed for its life (its subscriptions): a ~start
        # with another ~sensor is refused
        self.sensor = self.settings.sensor
        kind = range_kind(self.sensor)
        self.range_subs = [
            rospy.Subscriber(topic, Range, self._on_range, callback_args=i)
            for i, topic in enumerate(topics.range_topics(kind) if kind is not None else ())
        ]
        self.scan_sub = (
            rospy.Subscriber(topics.SCAN, LaserScan, self._on_scan)
            if self.source.uses_laser
            else None
        )
        if self.settings.lockstep:
            rospy.Subscriber(topics.STEP_RANGES, Int64MultiArray, self._on_step_announced)
            rospy.Subscriber(topics.STEP_ANSWER, JointState, self._on_answer)
        # the long-range forward sensors' latest readings: the prediction's initial front
        # distance (what lies ahead at the start, e.g. an L corner's end wall)
        self.front_ahead = [math.nan, math.nan]
        for i, topic in enumerate(topics.range_topics("tfmini")[:2]):
            rospy.Subscriber(topic, Range, self._on_front_ahead, callback_args=i)
        rospy.Subscriber(topics.JOINT_STATES, JointState, self._on_joints)
        rospy.Subscriber(topics.LEFT_PWM, Float64, self._on_pwm, callback_args=0)
        rospy.Subscriber(topics.RIGHT_PWM, Float64, self._on_pwm, callback_args=1)
        rospy.Service("~start", Trigger, self._on_start)
        rospy.Service("~cancel", Trigger, self._on_cancel)
        self.diagnostics = DockingDiagnostics(self)
        self.dock_server = DockServer(self)
        self.undock_server = UndockServer(self)

    def _prediction(self, settings: DockingSettings) -> DockingPrediction:
        try:
            prediction = DockingPrediction(settings.model_path)
        except PredictionUnavailable as err:
            raise ValueError(f"~model_path: {err}") from err
        if prediction.enabled:
            rospy.loginfo("docking_node: docking-distance prediction on (%s)", settings.model_path)
        else:
            rospy.loginfo(
                "docking_node: docking-distance prediction off (%s)", prediction.off_reason
            )
        return prediction

    def _check_prediction(
        self, settings: DockingSettings, readings: np.ndarray, limit_name: str = LIMIT_PARAM
    ) -> Optional[GoalRefused]:
        """Predict and publish the docking distance; the reason to refuse the start, if any."""
        self.last_prediction = [math.nan, math.nan, math.nan]
        if not self.prediction.enabled:
            return None
        side = (float(readings[0, SIDE][0]), float(readings[0, SIDE][1]))
        result = self.prediction.predict(
            settings.wall,
            side,
            settings.distance_setpoint_mm,
            settings.base_speed_rad_s,
            settings.front_setpoint_mm,
            self._initial_front_mm(),
        )
        if result is None:
            message = "no valid side readings yet: cannot predict the docking distance"
            return GoalRefused(DockCode.WALL_NOT_FOUND, message)
        values = [result.low_mm, result.median_mm, result.high_mm]
        self.last_prediction = values
        self.predicted.publish(to_wire(m.prediction_message(0, values)))
        rospy.loginfo(
            "docking_node: predicted docking distance %.0f mm (90 %% interval %.0f - %.0f mm)",
            *(values[1], values[0], values[2]),
        )
        refusal = self.prediction.refusal(result, settings.max_docking_distance_mm, limit_name)
        return None if refusal is None else GoalRefused(DockCode.NOT_ENOUGH_SPACE, refusal)

    def _build(self, settings: DockingSettings) -> None:
        self.controller = DockingController(
            settings.config.controller(settings.controller), 1, settings.sensor
        )
        self.source = self.controller.config.reading_source(settings.sensor, 1)
        self.undocking = self._undocking()

    def _undocking(self) -> Undocking:
        cfg = self.controller.config
        return undocking_for(cfg, 1, cfg.failure.wall_lost_time_s)

    def _on_range(self, msg: Range, channel: int) -> None:
        value = range_mm(msg, self.settings.range_scale)
        self.counts.ranges[channel].add()
        with self.lock:
            self.source.push_one(channel, value)
            self.arrivals[0, channel] = True
            self.latest[0, channel] = np.nan if value is None else value
            self.range_stamp_ns[channel] = msg.header.stamp.to_nsec()
            self.ranges_in.notify_all()
            self.range_time[channel] = rospy.get_rostime()
            ready = self._heard(self.range_subs[channel].resolved_name)
        if ready:
            self.ready_pub.publish(Bool(data=True))

    def _on_scan(self, msg: LaserScan) -> None:
        """A laser scan (a laser source): the wall fits' readings of all four channels."""
        cfg = self.controller.config.laser
        problem = scan_geometry_problem(msg, cfg.angle_min_rad, cfg.angle_increment_rad)
        if problem is not None:
            rospy.logwarn_throttle(30.0, f"docking_node: {topics.SCAN}: {problem}")
        ranges = scan_mm(msg, cfg.range_resolution_mm)
        self.counts.scans.add()
        with self.lock:
            self.scan_stamp_ns = msg.header.stamp.to_nsec()
            self.scan_time = rospy.get_rostime()
            repeat = self.last_scan is not None and np.array_equal(
                ranges, self.last_scan, equal_nan=True
            )
            if repeat:
                # the same scan again (a simulator holding its clock re-sends it): the topic
                # is alive, but nothing new was seen and the readings' age goes on; a driver
                # stuck on one scan is caught by the readings-against-odometry check
                self.ranges_in.notify_all()
                return
            self._push_scan(ranges)
            self.last_scan = ranges
            self.arrivals[:] = True
            if not self.range_subs:
                self.latest[0] = self.source.value()[0]
            self.ranges_in.notify_all()
            assert self.scan_sub is not None
            ready = self._heard(self.scan_sub.resolved_name)
        if ready:
            self.ready_pub.publish(Bool(data=True))

    def _push_scan(self, ranges: np.ndarray) -> None:
        corner = np.array([self.settings.wall == "L"])
        self.source.push_scan(ranges, np.zeros(1, dtype=np.int64), corner)

    def _heard(self, topic: str) -> bool:
        """Note that ``topic`` delivered (lock held); whether every input has now, for the
        first time."""
        first = not self.heard.get(topic, False)
        self.heard[topic] = True
        return first and not self._silent_topics()

    def _on_front_ahead(self, msg: Range, channel: int) -> None:
        value = range_mm(msg, self.settings.range_scale)
        self.front_ahead[channel] = math.nan if value is None else value

    def _initial_front_mm(self) -> float:
        """The larger valid forward reading now (as the dataset's initial_front_distance),
        NaN when neither is valid."""
        valid = [v for v in self.front_ahead if math.isfinite(v)]
        return max(valid) if valid else math.nan

    def _on_pwm(self, msg: Float64, wheel: int) -> None:
        self.counts.pwm.add()
        with self.lock:
            self.pwm[0, wheel] = msg.data
            self.pwm_arrived = True
            self.pwm_seen[wheel] = True
            self.ranges_in.notify_all()

    def _on_answer(self, msg: JointState) -> None:
        """Lockstep: the wheel node's answer to a step, the PWM pair the monitor sees."""
        pwm = joint_pair(msg, self.settings.joint_names, "effort")
        if pwm is None:
            return
        with self.lock:
            self.answer_mode = True
            self.answered_ns = max(self.answered_ns, msg.header.stamp.to_nsec())
            self.pwm[0] = pwm
            self.pwm_arrived = True
            self.ranges_in.notify_all()

    def _on_step_announced(self, msg: Int64MultiArray) -> None:
        step = labelled_values(msg, topics.STEP_RANGES_FIELDS)
        if step is None:
            rospy.logwarn_throttle(10.0, f"docking_node: {topics.STEP_RANGES}: bad layout")
            return
        with self.lock:
            self.announced_ns = step["stamp_ns"]
            kind = range_kind(self.sensor)
            self.announced_ranges = kind is not None and bool(step[kind])
            self.announced_scan = self.source.uses_laser and bool(step["laser"])
            self.ranges_in.notify_all()

    def _on_joints(self, msg: JointState) -> None:
        speeds = wheel_speeds(msg, self.settings.joint_names)
        self.counts.joints.add()
        if speeds is None or rospy.get_rostime().is_zero():
            # under sim time a subscription to /joint_states can connect before /clock's: no
            # control step on a clock at 0, which jumps by the whole sim time when it comes
            # (the fault watchdog would see joint states that many seconds old)
            return
        with self.lock:
            if self.settings.lockstep:
                self._await_step_ranges(msg.header.stamp.to_nsec())
            self.wheels = np.array([speeds])
            # lockstep: the step's time is its joint states' stamp (this node's clock may
            # already show the next step, which would make one step 0 s long and one 0.04 s)
            now = msg.header.stamp if self.settings.lockstep else latest_time(msg.header.stamp)
            previous, self.wheels_time = self.wheels_time, now
        if self.settings.trigger == "joint_states":
            self.control_step(step_dt(previous, now, self.settings.control_rate_hz))

    def _await_step_ranges(self, stamp_ns: int) -> None:
        """Lockstep (called with the lock held): wait (at most ~lockstep_timeout_s wall time)
        for the simulator's announcement of this step and, when it announced our sensor's
        four readings, until each channel has one stamped with this step; and for the wheel
        node's PWM pair that answered the last step (it reaches the simulator and this node
        on separate connections: the fault monitor must not take a late one for a dead wheel
        loop; a dead one costs each step the timeout, and is found after output_stale_s)."""

        last_ns = self.wheels_time.to_nsec() if self.wheels_time is not None else -1

        def complete() -> bool:
            if self.announced_ns < stamp_ns:
                return False
            if self.setpoints_sent and not self._last_step_answered(last_ns):
                return False
            if self.announced_scan and self.scan_stamp_ns < stamp_ns:
                return False
            return not self.announced_ranges or min(self.range_stamp_ns) >= stamp_ns

        arrived = self.ranges_in.wait_for(complete, self.settings.lockstep_timeout_s)
        if not arrived:
            rospy.logwarn_throttle(
                10.0,
                "docking_node: lockstep: this step's Range readings did not all arrive within "
                f"{self.settings.lockstep_timeout_s:.3f} s; stepping with the ones it has",
            )

    def _last_step_answered(self, last_ns: int) -> bool:
        """Lockstep: the wheel node answered the control step stamped ``last_ns`` (lock
        held): its stamped answer, or (a wheel node that only sends PWM) a PWM pair since."""
        return self.answered_ns >= last_ns if self.answer_mode else all(self.pwm_seen)

    def _targets(self, s: DockingSettings) -> DockingTargets:
        return DockingTargets(
            np.array([s.distance_setpoint_mm]),
            np.array([s.base_speed_rad_s]),
            np.array([s.wall == "L"]),
            np.array([s.front_setpoint_mm]),
            np.array([s.max_retries], dtype=np.int64),
        )

    def _on_start(self, _req: object) -> TriggerResponse:
        """Read the params afresh; the start itself happens at the next control step."""
        try:
            settings = docking_settings(self.get)
        except ValueError as err:
            return TriggerResponse(success=False, message=str(err))
        problem = self._goal_problem(settings)
        if problem is not None:
            rospy.logwarn("docking_node: start refused: %s", problem)
            return TriggerResponse(success=False, message=f"goal refused: {problem}")
        try:
            self.request_start(settings)
        except GoalRefused as refused:
            return TriggerResponse(success=False, message=refused.message)
        return TriggerResponse(success=True, message="docking started")

    def request_start(self, settings: DockingSettings, limit_name: str = LIMIT_PARAM) -> None:
        """Begin a docking with ``settings`` at the next control step and wait for it (at
        most START_WAIT_S); raises GoalRefused with the reason and its DockCode."""
        if settings.model_path != self.settings.model_path:
            try:
                self.prediction = self._prediction(settings)
            except ValueError as err:
                raise GoalRefused(DockCode.INVALID_GOAL, str(err)) from err
        if settings.sensor != self.sensor:
            raise GoalRefused(
                DockCode.INVALID_GOAL,
                f"~sensor {settings.sensor}: this node reads {self.sensor} (its subscriptions "
                "are made when it starts); restart it to change the sensor",
            )
        request = StartRequest(settings, limit_name)
        with self.lock:
            busy = self._busy()
            if busy is None:
                self.pending_start = request
        if busy is not None:
            rospy.logwarn("docking_node: start refused: %s", busy)
            raise GoalRefused(DockCode.BUSY, f"start refused: {busy}")
        if not request.done.wait(timeout=START_WAIT_S):
            with self.lock:
                if self.pending_start is request:
                    self.pending_start = None
                silent = self._silent_topics()
                unserved = self._unserved_setpoints()
            if silent:
                names = ", ".join(silent)
                message = f"no reading yet from {names} within {START_WAIT_S:.0f} s"
                raise GoalRefused(DockCode.WALL_NOT_FOUND, message)
            if unserved:
                names = ", ".join(unserved)
                message = f"no wheel controller subscribes to {names} within {START_WAIT_S:.0f} s"
                raise GoalRefused(DockCode.FAULT, message)
            message = f"no control step within {START_WAIT_S:.0f} s: are /joint_states arriving?"
            raise GoalRefused(DockCode.FAULT, message)
        if request.refusal is not None:
            raise GoalRefused(request.code, request.refusal)

    def _busy(self) -> Optional[str]:
        """Why a start cannot begin now (called with the lock held), or None: a docking that
        runs, or another start waiting for its step (of two concurrent starts one wins)."""
        if self.controller.active[0]:
            phase = Phase(int(self.controller.phase[0])).outcome
            return f"already docking (phase {phase}); call ~cancel first"
        if self.undocking.active[0]:
            return "undocking; call ~cancel first"
        if self.pending_start is not None:
            return "another start is pending"
        return None

    @staticmethod
    def _goal_problem(settings: DockingSettings) -> Optional[str]:
        """Why the goal in ``settings`` is unsafe (the preset's safety limits), or None."""
        safety = settings.config.controller(settings.controller).safety
        return safety.goal_problem(settings.distance_setpoint_mm, settings.base_speed_rad_s)

    def _begin(self, request: StartRequest, now: rospy.Time) -> None:
        """A start at a step boundary (called with the lock held, before the step reads its
        inputs): whenever in a step the service call came, the docking begins on that step's
        readings, as a headless trial begins on its first sample."""
        settings = request.settings
        # the latest single readings, as the dataset's features are (the first step of a
        # docking sees one sample); the median may still hold readings from before a move
        readings = self._fresh(self.latest.copy(), now)
        refusal = self._check_prediction(settings, readings, request.limit_name)
        if refusal is not None:
            rospy.logwarn("docking_node: start refused: %s", refusal.message)
            request.refusal, request.code = refusal.message, refusal.code
            request.done.set()
            return
        self.settings = settings
        self._build(settings)
        # the new window starts from those readings (the robot stands)
        if self.source.kind is not None:
            for channel, value in enumerate(self.latest[0]):
                self.source.push_one(channel, float(value) if np.isfinite(value) else None)
        if self.source.uses_laser and self.last_scan is not None:
            self._push_scan(self.last_scan)
        self._started(now)
        request.done.set()

    def _started(self, now: rospy.Time) -> None:
        """A docking begins (lock held)."""
        self.controller.start(self._targets(self.settings), np.ones(1, dtype=bool))
        self._set_motor_stop(False)
        self.docked = False
        self.path_mm = 0.0
        self.started_at, self.ended_at = now, None
        self.last_fault = ""

    def request_undock(self, target_mm: float) -> float:
        """Begin undocking to ``target_mm`` (0: the distance now plus the preset's staging
        offset) at once; returns the target. Raises GoalRefused (UndockResult codes)."""
        now = latest_time(self.wheels_time)
        with self.lock:
            if self.controller.active[0] or self.undocking.active[0]:
                raise GoalRefused(UndockCode.NOT_DOCKED, "a docking or undocking runs")
            if not self.docked:
                raise GoalRefused(UndockCode.NOT_DOCKED, "not docked: nothing to undock from")
            side = self._readings(now)[:, SIDE]
            if not np.isfinite(side).all():
                raise GoalRefused(UndockCode.WALL_LOST, "no valid side readings to undock by")
            self.undocking = self._undocking()
            distance = float(side_pose(side, self.controller.config.layout)[0][0])
            cfg = self.controller.config.undock
            target = target_mm or float(self.undocking.target_for(np.array([distance]))[0])
            if not distance + cfg.staging_tolerance_mm < target <= cfg.max_staging_distance_mm:
                raise GoalRefused(
                    UndockCode.INVALID_GOAL,
                    f"staging_distance_mm {target:.0f}: must lie beyond the robot's "
                    f"{distance:.0f} mm and at most undock.max_staging_distance_mm "
                    f"{cfg.max_staging_distance_mm:.0f}",
                )
            self.undocking.start(np.array([target]), np.ones(1, dtype=bool))
            self.docked = False
            self.undock_started_at = now
            self._set_motor_stop(False)
        rospy.loginfo("docking_node: undocking from %.0f mm to %.0f mm", distance, target)
        return target

    def stop_undocking(self, phase: UndockPhase) -> bool:
        """End a running undocking in ``phase`` with zero setpoints; whether one ran."""
        with self.lock:
            active = bool(self.undocking.active[0])
            self.undocking.stop(phase, np.ones(1, dtype=bool))
        self._stop_wheels()
        return active

    def _unserved_setpoints(self) -> List[str]:
        """The wheel setpoint topics that no node subscribes to yet (the wheel loop is not up,
        or the master has not connected its subscription yet). A docking begun now would
        command wheels whose loop never hears it: it ends in tracking_fault within 0.1 s (the
        wheel node meanwhile sends PWM 0, its stale-setpoint answer)."""
        pubs = (self.left, self.right)
        return [pub.resolved_name for pub in pubs if not pub.get_num_connections()]

    def _silent_topics(self) -> List[str]:
        """The Range topics that have not delivered a reading yet (a subscription the
        master has not connected yet, or a sensor that is not publishing)."""
        subs = [*self.range_subs, *([self.scan_sub] if self.scan_sub is not None else [])]
        return [sub.resolved_name for sub in subs if not self.heard.get(sub.resolved_name)]

    def _on_cancel(self, _req: object) -> TriggerResponse:
        active = self.stop_docking(Phase.CANCELLED) | self.stop_undocking(UndockPhase.CANCELLED)
        return TriggerResponse(success=active, message="cancelled" if active else "not docking")

    def stop_docking(self, phase: Phase) -> bool:
        """End a running docking in ``phase`` with zero setpoints; whether one ran."""
        with self.lock:
            active = bool(self.controller.active[0])
            self.controller.stop(phase, np.ones(1, dtype=bool))
            if active:
                self._report_end(latest_time(self.wheels_time))
        self._stop_wheels()
        return active

    def _shutdown(self) -> None:
        """Shutdown hook: zero wheel setpoints are the last ones this node sends."""
        with self.lock:
            self.stopped = True
        send_last((self.left, self.right), 0.0)

    def _stop_wheels(self) -> None:
        self.left.publish(Float64(0.0))
        self.right.publish(Float64(0.0))

    def _readings(self, now: rospy.Time) -> np.ndarray:
        return self._fresh(self.source.value().copy(), now)

    def _fresh(self, values: np.ndarray, now: rospy.Time) -> np.ndarray:
        """``values`` with the channels silent for ~stale_timeout_s set to NaN (a laser
        source's channels: its scans)."""
        limit = rospy.Duration.from_sec(self.settings.stale_timeout_s)

        def recent(stamp: Optional[rospy.Time]) -> bool:
            return stamp is not None and now - stamp <= limit

        scans = self.source.uses_laser and recent(self.scan_time)
        for i, stamp in enumerate(self.range_time):
            # fused: a channel is as fresh as its freshest source
            if not (scans or (self.range_subs and recent(stamp))):
                values[0, i] = np.nan
        return values

    def control_step(self, dt: float) -> None:
        """One step: a pending start, the inputs, the joint-state watchdog, the controller,
        then what it publishes."""
        lockstep = self.settings.lockstep and self.wheels_time is not None
        now = self.wheels_time if lockstep else latest_time(self.wheels_time)
        with self.lock:
            if self.stopped:
                return
            self._take_pending_start(now)
            readings = self._readings(now)
            self._autostart(readings)
            self._check_joint_states(now)
            wheels = self.wheels if self.wheels is not None else np.zeros((1, 2))
            inputs = MonitorInputs(
                self.arrivals.copy(),
                self.source.misses.copy(),
                self.pwm.copy(),
                np.array([self.pwm_arrived]),
            )
            self.arrivals[:] = False
            self.pwm_arrived = False
            self.pwm_seen = [False, False]
            was_active = bool(self.controller.active[0])
            speeds, telem = self.controller.step(
                readings[:, SIDE],
                readings[:, FORWARD],
                wheels,
                dt,
                inputs,
                self.source.reading_age_s,
            )
            # a laser source's readings are a step older at the next step, unless a scan
            # comes (the headless engine's count: the age of a scan in control steps)
            self.source.begin_step(dt)
            if self.undocking.active[0]:
                speeds = self.undocking.step(readings[:, SIDE], dt)
            if was_active:  # the axle centre's path, from the wheels (the Dock result)
                cfg = self.controller.config
                speed, _ = body_twist(wheels, cfg.wheel_radius_mm, cfg.track_width_mm)
                self.path_mm += abs(float(speed[0])) * dt
            if was_active and not self.controller.active[0]:
                self._report_end(now)
            # the motor driver's stop input: a tracking fault, or a hold on late PWM
            self._set_motor_stop(bool(self.controller.motor_stop[0]))
            row = telem.rows(self.controller.targets, self.controller.phase)[0]
            self.last_row = row
            self.left.publish(Float64(float(speeds[0, 0])))
            self.right.publish(Float64(float(speeds[0, 1])))
            if lockstep and self.step_setpoints is not None:
                self.step_setpoints.publish(
                    JointState(
                        header=Header(stamp=now),
                        name=list(self.settings.joint_names),
                        velocity=[float(v) for v in speeds[0]],
                    )
                )
            self.setpoints_sent = True
        self._publish_state(row, int(self.controller.phase[0]))
        self._publish_undock_phase()

    def _publish_undock_phase(self) -> None:
        """/docking/phase also tells how an undocking goes (undocking, undocked, ...)."""
        phase = int(self.undocking.phase[0])
        if phase == self.published_undock:
            return
        self.published_undock = phase
        if phase != UndockPhase.IDLE:
            self.phase_pub.publish(String(data=UndockPhase(phase).outcome))
            rospy.loginfo("docking_node: undock phase %s", UndockPhase(phase).outcome)

    def _take_pending_start(self, now: rospy.Time) -> None:
        """A ~start call waiting for this step begins now, once every channel has read."""
        request, self.pending_start = self.pending_start, None
        if request is None:
            return
        # a start waits for each channel's first reading and for the wheel loop
        if self._silent_topics() or self._unserved_setpoints():
            self.pending_start = request
        else:
            self._begin(request, now)

    def _autostart(self, readings: np.ndarray) -> None:
        """~autostart: the first step with both side readings valid, once a wheel controller
        subscribes to the setpoints, starts the docking."""
        if not (self.pending_autostart and np.isfinite(readings[0, SIDE]).all()):
            return
        unserved = self._unserved_setpoints()
        if unserved:
            rospy.loginfo_throttle(
                10.0, "docking_node: autostart waits for a wheel controller on %s", unserved[0]
            )
            return
        self.pending_autostart = False
        problem = self._goal_problem(self.settings)
        if problem is None:
            refused = self._check_prediction(self.settings, readings)
            problem = None if refused is None else refused.message
        if problem is None:
            self._started(latest_time(self.wheels_time))
        else:
            rospy.logwarn("docking_node: autostart refused: %s", problem)

    def _report_end(self, now: rospy.Time) -> None:
        """A docking just ended (lock held): a fault's reason to the log; docked or not."""
        phase = Phase(int(self.controller.phase[0]))
        self.docked = phase == Phase.DOCKED
        self.ended_at = now
        reason = self.controller.monitor.describe(0)
        if reason is not None and phase in (Phase.SENSOR_FAULT, Phase.TRACKING_FAULT):
            self.last_fault = f"{phase.outcome}: {reason}"
            rospy.logerr("docking_node: %s: %s; wheels stopped", phase.outcome, reason)
        elif phase not in (Phase.DOCKED, Phase.CANCELLED):
            self.last_fault = phase.outcome

    def _set_motor_stop(self, on: bool) -> None:
        if on != self.motor_stopped:
            self.motor_stopped = on
            self.motor_stop_pub.publish(Bool(data=on))

    def _check_joint_states(self, now: rospy.Time) -> None:
        """No joint states for ~fault_timeout_s while (un)docking: fault, wheels stopped."""
        moving = self.controller.active[0] or self.undocking.active[0]
        if self.wheels_time is None or not moving:
            return
        if now - self.wheels_time > rospy.Duration.from_sec(self.settings.fault_timeout_s):
            self.controller.stop(Phase.FAULT, np.ones(1, dtype=bool))
            self.undocking.stop(UndockPhase.FAULT, np.ones(1, dtype=bool))
            self._set_motor_stop(True)
            rospy.logerr(
                "docking_node: no joint states for %.1f s: fault, wheels stopped",
                self.settings.fault_timeout_s,
            )

    def _publish_state(self, row: np.ndarray, phase: int) -> None:
        self.telemetry.publish(to_wire(m.telemetry_message(0, row)))
        if phase != self.published_phase:
            self.published_phase = phase
            self.phase_pub.publish(String(data=Phase(phase).outcome))
            rospy.loginfo("docking_node: phase %s", Phase(phase).outcome)

    def _watch_joint_states(self) -> None:
        """Control steps run on /joint_states; when they stop, step here so that the
        controller reports a fault and the wheels get zero setpoints."""
        limit = rospy.Duration.from_sec(self.settings.fault_timeout_s)

        def check() -> None:
            last = self.wheels_time
            if last is not None and rospy.get_rostime() - last > limit:
                self.control_step(0.1)

        every(10.0, check, wall=True)

    def spin(self) -> None:
        self.diagnostics.start()
        self.dock_server.start()
        self.undock_server.start()
        if self.settings.trigger == "joint_states":
            self._watch_joint_states()
        else:
            rate = self.settings.control_rate_hz
            every(rate, lambda: self.control_step(1.0 / rate))


def main() -> int:
    rospy.init_node("docking_node")
    get = private_getter()
    return run(lambda: DockingNode(docking_settings(get), get))


if __name__ == "__main__":
    sys.exit(main())
