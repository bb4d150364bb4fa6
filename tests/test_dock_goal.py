"""The Dock action's goal checks and codes, without ROS."""

from __future__ import annotations

import math
import sys
from types import SimpleNamespace
from typing import Any

import pytest

from nodes.control.docking import Phase
from nodes.control.undock import UndockPhase
from nodes.rosio.dock_goal import (
    UNDOCK_CODES,
    DockCode,
    GoalRefused,
    UndockCode,
    phase_code,
    plan_goal,
)
from nodes.rosio.params import docking_settings
from pipeline.launcher import DEVEL
from tests.test_rosio import getter

BASE = docking_settings(getter({}))


def goal(**fields: Any) -> SimpleNamespace:
    values = dict(
        wall_type="",
        distance_setpoint_mm=0.0,
        front_setpoint_mm=0.0,
        base_speed_rad_s=0.0,
        max_time_s=0.0,
        max_retries=0,
        use_prediction_gate=False,
        free_wall_mm=0.0,
    )
    values.update(fields)
    return SimpleNamespace(**values)


def test_empty_fields_keep_the_params_and_the_gate_is_off_by_default() -> None:
    plan = plan_goal(BASE, goal(), have_model=True)
    assert plan.settings.wall == BASE.wall
    assert plan.settings.distance_setpoint_mm == BASE.distance_setpoint_mm
    assert plan.settings.max_docking_distance_mm == math.inf and not plan.gated
    plan = plan_goal(BASE, goal(wall_type="L", front_setpoint_mm=300.0), have_model=False)
    assert plan.settings.wall == "L" and plan.settings.front_setpoint_mm == 300.0
    assert plan.settings.max_retries == 0
    assert plan_goal(BASE, goal(max_retries=3), have_model=False).settings.max_retries == 3
    with_param = docking_settings(getter({"max_retries": 2}))
    assert plan_goal(with_param, goal(), have_model=False).settings.max_retries == 2
    with pytest.raises(ValueError, match="~max_retries"):
        docking_settings(getter({"max_retries": 11}))


def test_the_gate_uses_free_wall_or_the_param() -> None:
    plan = plan_goal(BASE, goal(use_prediction_gate=True, free_wall_mm=2500.0), True)
    assert plan.gated and plan.settings.max_docking_distance_mm == 2500.0
    plan = plan_goal(BASE, goal(use_prediction_gate=True), True)
    assert plan.settings.max_docking_distance_mm == BASE.max_docking_distance_mm


@pytest.mark.parametrize(
    "fields, culprit",
    [
        ({"wall_type": "U"}, "wall_type 'U'"),
        ({"distance_setpoint_mm": 20.0}, "distance_setpoint_mm 20"),
        ({"distance_setpoint_mm": 150.0}, "below the safe minimum 180 mm"),
        ({"base_speed_rad_s": float("nan")}, "base_speed_rad_s nan"),
        ({"max_time_s": -1.0}, "max_time_s -1"),
        ({"free_wall_mm": -5.0}, "free_wall_mm -5"),
        ({"max_retries": 11}, "max_retries 11: outside [0, 10]"),
        ({"max_retries": -1}, "max_retries -1"),
        ({"use_prediction_gate": True}, "no model loaded"),
    ],
)
def test_bad_goals_are_refused_naming_the_field(fields: dict, culprit: str) -> None:
    with pytest.raises(GoalRefused) as refused:
        plan_goal(BASE, goal(**fields), have_model=False)
    assert refused.value.code == DockCode.INVALID_GOAL and culprit in refused.value.message


def test_every_final_phase_has_its_code() -> None:
    assert phase_code(Phase.DOCKED) == DockCode.NONE
    assert phase_code(Phase.WALL_LOST) == DockCode.WALL_NOT_FOUND
    assert phase_code(Phase.TRACKING_FAULT) == DockCode.TRACKING_FAULT
    finals = [p for p in Phase if p.final]
    assert len({phase_code(p) for p in finals}) == len(finals)


def test_every_end_of_an_undocking_has_its_code() -> None:
    ends = [p for p in UndockPhase if p not in (UndockPhase.IDLE, UndockPhase.UNDOCKING)]
    assert sorted(UNDOCK_CODES) == sorted(ends)
    assert UNDOCK_CODES[UndockPhase.UNDOCKED] == UndockCode.NONE
    assert len(set(UNDOCK_CODES.values())) == len(ends)


def test_the_codes_are_the_generated_action_constants() -> None:
    """scripts/setup.sh generated action/*.action: their constants are the enums'."""
    sys.path.insert(0, str(DEVEL / "lib" / "python3" / "dist-packages"))
    from agv_docking.msg import (  # type: ignore[import-not-found]
        DockGoal,
        DockResult,
        UndockResult,
    )

    for code in DockCode:
        assert getattr(DockResult, code.name) == code.value, code
    for undock_code in UndockCode:
        assert getattr(UndockResult, undock_code.name) == undock_code.value, undock_code
    fields = set(DockGoal.__slots__)
    assert {"wall_type", "max_retries", "use_prediction_gate", "free_wall_mm"} <= fields
