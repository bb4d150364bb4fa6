"""The docking node's ``~dock`` action (actionlib, agv_docking/DockAction; Python 3.8).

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
from agv_docking.msg import DockAction, DockFeedback, DockResult

from nodes.common import topics
from nodes.control.docking import Phase
from nodes.rosio.dock_goal import DockCode, GoalRefused, phase_code, plan_goal
from nodes.rosio.params import docking_settings

FEEDBACK_HZ = 10.0
FIELD = {name: i for i, name in enumerate(topics.TELEMETRY_FIELDS)}


class DockServer:
    """``~dock`` on a DockingNode (``node``)."""

    def __init__(self, node: Any) -> None:
        self.node = node
        self.server = actionlib.SimpleActionServer(
            "~dock", DockAction, execute_cb=self._execute, auto_start=False
        )

    def start(self) -> None:
        self.server.start()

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
        limit = "free_wall_mm" if plan.gated and goal.free_wall_mm > 0 else None
        try:
            if limit is None:
                node.request_start(plan.settings)
            else:
                node.request_start(plan.settings, limit)
        except Exception as err:  # StartRefused: its code and message
            code = getattr(err, "code", DockCode.FAULT)
            self._abort(code, getattr(err, "message", str(err)))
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
            if not active and phase >= Phase.DOCKED:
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
            retries=0,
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
            retries=0,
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
