"""The docking node's ``~dock`` and ``~undock`` actions (actionlib, agv_docking/DockAction
and UndockAction; Python 3.8).

A goal is checked (nodes.rosio.dock_goal), refused when the robot sits docked, then starts a
docking like ``~start`` does, at the next control step. While it runs the server sends
feedback at FEEDBACK_HZ (phase, estimates, prediction, elapsed time); it ends

- SUCCEEDED, error_code 0, when the docking ends docked;
- ABORTED with the code of the final phase (timeout, wall lost, faults, ...), or of the refusal
  (invalid goal, already docked, not enough space, a ~start docking running: busy);
- PREEMPTED, error_code CANCELLED, on a cancel or a new goal (which then starts cleanly): the
  docking is stopped with zero setpoints first, and a preempted goal never reports success.
"""

import math
import time
from typing import Any, Optional, Tuple

import actionlib
import numpy as np
import rospy
from agv_docking.msg import (
    DockAction,
    DockFeedback,
    DockResult,
    UndockAction,
    UndockFeedback,
    UndockResult,
)

from nodes.common import topics
from nodes.control.docking import Phase
from nodes.control.undock import UndockPhase
from nodes.rosio.dock_goal import (
    LIMIT_PARAM,
    UNDOCK_CODES,
    DockCode,
    GoalRefused,
    UndockCode,
    phase_code,
    plan_goal,
)
from nodes.rosio.params import docking_settings

FEEDBACK_HZ = 10.0
FIELD = {name: i for i, name in enumerate(topics.TELEMETRY_FIELDS)}


class _ActionServer:
    """A SimpleActionServer ``name`` of ``action`` on a DockingNode (``node``), started by
    ``start``; each goal runs the subclass's ``_execute`` in the server's thread."""

    def __init__(self, node: Any, name: str, action: Any) -> None:
        self.node = node
        self.server = actionlib.SimpleActionServer(
            name, action, execute_cb=self._execute, auto_start=False
        )

    def start(self) -> None:
        self.server.start()


class DockServer(_ActionServer):
    """``~dock`` on a DockingNode (``node``)."""

    def __init__(self, node: Any) -> None:
        super().__init__(node, "~dock", DockAction)

    def _execute(self, goal: Any) -> None:
        node = self.node
        try:
            base = docking_settings(node.get)
            plan = plan_goal(base, goal, node.prediction.enabled)
        except GoalRefused as refused:
            self._abort(refused.code, refused.message)
            return
        except ValueError as err:  # a bad node param
            self._abort(DockCode.INVALID_GOAL, str(err))
            return
        if node.docked:
            self._abort(DockCode.ALREADY_DOCKED, "already docked: undock first")
            return
        limit = "free_wall_mm" if plan.gated and goal.free_wall_mm > 0 else LIMIT_PARAM
        try:
            node.request_start(plan.settings, limit)
        except GoalRefused as refused:
            self._abort(refused.code, refused.message)
            return
        rospy.loginfo("docking_node: dock goal started (%s)", plan.settings.wall)
        self._follow(plan.max_time_s)

    def _follow(self, max_time_s: float) -> None:
        """Feedback until the docking ends, a preempt, or the goal's time limit."""
        node = self.node
        period = 1.0 / FEEDBACK_HZ
        while not rospy.is_shutdown():
            if self.server.is_preempt_requested():
                node.stop_docking(Phase.CANCELLED)
                result = self._result(DockCode.CANCELLED, "cancelled", Phase.CANCELLED)
                self.server.set_preempted(result, result.message)
                rospy.loginfo("docking_node: dock goal preempted; wheels stopped")
                return
            with node.lock:
                phase = int(node.controller.phase[0])
                active = bool(node.controller.active[0])
            if not active and Phase(phase).final:
                self._finish(phase)
                return
            elapsed = self._elapsed()
            if max_time_s > 0 and elapsed > max_time_s:
                node.stop_docking(Phase.TIMEOUT)
                message = f"max_time_s {max_time_s:g} reached after {elapsed:.1f} s"
                self.server.set_aborted(self._result(DockCode.TIMEOUT, message), message)
                return
            self.server.publish_feedback(self._feedback(phase, elapsed))
            time.sleep(period)
        node.stop_docking(Phase.CANCELLED)
        self._abort(DockCode.CANCELLED, "node shutting down")

    def _finish(self, phase: int) -> None:
        code = phase_code(phase)
        name = Phase(phase).outcome
        if code == DockCode.NONE:
            result = self._result(code, "docked", phase)
            self.server.set_succeeded(result, result.message)
            return
        detail = self.node.last_fault or name
        result = self._result(code, f"docking ended {name}: {detail}", phase)
        self.server.set_aborted(result, result.message)

    def _abort(self, code: int, message: str) -> None:
        rospy.logwarn("docking_node: dock goal refused: %s", message)
        nan = math.nan  # no docking ran: no errors, path or time to report
        result = DockResult(success=False, error_code=int(code), message=message)
        result.phase = Phase(int(self.node.controller.phase[0])).outcome
        result.distance_error_mm = result.angle_error_rad = result.front_error_mm = nan
        result.docking_distance_mm = result.docking_time_s = nan
        self.server.set_aborted(result, message)

    def _elapsed(self) -> float:
        node = self.node
        if node.started_at is None:
            return 0.0
        end = node.ended_at or rospy.get_rostime()
        return max(0.0, (end - node.started_at).to_sec())

    def _row(self) -> Optional[np.ndarray]:
        with self.node.lock:
            row = self.node.last_row
            return None if row is None else row.copy()

    def _feedback(self, phase: int, elapsed: float) -> Any:
        row = self._row()
        low, median, high = self.node.last_prediction
        feedback = DockFeedback(
            phase=Phase(phase).outcome,
            predicted_distance_mm=median,
            predicted_low_mm=low,
            predicted_high_mm=high,
            retries=int(self.node.controller.retries[0]),
            elapsed_s=elapsed,
        )
        feedback.distance_mm, feedback.angle_rad, feedback.front_distance_mm = _estimates(row)
        return feedback

    def _result(self, code: int, message: str, phase: int) -> Any:
        node = self.node
        row = self._row()
        distance, angle, front = _estimates(row)
        targets = node.controller.targets
        is_l = bool(targets.is_l[0]) if targets is not None else False
        setpoint = float(targets.distance_setpoint_mm[0]) if targets is not None else math.nan
        front_setpoint = float(targets.front_setpoint_mm[0]) if targets is not None else math.nan
        return DockResult(
            success=code == DockCode.NONE,
            error_code=int(code),
            message=message,
            phase=Phase(phase).outcome,
            distance_error_mm=distance - setpoint,
            angle_error_rad=angle,
            front_error_mm=front - front_setpoint if is_l else math.nan,
            docking_distance_mm=node.path_mm,
            docking_time_s=self._elapsed(),
            retries=int(node.controller.retries[0]),
        )


def _estimates(row: Optional[np.ndarray]) -> Tuple[float, float, float]:
    """(distance, angle, front distance) of a telemetry row, NaN without one."""
    if row is None:
        return math.nan, math.nan, math.nan
    return (
        float(row[FIELD["distance_mm"]]),
        float(row[FIELD["angle_rad"]]),
        float(row[FIELD["front_distance_mm"]]),
    )


class UndockServer(_ActionServer):
    """``~undock`` on a DockingNode: refused unless docked (or with a staging distance the
    robot cannot reach), then the undocking of nodes.control.undock with feedback; a cancel
    or a new goal stops it with zero setpoints (PREEMPTED)."""

    def __init__(self, node: Any) -> None:
        super().__init__(node, "~undock", UndockAction)

    def _execute(self, goal: Any) -> None:
        node = self.node
        staging = float(goal.staging_distance_mm)
        if not math.isfinite(staging) or staging < 0:
            self._end(UndockCode.INVALID_GOAL, f"staging_distance_mm {staging}: must be >= 0")
            return
        try:
            target = node.request_undock(staging)
        except GoalRefused as refused:
            self._end(refused.code, refused.message)
            return
        period = 1.0 / FEEDBACK_HZ
        while not rospy.is_shutdown():
            if self.server.is_preempt_requested():
                node.stop_undocking(UndockPhase.CANCELLED)
                self._end(UndockCode.CANCELLED, "cancelled", preempted=True)
                return
            with node.lock:
                phase = int(node.undocking.phase[0])
            if phase != UndockPhase.UNDOCKING:
                code = UNDOCK_CODES.get(UndockPhase(phase), UndockCode.FAULT)
                name = UndockPhase(phase).outcome
                self._end(code, name if code == UndockCode.NONE else f"undocking ended {name}")
                return
            distance, angle = self._pose()
            feedback = UndockFeedback(phase="undocking", distance_mm=distance, angle_rad=angle)
            feedback.target_mm, feedback.elapsed_s = target, self._elapsed()
            self.server.publish_feedback(feedback)
            time.sleep(period)
        node.stop_undocking(UndockPhase.CANCELLED)
        self._end(UndockCode.CANCELLED, "node shutting down")

    def _pose(self) -> Tuple[float, float]:
        with self.node.lock:
            und = self.node.undocking
            return float(und.distance_mm[0]), float(und.angle_rad[0])

    def _elapsed(self) -> float:
        started = self.node.undock_started_at
        return 0.0 if started is None else (rospy.get_rostime() - started).to_sec()

    def _end(self, code: int, message: str, preempted: bool = False) -> None:
        distance, angle = self._pose()
        result = UndockResult(success=code == UndockCode.NONE, error_code=int(code))
        result.message, result.distance_mm, result.angle_rad = message, distance, angle
        result.undock_time_s = self._elapsed()
        if preempted:
            self.server.set_preempted(result, message)
        elif code == UndockCode.NONE:
            self.server.set_succeeded(result, message)
        else:
            rospy.logwarn("docking_node: undock goal: %s", message)
            self.server.set_aborted(result, message)
