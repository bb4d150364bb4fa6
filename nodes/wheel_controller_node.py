#!/usr/bin/env python3
"""wheel_controller_node: the two wheel speed PIDs (legacy gains) as a ROS 1 node.

Subscribes
  /docking/left_wheel_setpoint, /docking/right_wheel_setpoint  std_msgs/Float64 [rad/s]
  /joint_states  sensor_msgs/JointState  the wheels' speeds [rad/s], by ~joint_names (a
      message without names: velocity[0] left, [1] right)
  /docking/step_setpoints  sensor_msgs/JointState  with ~lockstep only: the docking node's
      setpoints stamped with their step (nodes.common.topics.STEP_SETPOINTS); once one came,
      each is answered from the joint states of its step, and the plain pairs are left alone
  /sim/reset_done  std_msgs/Int64MultiArray  (latched; a simulator's) a new trial: the loops
      start afresh, as the headless engine's at each trial (PIDs, held integrals, what a
      dead-zone search learned: the trial may draw other motors); a robot has none
Publishes
  left_velocity/command, right_velocity/command  std_msgs/Float64  PWM +-1000, computed as
  each pair of setpoints arrives; PWM 0 (at ~rate_hz) while setpoints or joint states are
  older than ~stale_timeout_s, and on shutdown.
  /sim/step_answer  sensor_msgs/JointState  with ~lockstep only: after each computed PWM pair,
      the stamp of the /joint_states it answers and the pair as effort (by ~joint_names)
Params
  ~config (str, "")            YAML overrides of config/agv.yaml (wheels, legacy_wheels)
  ~controller (str, default)   default | legacy: which wheel loops (legacy: no speed filter)
  ~rate_hz (float, 50)         staleness check rate, wall-clock (staleness itself is in ROS
                               time, so sim time under /use_sim_time)
  ~stale_timeout_s (float, 0.2)
  ~lockstep (bool, false; docking.launch: true) in simulation, compute each setpoint pair
                               from the joint states of its step: wait for new ones (at most
                               ~lockstep_timeout_s wall seconds, 0.1); false on a robot
  ~queue_size (int, 0)         0: publish synchronously (lowest latency); N > 0: rospy's
                               queued publishing with N-message queues
  ~cpus (str, "")              CPUs this node runs on ("0", "0,2", "1-3"); "" or "any"
                               leaves it to the OS (docking.launch: 0)
  ~joint_names ([str, str], [vc200/left_wheel_joint, vc200/right_wheel_joint]): left, right
"""

import sys
import threading
from typing import Optional

if __name__ == "__main__":
    from node_entry import fix_path  # type: ignore[import-not-found]

    fix_path(__file__)


import numpy as np
import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header, Int64MultiArray

from nodes.common import topics
from nodes.control.wheels import WheelPair
from nodes.node_entry import (
    every,
    latest_time,
    private_getter,
    publisher,
    run,
    send_last,
    step_dt,
)
from nodes.rosio.convert import joint_pair, wheel_speeds
from nodes.rosio.params import WheelSettings, wheel_settings


class WheelControllerNode:
    """The wheel loops of one robot, built from the parsed params."""

    def __init__(self, settings: WheelSettings) -> None:
        self.settings = settings
        loops = self.settings.config.wheel_loops(self.settings.controller)
        self.wheels = WheelPair(loops, 1)
        self.lock = threading.Lock()
        self.setpoint = np.zeros((1, 2))
        self.setpoint_time: list = [None, None]
        self.pair = [False, False]  # both setpoints of a step arrived
        self.last_compute: Optional[rospy.Time] = None
        self.measured: Optional[np.ndarray] = None
        self.measured_time: Optional[rospy.Time] = None
        self.stopped = False  # shutdown began: only PWM 0 goes out from now on
        self.joint_stamp_ns = -1  # header stamp of the last joint states
        self.used_stamp_ns = -1  # ... of those the last PWM was computed from
        # lockstep: the docking node stamps its setpoints (topics.STEP_SETPOINTS); once a
        # stamped pair came, only those are answered and the plain ones are left alone
        self.stamped = False
        self.joints_in = threading.Condition(self.lock)
        self.left = publisher(topics.LEFT_PWM, Float64, self.settings.queue_size)
        self.right = publisher(topics.RIGHT_PWM, Float64, self.settings.queue_size)
        self.answer = (
            publisher(topics.STEP_ANSWER, JointState, self.settings.queue_size)
            if self.settings.lockstep
            else None
        )
        rospy.Subscriber(topics.LEFT_SETPOINT, Float64, self._on_setpoint, callback_args=0)
        rospy.Subscriber(topics.RIGHT_SETPOINT, Float64, self._on_setpoint, callback_args=1)
        if self.settings.lockstep:
            rospy.Subscriber(topics.STEP_SETPOINTS, JointState, self._on_step_setpoints)
        rospy.Subscriber(topics.JOINT_STATES, JointState, self._on_joints)
        rospy.Subscriber(topics.RESET_DONE, Int64MultiArray, self._on_reset_done)
        rospy.on_shutdown(self.stop)

    def _on_reset_done(self, msg: Int64MultiArray) -> None:
        """A simulator's new trial (each message is one reset): the wheel loops start afresh
        (WheelPair.arm)."""
        with self.lock:
            self.wheels.arm(np.ones(1, dtype=bool))

    def _on_setpoint(self, msg: Float64, wheel: int) -> None:
        if rospy.get_rostime().is_zero():
            return  # under sim time, before the first /clock (see docking_node._on_joints)
        with self.lock:
            if self.stamped:
                return  # the same pair comes stamped (_on_step_setpoints)
            self.setpoint[0, wheel] = msg.data if np.isfinite(msg.data) else 0.0
            now = latest_time(self.measured_time)
            self.setpoint_time[wheel] = now
            self.pair[wheel] = True
            if not all(self.pair):
                return
            self.pair = [False, False]
            if self.settings.lockstep:
                before = self.used_stamp_ns
                self._await_step_joints(before + 1)
                # (the wait lets go of the lock: the step's stamped pair may have come
                # meanwhile, and it answers the step, not this plain pair)
                if self.stamped or self.used_stamp_ns != before:
                    return
                self._answer_step()
            else:
                self.used_stamp_ns = self.joint_stamp_ns
                self._publish(self._compute(now))

    def _on_step_setpoints(self, msg: JointState) -> None:
        """Lockstep: the setpoint pair of the docking node's step stamped ``msg``'s stamp;
        answered from the joint states of that very step."""
        if rospy.get_rostime().is_zero():
            return
        pair = joint_pair(msg, self.settings.joint_names, "velocity")
        if pair is None:
            rospy.logwarn_throttle(
                10.0,
                f"wheel_controller_node: {topics.STEP_SETPOINTS}: no finite setpoint for both "
                "wheels; answering with 0",
            )
            pair = (0.0, 0.0)
        stamp_ns = msg.header.stamp.to_nsec()
        with self.lock:
            self.stamped = True
            if stamp_ns <= self.used_stamp_ns:
                return  # a step answered already (the docking node's watchdog repeats one)
            before = self.used_stamp_ns
            self._await_step_joints(stamp_ns)
            if self.used_stamp_ns != before:
                # answered while this waited (the wait lets go of the lock): a plain pair that
                # waited for the same joint states; a second answer would run the PIDs twice
                return
            self.setpoint[0] = pair
            self.setpoint_time = [msg.header.stamp, msg.header.stamp]
            self._answer_step()

    def _answer_step(self) -> None:
        """Lockstep (lock held): PWM from the latest joint states, sent and answered with
        their stamp (the step whose PWM this is)."""
        now = self.measured_time  # the step's own stamp (see _on_joints)
        self.used_stamp_ns = self.joint_stamp_ns
        pwm = self._compute(now)
        self._publish(pwm)
        if self.answer is not None and now is not None and not self.stopped:
            names = list(self.settings.joint_names)
            self.answer.publish(
                JointState(header=Header(stamp=now), name=names, effort=list(map(float, pwm)))
            )

    def _await_step_joints(self, stamp_ns: int) -> None:
        """Lockstep (called with the lock held): wait (at most ~lockstep_timeout_s wall time)
        for /joint_states stamped ``stamp_ns`` or later, which may still be on its way in its
        own thread, so that the PID sees the step's measured speeds (plain setpoints: each
        pair answers one new /joint_states)."""
        arrived = self.joints_in.wait_for(
            lambda: self.joint_stamp_ns >= stamp_ns, self.settings.lockstep_timeout_s
        )
        if not arrived:
            rospy.logwarn_throttle(
                10.0, "wheel_controller_node: lockstep: setpoints without new joint states"
            )

    def _compute(self, now: rospy.Time) -> np.ndarray:
        """PWM for the latest setpoint pair, or 0 (and a reset) when anything is stale."""
        if not self._fresh(now) or self.measured is None:
            self.wheels.reset(np.ones(1, dtype=bool))
            self.last_compute = None
            return np.zeros(2)
        dt = step_dt(self.last_compute, now, self.settings.rate_hz)
        self.last_compute = now
        return self.wheels.compute_pwm(self.setpoint.copy(), self.measured, dt)[0]

    def _publish(self, pwm: np.ndarray) -> None:
        """Send one PWM pair; called with the lock held, so that nothing computed before
        shutdown can overtake the final PWM 0."""
        if self.stopped:
            return
        self.left.publish(Float64(float(pwm[0])))
        self.right.publish(Float64(float(pwm[1])))

    def _on_joints(self, msg: JointState) -> None:
        speeds = wheel_speeds(msg, self.settings.joint_names)
        if speeds is None:
            return
        with self.lock:
            self.measured = np.array([speeds])
            # lockstep: a step's time is its joint states' stamp, so that every PID step is
            # one simulator step long (this node's clock may already show the next step)
            stamp = msg.header.stamp
            self.measured_time = stamp if self.settings.lockstep else latest_time(stamp)
            self.joint_stamp_ns = msg.header.stamp.to_nsec()
            self.joints_in.notify_all()

    def _fresh(self, now: rospy.Time) -> bool:
        limit = rospy.Duration.from_sec(self.settings.stale_timeout_s)
        stamps = [*self.setpoint_time, self.measured_time]
        return all(s is not None and now - s <= limit for s in stamps)

    def stop(self) -> None:
        """Shutdown hook: PWM 0 on both wheels is the last command this node sends."""
        with self.lock:
            self.stopped = True
        send_last((self.left, self.right), 0.0)

    def spin(self) -> None:
        """PWM is computed as each setpoint pair arrives; this loop only enforces staleness."""

        def check() -> None:
            with self.lock:
                if not self._fresh(latest_time(self.measured_time)):
                    self.wheels.reset(np.ones(1, dtype=bool))
                    self.last_compute = None
                    self._publish(np.zeros(2))

        every(self.settings.rate_hz, check, wall=True)


def main() -> int:
    rospy.init_node("wheel_controller_node")
    return run(lambda: WheelControllerNode(wheel_settings(private_getter())))


if __name__ == "__main__":
    sys.exit(main())
