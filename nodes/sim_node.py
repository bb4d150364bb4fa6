#!/usr/bin/env python3
"""sim_node: the kinematic simulator (N = 1) as a ROS 1 node; it is also the /clock source.

Publishes
  /mega_driver/pololu/scan_{0..3}, /mega_driver/tfmini/scan_{0..3}  sensor_msgs/Range
      (mm by default, ~range_units m for metres; 0/1 forward left/right, 2/3 side front/rear)
  /joint_states        sensor_msgs/JointState  velocity[0] left, [1] right [rad/s], joints
                       named ~joint_names
  /scan                sensor_msgs/LaserScan   360 beams [m], frame ~laser_frame
  /ground_truth/odom   nav_msgs/Odometry       true pose in the world frame [m]
  /sim/collision       std_msgs/Bool           latched; true once the footprint hit a wall
  /sim/step_ranges     std_msgs/Int64MultiArray  with ~lockstep, before each step's readings:
                       stamp_ns, then 1/0 per range kind (pololu, tfmini) whose four readings
                       go out in this step, and for the laser's scan
                       (nodes.common.topics.STEP_RANGES_FIELDS)
  /sim/reset_done      std_msgs/Int64MultiArray  latched, at each ~reset: reset_id (the
                       ~reset_id param at the call), stamp_ns from which every message shows
                       the robot after the reset
  /clock               rosgraph_msgs/Clock     sim time at ~real_time_factor
Headers count seq per topic; they carry sim time (1 s + elapsed) under /use_sim_time, wall
time otherwise (as the robot's drivers stamp).
Subscribes
  left_velocity/command, right_velocity/command  std_msgs/Float64  PWM +-1000; like a
      motor driver, the motors stop when none came for sim.pwm_timeout_s (0.2 s)
  /sim/step_answer  sensor_msgs/JointState  with ~lockstep: the wheel node's stamped answer
      to a step (nodes.common.topics.STEP_ANSWER); once one came, a step goes on with the
      answer stamped with it (its PWM pair), no longer on any two PWM commands
  /docking/motor_stop  std_msgs/Bool  true: the motors get PWM 0 (the driver's stop input)
Faults: sim.faults in ~config (README "Faults") act here on the readings, joint states and
motors as in agv-sim run; the wheel-loop faults are the wheel node's (kill it, or stop it).
Services
  ~reset  std_srvs/Trigger  puts the robot at rest at x = ~initial_x_mm (0; an L corner's
          trials start sim.world.end_wall_x_mm minus their side wall ahead), ~initial_distance_mm
          from the wall, yaw ~initial_angle_rad, in world ~wall, with noise seed ~noise_seed
          (all read at each call)
Params
  ~config (str, "")              YAML overrides of config/agv.yaml (robot, sensors, world)
  ~wall (str, straight)          straight | L
  ~real_time_factor (float, 1.0) sim seconds per wall second
  ~range_units (str, mm)         mm (legacy) | m
  ~noise (bool, true)            false switches every sensor/encoder error off
  ~lockstep (bool, true)         after publishing a step, wait for its answer (or both PWM
                                 commands; at most ~lockstep_timeout_s wall seconds, 0.1)
                                 before advancing; after
                                 a reset, hold the trial's clock (re-sending its first samples)
                                 until the first non-zero PWM
  ~controller_sensor (str, both) pololu | tfmini | laser | fused | both: what a controller
                                 reads (both: the two range kinds); it goes out before
                                 /joint_states (the docking node's step trigger), the rest
                                 after it, off the loop's path
  ~world (str, "")               an imperfect world (README "Worlds"): gap, uneven, box,
                                 clutter, corner-85, corner-95; "" the config's world
  ~queue_size (int, 0)           0: publish synchronously (lowest latency); N > 0: rospy's
                                 queued publishing with N-message queues
  ~cpus (str, "")                CPUs this node runs on ("0", "0,2", "1-3"); "" or "any"
                                 leaves it to the OS (docking.launch: 0)
  ~initial_x_mm (float, 0), ~initial_distance_mm (float, 500), ~initial_angle_rad (float, 0),
  ~wall (straight|L),
  ~noise_seed (int or decimal string, 0; 64-bit seeds exceed XML-RPC integers), ~reset_id
  (int, 0): read at each ~reset
  ~joint_names ([str, str], legacy robot's: [vc200/left_wheel_joint, vc200/right_wheel_joint])
  ~laser_frame (str, vc200/lidar_link)
  ~range_frames ([str] x 4, [front_left, front_right, side_front, side_rear]): Range frame
      ids are <kind>_<name> (the legacy recordings hold no frames of these topics)
"""

import sys
import threading
import time
from dataclasses import replace
from typing import Optional, Tuple

if __name__ == "__main__":
    from node_entry import fix_path  # type: ignore[import-not-found]

    fix_path(__file__)

import numpy as np
import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Int64MultiArray
from std_srvs.srv import Trigger, TriggerResponse

from nodes.bags import messages as m
from nodes.common import topics
from nodes.common.names import LASER_SOURCES, SENSOR_KINDS
from nodes.control.kinematics import body_twist
from nodes.control.sources import range_kind
from nodes.node_entry import private_getter, publisher, run
from nodes.rosio.convert import ROSPY_TYPES, SeqCounter, joint_pair, labelled_layout, to_wire
from nodes.rosio.params import Getter
from nodes.rosio.sim_params import SimSettings, TrialPose, sim_settings, trial_pose
from nodes.sim.settings import resolve_noise
from nodes.sim.simulator import Simulator, sample_index

LOOKAHEAD = 128  # noise samples drawn at once (one vectorised call instead of 128)


def stop_listening_to_own_clock() -> bool:
    """Under /use_sim_time rospy subscribes every node to /clock, this one too: each step's
    clock would come back into this process over TCP and wake a thread here on the loop's
    critical path. The clock source drops that subscription (rospy keeps it in
    rospy.impl.simtime._clock_sub) and sets its own ROS time as it publishes. False (and the
    subscription kept) where this rospy has no such attribute."""
    from rospy.impl import simtime

    sub = getattr(simtime, "_clock_sub", None)
    if sub is None or not hasattr(rospy.rostime, "_set_rostime"):
        return False
    sub.unregister()
    simtime._clock_sub = None
    return True


class SimNode:
    """The simulator of one robot; ``settings`` are the parsed params, ``get`` reads the
    trial pose params afresh at each ~reset."""

    def __init__(self, settings: SimSettings, get: Getter) -> None:
        self.settings = settings
        self.get = get
        self.cfg = resolve_noise(self.settings.config, self.settings.noise).sim
        if self.cfg.jittered:
            # (the nodes' own timers set the steps here; the table is a headless replay's)
            rospy.logwarn(
                "sim_node: sim.loop_step_quantiles_s is for headless runs; the nodes step on "
                f"their own timers, this one at {self.cfg.control_rate_hz:g} Hz"
            )
            self.cfg = replace(self.cfg, loop_step_quantiles_s=())
        self.lock = threading.Lock()
        self.answered = threading.Lock()  # guards the PWM pair and the step it answers
        self.fresh_pwm = [False, False]
        # lockstep answers (topics.STEP_ANSWER): once one came, only the answer stamped with
        # the step published last carries the loop on, with its PWM pair
        self.answer_mode = False
        self.step_pwm: Optional[np.ndarray] = None  # the answer to the step published last
        self.emitted_stamp_ns = -1  # that step's stamp
        self.emitted_step = 0  # counts the steps published
        self.emitted_at = time.monotonic()  # wall time of the last one
        self.stepping = threading.Lock()  # one thread at a time carries the loop on
        self.was_collided = False
        self.failure: Optional[Exception] = None  # raised in a PWM thread carrying the loop
        self.last_pwm_at = 0.0  # wall time of the last PWM command
        self.reset_due: Optional[int] = None  # a step to continue after a drain (a reset)
        self.wake = threading.Event()  # wakes the main thread for it
        self.period_s = self.cfg.dt_s / self.settings.real_time_factor
        self.next_wall = time.monotonic()  # when the next step is due
        self.pwm = np.zeros((1, 2))
        self.motor_stop = False
        self.publishers = {}
        for topic in (*topics.range_topics("pololu"), *topics.range_topics("tfmini")):
            self.publishers[topic] = publisher(
                topic, ROSPY_TYPES["range"], self.settings.queue_size
            )
        for topic, kind in (
            (topics.JOINT_STATES, "joint_state"),
            (topics.SCAN, "laser_scan"),
            (topics.GROUND_TRUTH, "odometry"),
            (topics.CLOCK, "clock"),
        ):
            self.publishers[topic] = publisher(topic, ROSPY_TYPES[kind], self.settings.queue_size)
        self.collision_pub = publisher(topics.COLLISION, Bool, self.settings.queue_size, latch=True)
        self.step_pub = publisher(topics.STEP_RANGES, Int64MultiArray, self.settings.queue_size)
        self.reset_pub = publisher(topics.RESET_DONE, Int64MultiArray, None, latch=True)
        self.seq = SeqCounter()
        # under sim time every header carries sim time; otherwise wall time, as on the robot
        self.wall_stamps = not rospy.get_param("/use_sim_time", False)
        self.own_clock = stop_listening_to_own_clock()
        self.sim_time_s = 0.0
        self.unanswered = 0  # lockstep steps that went on without a fresh PWM pair
        source = self.settings.controller_sensor
        kind = None if source == "both" else range_kind(source)
        self.early = SENSOR_KINDS if source == "both" else (() if kind is None else (kind,))
        self.late = tuple(k for k in SENSOR_KINDS if k not in self.early)
        self.laser_early = source in LASER_SOURCES  # a controller reads the scans
        self.pending_reset: Optional[Tuple[TrialPose, threading.Event]] = None
        self.step_layout = labelled_layout(topics.STEP_RANGES_FIELDS)
        self.reset_layout = labelled_layout(topics.RESET_FIELDS)
        self._reset(trial_pose(get))
        rospy.Service("~reset", Trigger, self._on_reset)
        # last: a command may arrive at once, and its thread may carry the loop on
        rospy.Subscriber(topics.MOTOR_STOP, Bool, self._on_motor_stop)
        rospy.Subscriber(topics.LEFT_PWM, Float64, self._on_pwm, callback_args=0)
        rospy.Subscriber(topics.RIGHT_PWM, Float64, self._on_pwm, callback_args=1)
        if self.settings.lockstep:
            rospy.Subscriber(topics.STEP_ANSWER, JointState, self._on_answer)

    def _on_motor_stop(self, msg: Bool) -> None:
        with self.lock:
            self.motor_stop = bool(msg.data)

    def _on_pwm(self, msg: Float64, wheel: int) -> None:
        with self.answered:
            self.pwm[0, wheel] = float(np.clip(msg.data, -1000.0, 1000.0))
            self.fresh_pwm[wheel] = True
            self.last_pwm_at = time.monotonic()
            step = self.emitted_step
            if self.answer_mode or not (self.settings.lockstep and all(self.fresh_pwm)):
                return
        self._carry_on(step)

    def _on_answer(self, msg: JointState) -> None:
        """Lockstep: the wheel node's answer to a step; the one to the step published last
        carries the loop on (a late one, to an earlier step, is only a PWM command)."""
        pwm = joint_pair(msg, self.settings.joint_names, "effort")
        if pwm is None:
            rospy.logwarn_throttle(10.0, f"sim_node: {topics.STEP_ANSWER}: no PWM of both wheels")
            return
        with self.answered:
            self.answer_mode = True
            self.last_pwm_at = time.monotonic()
            self.pwm[0] = np.clip(pwm, -1000.0, 1000.0)
            if msg.header.stamp.to_nsec() != self.emitted_stamp_ns or self.step_pwm is not None:
                return
            self.step_pwm = self.pwm.copy()
            step = self.emitted_step
        self._carry_on(step)

    def _carry_on(self, step: int) -> None:
        """Step ``step`` is answered: the loop goes on here, in the subscriber's thread that
        got the answer (handing it to another thread would cost a wake-up on every step)."""
        if step == 0:
            return  # a command that came before the loop's first step
        try:
            self._continue(step)
        except Exception as err:  # noqa: BLE001 - ends the node from its main thread (spin)
            self.failure = err

    def _answered(self) -> bool:
        """Whether the step published last has its answer (self.answered held)."""
        return self.step_pwm is not None if self.answer_mode else all(self.fresh_pwm)

    def _continue(self, step: int, drained: bool = False) -> None:
        """Advance the physics past step ``step`` and publish the next one, unless that was
        done already (by the other wheel's thread or by the watchdog in ``spin``). A step
        that applies a reset is left to the main thread, which first drains the loop."""
        with self.stepping:
            with self.answered:
                if self.emitted_step != step or rospy.is_shutdown():
                    return
            if self.pending_reset is not None and not drained:
                self.reset_due = step
                self.wake.set()
                return
            self.advance()
            self._pace()
            self.emit()

    def _drain(self, quiet_s: float = 0.03, limit_s: float = 1.0) -> None:
        """Before a reset: wait until no PWM command has come for ``quiet_s`` (wall; at most
        ``limit_s``). A command that answers an earlier step after the loop stepped on
        without it (a stalled node, or nodes coming up) or one sent unasked (the wheel
        node's PWM 0 on stale inputs) would count as the answer to the next step, and the
        loop would run one step out of phase with the headless engine; so every trial
        starts from a loop with nothing in flight."""
        deadline = time.monotonic() + limit_s
        while True:
            with self.answered:
                quiet_for = time.monotonic() - self.last_pwm_at
            if quiet_for >= quiet_s or time.monotonic() >= deadline:
                return
            time.sleep(quiet_s - quiet_for)

    def _pace(self) -> None:
        """Hold the loop to ~real_time_factor: sleep until the next step is due."""
        self.next_wall += self.period_s
        delay = self.next_wall - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            self.next_wall = time.monotonic()

    def _reset(self, pose: TrialPose) -> None:
        start = np.array([[pose.x_mm, -pose.distance_mm, pose.angle_rad]])
        seeds = np.array([pose.noise_seed], dtype=np.uint64)
        self.sim = Simulator(self.cfg, pose.wall, start, seeds, lookahead=LOOKAHEAD)
        self.local_step = 0
        # in lockstep the trial's own clock waits for the first non-zero PWM, so a docking
        # started some steps after the reset sees exactly the samples and noise of a headless
        # trial, which starts moving on its first step
        self.holding = self.settings.lockstep
        self.joint_position = np.zeros(2)
        self.last = {"pololu": -1, "tfmini": -1, "laser": -1}
        self.pwm[:] = 0.0
        self.collision_pub.publish(Bool(data=bool(self.sim.collided[0])))

    def _on_reset(self, _req: object) -> TriggerResponse:
        try:
            pose = trial_pose(self.get)
        except ValueError as err:
            return TriggerResponse(success=False, message=str(err))
        done = threading.Event()
        with self.lock:
            self.pending_reset = (pose, done)
        deadline = time.monotonic() + 30.0
        while not done.wait(timeout=0.05):
            if rospy.is_shutdown() or time.monotonic() > deadline:
                return TriggerResponse(success=False, message="the simulation loop is not running")
        return TriggerResponse(success=True, message=f"robot at {pose}")

    def _tick(self, stamp: int) -> None:
        """Publish this step's /clock; set this process's own ROS time to it directly."""
        self._publish(m.clock_message(stamp))
        if self.own_clock:
            rospy.rostime._set_rostime(rospy.Time(nsecs=stamp))

    def _publish(self, msg: topics.Message) -> None:
        self.publishers[msg.topic].publish(to_wire(msg, self.seq(msg.topic)))

    def _due_sample(self, kind: str, t: float) -> Optional[int]:
        """The index of a new sample of ``kind`` due at trial time ``t``, else None."""
        idx = sample_index(t, self.cfg.sensor(kind).rate_hz)
        return None if idx == self.last[kind] else idx

    def _scan_index(self, t: float) -> Optional[int]:
        """The index of a new laser scan that goes out at trial time ``t``, else None (none
        due, or the scanner silenced by an injected fault)."""
        idx = sample_index(t, self.cfg.laser.rate_hz)
        if self.sim.faults.any and not self.sim.faults.scans_published(np.array([t]))[0]:
            return None
        return None if idx == self.last["laser"] else idx

    def _publish_scan(self, t: float, stamp: int) -> None:
        idx = self._scan_index(t)
        if idx is not None:
            self.last["laser"] = idx
            scan = self.sim.scan(idx)[0]
            self._publish(m.laser_message(stamp, scan, self.cfg.laser, self.settings.laser_frame))

    def _publish_ranges(self, kind: str, idx: int, stamp: int) -> None:
        """The four readings of sample ``idx`` of ``kind``."""
        self.last[kind] = idx
        readings = self.sim.ranges(kind, idx)
        cfg, frames = self.cfg.sensor(kind), self.settings.range_frames
        published = np.ones(4, dtype=bool)
        if self.sim.faults.any and kind in self.early:  # faults act on the controllers' kind
            t = np.array([self.local_step * self.cfg.dt_s])
            faulty, sent = self.sim.faults.ranges(readings, np.ones(1, bool), t, cfg.max_range_mm)
            readings, published = faulty, sent[0]
        messages = m.range_messages(
            kind, stamp, readings[0], cfg, self.settings.range_scale, frames
        )
        for channel, msg in enumerate(messages):
            if published[channel]:
                self._publish(msg)

    def _announce(self, stamp: int, due: Tuple[str, ...]) -> None:
        """Lockstep: which range kinds' readings this step sends (topics.STEP_RANGES)."""
        flags = [int(kind in due) for kind in topics.STEP_RANGES_FIELDS[1:]]
        self.step_pub.publish(Int64MultiArray(layout=self.step_layout, data=[stamp, *flags]))

    def step(self) -> None:
        """One whole step without lockstep: publish it, then advance the physics."""
        self.emit()
        self.advance()

    def emit(self) -> None:
        """Publish the current step's clock, readings, joint states, odometry and scan."""
        cfg = self.cfg
        sim_stamp = m.stamp_ns(self.sim_time_s)
        stamp = time.time_ns() if self.wall_stamps else sim_stamp
        with self.answered:
            self.fresh_pwm = [False, False]
            self.step_pwm = None
            self.emitted_step += 1
            self.emitted_stamp_ns = stamp
            self.emitted_at = time.monotonic()
        with self.lock:
            if self.pending_reset is not None:  # resets happen between steps
                pose, done = self.pending_reset
                self._reset(pose)
                self.pending_reset = None
                done_msg = Int64MultiArray(layout=self.reset_layout, data=[pose.reset_id, stamp])
                self.reset_pub.publish(done_msg)
                done.set()
            self._tick(sim_stamp)
            t = self.local_step * cfg.dt_s
            if self.holding:  # re-send the trial's first samples until it is commanded to move
                self.last["pololu"] = self.last["tfmini"] = -1
                if self.laser_early:  # (the scan only when a controller reads it: 360 beams)
                    self.last["laser"] = -1
            due = {kind: self._due_sample(kind, t) for kind in self.early}
            scan_due = self.laser_early and self._scan_index(t) is not None
            if self.settings.lockstep:
                kinds = [k for k, idx in due.items() if idx is not None]
                self._announce(stamp, tuple(kinds + (["laser"] if scan_due else [])))
            for kind, idx in due.items():
                if idx is not None:
                    self._publish_ranges(kind, idx, stamp)
            if self.laser_early:
                self._publish_scan(t, stamp)
            t_now = np.array([t])
            enc = self.sim.faults.encoders(self.sim.encoders(self.local_step), t_now)[0]
            if not self.holding:
                self.joint_position += enc * cfg.dt_s
            names = self.settings.joint_names
            self._publish(m.joint_state_message(stamp, self.joint_position, enc, names))
            # what no controller reads goes out last, while the controllers work on this step
            for kind in self.late:
                late = self._due_sample(kind, t)
                if late is not None:
                    self._publish_ranges(kind, late, stamp)
            robot = cfg.robot
            v, w = body_twist(
                self.sim.drive.wheel_rad_s[0], robot.wheel_radius_mm, robot.track_width_mm
            )
            self._publish(m.odometry_message(stamp, self.sim.drive.pose[0], v, w))
            if not self.laser_early:
                self._publish_scan(t, stamp)
            self.was_collided = bool(self.sim.collided[0])

    def advance(self) -> None:
        """Advance the physics by one step with the step's answer, else with the PWM
        commands as they are now (a motor driver's latest)."""
        cfg = self.cfg
        with self.answered:
            pwm = (self.pwm if self.step_pwm is None else self.step_pwm).copy()
            delivered = np.array([self.step_pwm is not None or any(self.fresh_pwm)])
        with self.lock:
            self.sim_time_s += cfg.dt_s
            if self.holding and not pwm.any():
                return  # the trial's clock (sample indices, noise counters) starts on the move
            self.holding = False
            t = np.array([self.local_step * cfg.dt_s])
            # the motor driver's command timeout (sim.pwm_timeout_s) and the motor faults
            # are the simulator's own; the docking node's faults set its stop input
            self.sim.motor_stop[0] = self.motor_stop
            self.sim.step(pwm, cfg.dt_s, delivered, t, np.array([self.local_step]))
            if self.sim.collided[0] and not self.was_collided:
                self.collision_pub.publish(Bool(data=True))
            self.local_step += 1

    def spin(self) -> None:
        if not self.settings.lockstep:
            while not rospy.is_shutdown():
                self.step()
                self._pace()
            return
        # lockstep: the thread of each step's second PWM command carries the loop on
        # (_on_pwm); this one only starts it and steps on when a step stays unanswered
        with self.stepping:
            self.emit()
        timeout = self.settings.lockstep_timeout_s
        while not rospy.is_shutdown():
            if self.failure is not None:
                raise self.failure
            self.wake.clear()
            due, self.reset_due = self.reset_due, None
            if due is not None:
                if not self.answer_mode:  # (answers name their step: none can be taken amiss)
                    self._drain()
                self._continue(due, drained=True)
                continue
            with self.answered:
                step, since, answered = self.emitted_step, self.emitted_at, self._answered()
            wait = since + timeout - time.monotonic()
            if answered or wait > 0:  # on its way (or pacing), or not late yet
                self.wake.wait(timeout / 4 if answered else wait)
            else:
                self.unanswered += 1
                rospy.logwarn_throttle(
                    10.0,
                    f"sim_node: lockstep: no PWM pair within {timeout:.3f} s (wall); stepped "
                    f"on with the last one ({self.unanswered} steps so far)",
                )
                self._continue(step)


def main() -> int:
    rospy.init_node("sim_node")
    get = private_getter()
    return run(lambda: SimNode(sim_settings(get), get))


if __name__ == "__main__":
    sys.exit(main())
