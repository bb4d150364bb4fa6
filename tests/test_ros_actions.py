"""The docking node's Dock action on a private roscore: success with feedback phases in
order, goals refused with their codes, cancel and preemption (PREEMPTED, PWM 0), a dead wheel
node (ABORTED, tracking fault), and /diagnostics."""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, Dict, List

import pytest

from nodes.common import topics
from nodes.rosio.dock_goal import DockCode, UndockCode
from pipeline.launcher import RosMaster, echo_once
from tests.test_ros_nodes import _pwm_log, _start_loop, _wait_docking, _wait_pwm_zero

pytestmark = pytest.mark.ros

# A client that runs the steps given as JSON on argv and prints one JSON line per goal:
# its final state, result fields and the feedback phases in order. A step is a goal's fields
# plus: "cancel_in" (cancel once that phase is in the feedback), "preempt_with" (a second
# client sends this goal then), "timeout" (seconds to wait for the result).
CLIENT = r"""
import json, sys, time
import actionlib, rospy
from actionlib_msgs.msg import GoalStatus
from agv_docking.msg import DockAction, DockGoal, UndockAction, UndockGoal

STATES = {v: k for k, v in vars(GoalStatus).items() if k.isupper() and isinstance(v, int)}
rospy.init_node("dock_client", anonymous=True)


ACTIONS = {"dock": (DockAction, DockGoal), "undock": (UndockAction, UndockGoal)}
RESULT_FIELDS = ("success", "error_code", "message", "phase", "distance_error_mm",
                 "angle_error_rad", "docking_distance_mm", "docking_time_s", "retries",
                 "distance_mm", "angle_rad", "undock_time_s")


def client(action="dock"):
    c = actionlib.SimpleActionClient("/docking_node/" + action, ACTIONS[action][0])
    assert c.wait_for_server(rospy.Duration(60)), "no action server " + action
    return c


def goal_of(step):
    g = ACTIONS[step.get("action", "dock")][1]()
    for key, value in step.items():
        if hasattr(g, key) and not key.startswith("_"):
            setattr(g, key, value)
    return g


def report(c, phases, name):
    r = c.get_result()
    out = {"name": name, "state": STATES.get(c.get_state(), c.get_state()), "phases": phases}
    if r is not None:
        for key in RESULT_FIELDS:
            if hasattr(r, key):
                out[key] = getattr(r, key)
    print(json.dumps(out), flush=True)


clients = {name: client(name) for name in ACTIONS}
for step in json.loads(sys.argv[1]):
    phases = []

    def feedback(fb, phases=phases):
        if not phases or phases[-1] != fb.phase:
            phases.append(fb.phase)

    first = clients[step.get("action", "dock")]
    first.send_goal(goal_of(step), feedback_cb=feedback)
    deadline = time.monotonic() + step.get("timeout", 120)
    other = None
    while time.monotonic() < deadline and not first.wait_for_result(rospy.Duration(0.05)):
        if step.get("cancel_in") in phases:
            first.cancel_goal()
            step.pop("cancel_in")
        if "preempt_with" in step and step.get("preempt_in") in phases and other is None:
            other = client()
            other_phases = []
            other.send_goal(goal_of(step["preempt_with"]),
                            feedback_cb=lambda fb: other_phases.append(fb.phase))
    report(first, phases, step.get("name", ""))
    if other is not None:
        other.wait_for_result(rospy.Duration(step.get("timeout", 120)))
        report(other, sorted(set(other_phases), key=other_phases.index), "preempting goal")
"""


def _run_client(ros: RosMaster, tmp_path: Path, steps: List[Dict[str, Any]]) -> List[dict]:
    script = tmp_path / "dock_client.py"
    script.write_text(CLIENT)
    done = ros.run([sys.executable, str(script), json.dumps(steps)], timeout_s=400)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]


def _launch(ros: RosMaster, tmp_path: Path) -> Any:
    argv = ["roslaunch", "agv_docking", "docking.launch", "real_time_factor:=3"]
    return ros.start([*argv, "autostart:=false"], tmp_path / "launch.log")


def _in_order(seen: List[str], order: List[str]) -> bool:
    """Each phase of ``seen`` appears in ``order``, and never before an earlier one."""
    ranks = [order.index(p) for p in seen]
    return ranks == sorted(ranks)


def test_dock_and_undock_with_feedback_and_their_refusals(ros: RosMaster, tmp_path: Path) -> None:
    launch = _launch(ros, tmp_path)
    steps = [
        {"name": "bad wall", "wall_type": "U"},
        {"name": "bad setpoint", "distance_setpoint_mm": 20.0},
        {"name": "retries", "max_retries": 11},
        {"name": "gate without a model", "use_prediction_gate": True},
        {"name": "undock, not docked", "action": "undock"},
        {"name": "dock", "wall_type": "straight", "distance_setpoint_mm": 450.0, "max_retries": 2},
        {"name": "again", "wall_type": "straight"},
        {"name": "undock too near", "action": "undock", "staging_distance_mm": 455.0},
        {  # a dock goal while undocking is refused (busy); the undocking goes on
            "name": "undock",
            "action": "undock",
            "preempt_in": "undocking",
            "preempt_with": {"distance_setpoint_mm": 450.0},
        },
        {"name": "undock twice", "action": "undock"},
        {"name": "dock after undocking", "distance_setpoint_mm": 450.0},
    ]
    results = _run_client(ros, tmp_path, steps)
    ros.stop(launch)
    bad_wall, bad_setpoint, retries, gate, not_docked, dock, again = results[:7]
    near, undock, busy, twice, redock = results[7:]
    for refused, culprit in (
        (bad_wall, "wall_type 'U'"),
        (bad_setpoint, "distance_setpoint_mm 20"),
        (retries, "max_retries 11"),
        (gate, "no model loaded"),
    ):
        assert refused["state"] == "ABORTED" and refused["error_code"] == DockCode.INVALID_GOAL
        assert culprit in refused["message"], refused
    assert dock["state"] == "SUCCEEDED" and dock["success"], dock
    assert dock["error_code"] == 0 and dock["phase"] == "docked" and dock["retries"] == 0
    assert abs(dock["distance_error_mm"]) < 10.0 and abs(dock["angle_error_rad"]) < 0.03
    assert dock["docking_distance_mm"] > 100.0 and dock["docking_time_s"] > 1.0
    assert dock["phases"][0] == "approach" and "align" in dock["phases"], dock["phases"]
    assert _in_order(dock["phases"], ["approach", "align", "final", "docked"]), dock["phases"]
    assert again["state"] == "ABORTED" and again["error_code"] == DockCode.ALREADY_DOCKED
    # undocking: refused unless docked, or to a staging distance not beyond the robot
    for refused, code in ((not_docked, UndockCode.NOT_DOCKED), (twice, UndockCode.NOT_DOCKED)):
        assert refused["state"] == "ABORTED" and refused["error_code"] == code, refused
    assert near["error_code"] == UndockCode.INVALID_GOAL and "455" in near["message"], near
    assert undock["state"] == "SUCCEEDED" and undock["success"], undock
    assert abs(undock["distance_mm"] - 750.0) <= 15.0 and abs(undock["angle_rad"]) <= 0.03
    assert undock["phases"] == ["undocking"], undock
    assert busy["state"] == "ABORTED" and busy["error_code"] == DockCode.BUSY, busy
    assert "undocking" in busy["message"], busy
    assert redock["state"] == "SUCCEEDED" and redock["docking_distance_mm"] > 100.0, redock


def test_cancel_and_a_new_goal_preempt_with_wheels_at_zero(ros: RosMaster, tmp_path: Path) -> None:
    launch = _launch(ros, tmp_path)
    pwm = ros.start(["rostopic", "echo", "-p", topics.LEFT_PWM], tmp_path / "pwm.log")
    steps = [
        {"name": "cancelled", "cancel_in": "approach"},
        {
            "name": "preempted",
            "preempt_in": "approach",
            "preempt_with": {"distance_setpoint_mm": 400.0},
        },
    ]
    cancelled, preempted, new = _run_client(ros, tmp_path, steps)
    _wait_pwm_zero([tmp_path / "pwm.log"])
    ros.stop(pwm)
    ros.stop(launch)
    for ended in (cancelled, preempted):
        assert ended["state"] == "PREEMPTED" and not ended["success"], ended
        assert ended["error_code"] == DockCode.CANCELLED and ended["phase"] == "cancelled"
    assert new["state"] == "SUCCEEDED" and new["error_code"] == 0, new
    # each preempt stopped the wheels: after the first docking's PWM, 0 comes back between
    # the goals (not only at the end), and the last goal ends at 0
    values = [v for _, v in _pwm_log(tmp_path / "pwm.log")]
    moving = [i for i, v in enumerate(values) if v != 0.0]
    assert moving and values[-1] == 0.0, values[-20:]
    stops = [i for i in range(moving[0], moving[-1]) if values[i] == 0.0]
    assert stops, "no PWM 0 between the preempted goals and the last one"


def test_a_dead_wheel_node_aborts_the_goal_with_tracking_fault(
    ros: RosMaster, tmp_path: Path
) -> None:
    wheels = _start_loop(ros, tmp_path, autostart=False)
    assert echo_once(ros, topics.PHASE) is not None

    def kill_when_approaching() -> None:
        _wait_docking(ros, 60)
        time.sleep(1.0)
        os.killpg(wheels.pid, signal.SIGKILL)

    thread = threading.Thread(target=kill_when_approaching, daemon=True)
    thread.start()
    (result,) = _run_client(ros, tmp_path, [{"name": "dock", "timeout": 120}])
    thread.join(timeout=60)
    assert result["state"] == "ABORTED" and result["error_code"] == DockCode.TRACKING_FAULT
    assert "tracking_fault" in result["message"], result
    diagnostics = echo_once(ros, "/diagnostics") or ""
    assert "controller" in diagnostics and "tracking_fault" in diagnostics, diagnostics[-2000:]
    assert "range /mega_driver/pololu/scan_2" in diagnostics
