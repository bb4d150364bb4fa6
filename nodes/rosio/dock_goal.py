"""The Dock and Undock actions without ROS: their error codes, a Dock goal checked and turned
into the docking settings it runs with, and the code each final phase reports (pure; the
.action files hold the same codes as constants, and a test keeps them equal)."""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from typing import Any, Dict

from nodes.common.names import WALL_TYPES
from nodes.control.docking import Phase
from nodes.control.undock import UndockPhase
from nodes.rosio.params import MAX_RETRIES, DockingSettings

# the prediction gate's limit as a refusal names it, unless a goal gives free_wall_mm
LIMIT_PARAM = "~max_docking_distance_mm"
# the goal's numbers a goal may set, with the ranges the node's params accept
LIMITS = {
    "distance_setpoint_mm": (50.0, 5000.0),
    "front_setpoint_mm": (50.0, 5000.0),
    "base_speed_rad_s": (0.5, 20.0),
}


class DockCode(enum.IntEnum):
    """``DockResult.error_code``."""

    NONE = 0
    INVALID_GOAL = 1
    ALREADY_DOCKED = 2
    WALL_NOT_FOUND = 3
    NOT_ENOUGH_SPACE = 4
    SENSOR_FAULT = 5
    TRACKING_FAULT = 6
    TIMEOUT = 7
    UNALIGNED = 8
    COLLISION = 9
    CANCELLED = 10
    FAULT = 11
    BUSY = 12


class UndockCode(enum.IntEnum):
    """``UndockResult.error_code``."""

    NONE = 0
    NOT_DOCKED = 1
    INVALID_GOAL = 2
    WALL_LOST = 3
    TIMEOUT = 4
    CANCELLED = 5
    FAULT = 6


UNDOCK_CODES: Dict[UndockPhase, UndockCode] = {
    UndockPhase.UNDOCKED: UndockCode.NONE,
    UndockPhase.WALL_LOST: UndockCode.WALL_LOST,
    UndockPhase.TIMEOUT: UndockCode.TIMEOUT,
    UndockPhase.CANCELLED: UndockCode.CANCELLED,
    UndockPhase.FAULT: UndockCode.FAULT,
}

PHASE_CODES: Dict[Phase, DockCode] = {
    Phase.DOCKED: DockCode.NONE,
    Phase.TIMEOUT: DockCode.TIMEOUT,
    Phase.WALL_LOST: DockCode.WALL_NOT_FOUND,
    Phase.COLLISION: DockCode.COLLISION,
    Phase.CANCELLED: DockCode.CANCELLED,
    Phase.UNALIGNED: DockCode.UNALIGNED,
    Phase.FAULT: DockCode.FAULT,
    Phase.SENSOR_FAULT: DockCode.SENSOR_FAULT,
    Phase.TRACKING_FAULT: DockCode.TRACKING_FAULT,
}


class GoalRefused(Exception):
    """A goal (or a ~start) that cannot run: its code (DockCode, or UndockCode for an
    undocking) and a message naming the culprit."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


@dataclass(frozen=True)
class DockPlan:
    """What a checked goal runs with: the node's settings with the goal's fields applied, the
    time limit (0: none beyond the preset's phase limits) and whether the gate is on."""

    settings: DockingSettings
    max_time_s: float
    gated: bool


def plan_goal(base: DockingSettings, goal: Any, have_model: bool) -> DockPlan:
    """Check a DockGoal (any object with its fields) against the node's ``base`` settings;
    an empty string or 0 keeps the node's param. Raises GoalRefused (INVALID_GOAL)."""
    wall = str(goal.wall_type).strip() or base.wall
    if wall not in WALL_TYPES:
        raise _invalid(f"wall_type {goal.wall_type!r}: not one of {', '.join(WALL_TYPES)}")
    changes: Dict[str, Any] = {"wall": wall}
    for name, (low, high) in LIMITS.items():
        value = _number(goal, name)
        if value != 0.0:
            if not low <= value <= high:
                raise _invalid(f"{name} {value:g}: outside [{low:g}, {high:g}]")
            changes[name] = value
    max_time_s = _number(goal, "max_time_s")
    if max_time_s < 0:
        raise _invalid(f"max_time_s {max_time_s:g}: must be >= 0 (0: no limit)")
    retries = int(goal.max_retries)
    if not 0 <= retries <= MAX_RETRIES:
        raise _invalid(f"max_retries {retries}: outside [0, {MAX_RETRIES}]")
    retries = retries or base.max_retries  # 0: the node's ~max_retries
    free_wall = _number(goal, "free_wall_mm")
    if free_wall < 0:
        raise _invalid(f"free_wall_mm {free_wall:g}: must be >= 0 (0: ~max_docking_distance_mm)")
    gated = bool(goal.use_prediction_gate)
    if gated and not have_model:
        raise _invalid("use_prediction_gate: no model loaded (set ~model_path)")
    if gated:
        changes["max_docking_distance_mm"] = free_wall or base.max_docking_distance_mm
    else:
        changes["max_docking_distance_mm"] = math.inf  # predicted, never refused
    changes["max_retries"] = retries
    settings = dataclasses.replace(base, **changes)
    safety = settings.config.controller(settings.controller).safety
    problem = safety.goal_problem(settings.distance_setpoint_mm, settings.base_speed_rad_s)
    if problem is not None:
        raise _invalid(problem)
    return DockPlan(settings, max_time_s, gated)


def phase_code(phase: int) -> DockCode:
    """The code a docking that ended in ``phase`` reports."""
    return PHASE_CODES.get(Phase(phase), DockCode.FAULT)


def _number(goal: Any, name: str) -> float:
    value = float(getattr(goal, name))
    if not math.isfinite(value):
        raise _invalid(f"{name} {value}: not a finite number")
    return value


def _invalid(message: str) -> GoalRefused:
    return GoalRefused(DockCode.INVALID_GOAL, message)
