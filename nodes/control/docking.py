"""The docking controller: a batched state machine around the PID cascade.

Cascade (per control step, for each robot):

1. side readings (median-filtered) -> ``angle`` and axle ``distance`` (seed geometry);
2. distance PID: distance error [mm] -> angle setpoint [rad] (positive turns toward the wall);
3. alignment PID: angle error [rad] -> wheel speed difference ``u`` [rad/s];
4. wheel speed setpoints ``left = base - u``, ``right = base + u`` [rad/s] (the wall is on the
   robot's left), allocated so that no wheel drops under the motors' minimum speed.

Phases: ``APPROACH`` (closing in on the distance setpoint), ``ALIGN`` (inside the capture band,
settling on the setpoint and parallel), ``FINAL`` (L corner only: docked on the side wall,
driving on to the front setpoint measured by the forward sensors), ``DOCKED``; failure states
``TIMEOUT`` (per phase), ``WALL_LOST`` (no valid side reading for too long), ``COLLISION``
(reported by the world), ``CANCELLED``, ``UNALIGNED`` (L: the end wall came before the robot
was parallel at the distance setpoint, so it had to stop short of docking; an L docking is
judged where it meets the end wall: one still landing that holds the stop rule's band there
docks; and any docking that ends, its trim at rest included, with its estimate beyond the
stop's docked bands, ``StopRuleConfig.docked_distance_band_mm`` / ``docked_angle_band_rad``),
``FAULT`` (set by a
driver, e.g. the ROS node when wheel speeds stop arriving), ``SENSOR_FAULT`` (a range sensor
silent, or its readings disagree with the wheel odometry) and ``TRACKING_FAULT`` (the wheels do
not follow their setpoints, or the wheel loop's output stopped or froze): see
``nodes.control.monitor``. While a watched reading is late or invalid the wheels are held at 0.
With retries (``DockingTargets.max_retries``, ``RetryConfig``) a recoverable failure or a
corridor exit enters ``BACKOFF`` (reversing to a staging distance) instead, then ``APPROACH``
again, or after the last failure the failure itself.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np

from nodes.common.config import at_least_one, check_fields, non_negative, positive, require
from nodes.common.names import LASER_SOURCES
from nodes.common.topics import FORWARD_CHANNELS as FORWARD
from nodes.common.topics import SIDE_CHANNELS as SIDE
from nodes.common.topics import TELEMETRY_FIELDS
from nodes.control.geometry import SideSensorLayout, distance_at_angle, get_angle
from nodes.control.kinematics import REST_SPEED_RAD_S, body_twist, wheel_difference
from nodes.control.laser import LaserFitConfig
from nodes.control.monitor import FaultMonitor, MonitorConfig, MonitorInputs
from nodes.control.pid import PID, ArrayLike, BoolArray, FloatArray, PIDConfig, clamp, one_step
from nodes.control.sources import FusionConfig, RangeCorrection, ReadingSource
from nodes.control.undock import UndockConfig, Undocking, UndockPhase


class Phase(enum.IntEnum):
    """Docking phase of one robot; values at or above ``DOCKED`` are final."""

    IDLE = 0
    APPROACH = 1
    ALIGN = 2
    FINAL = 3
    DOCKED = 4
    TIMEOUT = 5
    WALL_LOST = 6
    COLLISION = 7
    CANCELLED = 8
    UNALIGNED = 9
    FAULT = 10
    SENSOR_FAULT = 11
    TRACKING_FAULT = 12
    # a retry (RetryConfig): backing off to the staging distance before approaching again, or
    # before reporting the last failure; an active phase although its value is above DOCKED
    # (values are recorded in bags and must not move)
    BACKOFF = 13
    # the heading trimmed at rest after the stop (TrimConfig); active, like BACKOFF
    TRIM = 14

    @property
    def outcome(self) -> str:
        return self.name.lower()

    @property
    def final(self) -> bool:
        return self >= Phase.DOCKED and self not in (Phase.BACKOFF, Phase.TRIM)


def tail_limit_rad(distance_mm: FloatArray, steering: SteeringConfig) -> FloatArray:
    """The largest angle away from the wall [rad, >= 0] that keeps the body's rear wall-side
    corner ``steering.tail_margin_mm`` off the wall at the axle distance ``distance_mm``: that
    corner lies rear * sin(a) + half_width * cos(a) = R sin(a + phi) towards the wall
    (R = hypot(rear, half_width), phi = atan2(half_width, rear)); 0 where even parallel is
    too close, no limit (pi / 2) where no angle brings it there."""
    rear, half = steering.body_rear_mm, steering.body_half_width_mm
    reach = math.hypot(rear, half)
    phi = math.atan2(half, rear)
    room = (np.nan_to_num(distance_mm, nan=np.inf) - steering.tail_margin_mm) / reach
    limit = np.arcsin(np.clip(room, -1.0, 1.0)) - phi
    result: FloatArray = np.where(room >= 1.0, math.pi / 2, np.clip(limit, 0.0, math.pi / 2))
    return result


def is_active(phase: np.ndarray) -> BoolArray:
    """Robots whose phase is a docking's (approach, align, final, backoff, trim)."""
    result: BoolArray = ((phase > _IDLE) & (phase < _DOCKED)) | (phase >= _BACKOFF)
    return result


# Plain ints of the phases used on the hot path (enum attribute access is slow in numpy code).
_IDLE, _APPROACH, _ALIGN, _FINAL, _DOCKED = (
    int(p) for p in (Phase.IDLE, Phase.APPROACH, Phase.ALIGN, Phase.FINAL, Phase.DOCKED)
)
_BACKOFF = int(Phase.BACKOFF)
_TRIM = int(Phase.TRIM)
_TIMEOUT = int(Phase.TIMEOUT)
# the trim's per-robot state (Docking.take keeps it with its robots)
_TRIM_STATE = (
    "trim_rest_s",
    "trim_held_rad",
    "trim_steps",
    "trim_sense",
    "trim_pulses",
    "trim_scale",
    "trim_from_rad",
    "trim_meant_rad",
    "trim_back",
    "trim_stage",
    "trim_turn_rad",
    "trim_sidesteps",
)
# a sidestep's pivots (TrimConfig): the heading each stage 1-4 turns the robot to, per its
# signed pivot angle (trim_turn_rad: > 0 toward the wall), and the wheel driven (0 left, 1
# right; toward the wall, the other one away from it): backward to -phi about the left wheel,
# back to 0 about the right one, forward to +phi about the left, back to 0 about the right;
# stage 0 is the trim to parallel
SIDESTEP_TARGETS = np.array([0.0, -1.0, 0.0, 1.0, 0.0])
SIDESTEP_WHEEL = np.array([0, 1, 0, 1, 0])
# what one pulse may change the trim's turn per step by (x or /), and its bounds (x the config's)
TRIM_LEARN_STEP = 2.0
TRIM_SCALE_LIMITS = (0.25, 4.0)
# the largest distance error one sidestep takes out (its pivots then turn 0.18 rad at a
# 300 mm track), and its pivot's longest pulse (x trim_max_steps: a pivot in one pulse)
SIDESTEP_MAX_MM = 10.0
SIDESTEP_STEPS = 4
# the least share of its alignment PID's output a robot's swings leave it
# (SteeringConfig.align_learn_swings)
ALIGN_GAIN_FLOOR = 0.125
# failures a retry may recover from (a brief wall loss, a sensor fault that clears, the end
# wall met unaligned, a phase timeout); never a collision, a tracking fault or a driver fault
RECOVERABLE = tuple(
    int(p) for p in (Phase.WALL_LOST, Phase.SENSOR_FAULT, Phase.UNALIGNED, Phase.TIMEOUT)
)


def _distance_pid() -> PIDConfig:
    return PIDConfig(0.002, 0.00002, 0.00002, -0.3, 0.3)


def _align_pid() -> PIDConfig:
    return PIDConfig(6.0, 4.0, 0.008, -20.0, 20.0)


def _legacy_align_pid() -> PIDConfig:
    return PIDConfig(3.0, 0.5, 0.008, -20.0, 20.0)


@dataclass(frozen=True)
class EstimatorConfig:
    """The state estimate: angle, distance (and, for L, front distance) predicted from wheel
    odometry each step and pulled toward the median-filtered measurement with time constants
    estimator_time_s (angle), distance_estimator_time_s and front_estimator_time_s; the
    measurement is compared with the estimate measurement_lag_s ago (0.17 s: the 5-sample
    median's delay of 2 samples plus half a sample period at 15 Hz). estimator_time_s 0
    disables it (the controller then uses the measurement directly, as legacy; the front
    distance is then the median-filtered reading less the distance driven in front_lag_s)."""

    median_window: int = at_least_one(5)
    estimator_time_s: float = non_negative(8.0)
    distance_estimator_time_s: float = positive(1.0)
    front_estimator_time_s: float = positive(0.3)
    measurement_lag_s: float = non_negative(0.17)
    front_lag_s: float = non_negative(0.15)
    # Start by averaging: a channel's k-th valid correction has gain max(dt / time, 1 / k), so
    # its first measurement's noise is averaged away instead of decaying with the time constant
    startup_averaging: bool = True
    # The angle learns from the distance too: driving at speed v with heading a, the distance
    # changes at -v sin a, so a distance that keeps disagreeing with its prediction means the
    # angle is off; each step adds -angle_from_distance_gain * dt / v times the distance
    # innovation to the angle [1/s^2]; 0 disables it; only above coupling_min_speed_mm_s
    angle_from_distance_gain: float = non_negative(0.05)
    coupling_min_speed_mm_s: float = positive(30.0)
    # The distance measurement from the mean of both side readings and the estimated angle
    # (its lever is then the sensors' midpoint; the noise of the measured angle stays out),
    # not from the front reading and the measured angle: half the noise variance or less
    pair_distance: bool = True
    # the laser sources (laser, fused; nodes/control/sources.py): no median, and each step
    # the estimate is compared with the scan's own age (held until the next scan, 0 to 0.13 s
    # at 7.66 Hz) plus this lag (the scanner's own delay: 0 for the simulated one, whose
    # scan is taken at one instant); the angle, about five times less noisy than the ToF
    # pair's, is followed faster
    laser_measurement_lag_s: float = non_negative(0.0)
    laser_estimator_time_s: float = positive(2.0)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class SteeringConfig:
    """How the cascade's outputs are shaped on the way in."""

    # Feed-forward of the angle setpoint's rate of change into the wheel speed difference
    # (the turn rate the setpoint asks for, converted with wheel radius and track width).
    setpoint_feedforward: bool = True
    max_feedforward_rate_rad_s: float = positive(0.5)
    # Integrate the distance PID only inside the capture band (ALIGN and FINAL phases), so the
    # long approach at the angle limit cannot wind it up; False integrates always (legacy).
    conditional_integration: bool = True
    # Angle setpoint shaping while approaching: the distance PID output is replaced by the
    # heading that would land the robot on the setpoint line if it turned parallel now
    # (capture_time_s = time constant of that turn), whichever is steeper, within its limits.
    capture_time_s: float = non_negative(1.0)
    capture_band_mm: float = positive(20.0)
    zero_angle_in_band: bool = False
    # Wheel allocation: "shift" keeps the commanded speed difference when the slower wheel
    # would fall below min_wheel_speed_rad_s; "clamp" (legacy) lets the wheel controller raise it.
    allocation: str = "shift"
    min_wheel_speed_rad_s: float = non_negative(2.5)
    # Tail clearance: turning away from the wall swings the body's rear corner on the wall
    # side towards it, so near the wall the angle setpoint away from it is limited to the one
    # that keeps that corner (body_rear_mm behind the axle, body_half_width_mm beside it)
    # tail_margin_mm off the wall; the margin holds what the turn overshoots. 0: no limit
    # (the fixed defaults; ``agv-sim tune`` sets it for a robot whose wheels lag).
    tail_margin_mm: float = non_negative(0.0)
    body_rear_mm: float = positive(300.0)
    body_half_width_mm: float = positive(150.0)
    # Swings learnt: a robot whose angle error in ALIGN or FINAL crosses from beyond
    # +align_swing_rad to beyond -align_swing_rad (or back) this many times halves its
    # alignment PID's output for the rest of the trial (again after as many more, down to
    # ALIGN_GAIN_FLOOR): wheels far slower than the gains were tuned for hold the robot in a
    # limit cycle about the wall's angle that never meets the stop rule (the VC200 spread's
    # draws lagging 3-5 s: +-0.11 rad every 6-7 s until ALIGN timed out). 0: off (the fixed
    # defaults; ``agv-sim tune`` sets it for a robot whose motors are drawn per trial).
    align_learn_swings: int = non_negative(0)
    align_swing_rad: float = positive(0.05)

    def __post_init__(self) -> None:
        require(
            self.allocation in ("shift", "clamp"),
            "allocation",
            f"must be 'shift' or 'clamp', got {self.allocation!r}",
        )
        check_fields(self)


@dataclass(frozen=True)
class StopRuleConfig:
    """When a docking is done: "precise" (the tolerances, held for settle_time_s) or
    "legacy" (|error| < legacy_band_fraction * setpoint and |rear - front| <
    legacy_side_difference_mm). stop_time_s: how long the wheels coast after a stop (the
    yaw and distance they still add count)."""

    stop_rule: str = "precise"
    distance_tolerance_mm: float = positive(2.0)
    angle_tolerance_rad: float = positive(0.012)
    settle_time_s: float = non_negative(0.2)
    legacy_band_fraction: float = positive(0.1)
    legacy_side_difference_mm: float = positive(10.0)
    stop_time_s: float = non_negative(0.08)
    # each wheel's own coast [left, right] s (the command delay and its motor's coasting lag:
    # motors that coast unlike each other turn the robot as they stop); 0: stop_time_s
    wheel_coast_s: Tuple[float, float] = (0.0, 0.0)
    # A landing of fixed length: the side docking ends no earlier than landing_time_s after
    # the capture band was entered (the stop rule must hold then too), so where it ends is
    # set by that entry, which noise hardly moves, not by when noisy readings first settle
    landing_time_s: float = non_negative(6.0)
    # True: in the last settle_time_s before a side docking may end, while it holds the band,
    # steer straight (both wheels at the base speed), so that the wheels turn alike when
    # they are stopped and their coast adds no turn (a robot whose motors lag)
    settle_straight: bool = False
    # A docking ends docked only where its own estimate lies within docked_distance_band_mm
    # of its distance setpoint and docked_angle_band_rad of parallel (0: not judged); beyond
    # either it ends unaligned, which a retry may take up. What the stop rule lets through
    # is far inside; what it catches: an L that meets its end wall in FINAL however far its
    # side drifted (vc200.yaml: one docked 43.6 mm off), and a trim at rest whose last pulse
    # leaves the robot where it lies (one at 0.28 rad)
    # (10 mm: the end-wall band's reach, twice issue 14's 5 mm p95; 0.05 rad, five times its
    # 0.01: the figures of every other shipped profile stay put, their worst docked trial in
    # 1000 per wall 5.7 mm and 0.040 rad)
    docked_distance_band_mm: float = non_negative(10.0)
    docked_angle_band_rad: float = non_negative(0.05)

    def __post_init__(self) -> None:
        require(
            self.stop_rule in ("precise", "legacy"),
            "stop_rule",
            f"must be 'precise' or 'legacy', got {self.stop_rule!r}",
        )
        coast = tuple(self.wheel_coast_s)
        require(
            len(coast) == 2 and all(math.isfinite(c) and c >= 0 for c in coast),
            "wheel_coast_s",
            f"must be [left, right] seconds >= 0, got {self.wheel_coast_s!r}",
        )
        check_fields(self)


@dataclass(frozen=True)
class CornerConfig:
    """The L corner's end wall: stop when the front distance is within the coasting
    distance (measured axle speed * stop.stop_time_s) of the front setpoint; a front
    reading counts only where both forward sensors agree within front_agreement_mm."""

    front_tolerance_mm: float = positive(3.0)
    front_agreement_mm: float = positive(40.0)
    # Where the forward sensors sit (ahead of the axle centre, and to each side of it): a
    # robot turned toward the side wall can have both beams on that wall; a reading that
    # reaches within side_wall_margin_mm of where a beam meets the side wall is not the end
    # wall, and a front estimate without a valid reading for front_stale_s is forgotten
    forward_sensor_x_mm: float = 120.0
    forward_sensor_y_mm: float = non_negative(100.0)
    side_wall_margin_mm: float = non_negative(50.0)
    front_stale_s: float = positive(0.5)
    reject_side_wall: bool = True  # False (legacy): every agreeing pair of readings counts
    # The last run_in_s (at the axle speed, before the coasting distance) drives straight: no
    # steering, so both wheels turn alike when they are stopped and the coast does not turn
    # the robot (a motor lag of 0.25 s turns ~0.005 rad per 0.12 rad/s of difference). 0: off
    run_in_s: float = non_negative(0.3)
    # ... and for aim_at_rest_s before that run-in (at the axle speed) its alignment PID steers
    # the angle the robot will have at rest: its angle plus the turn its wheels still add while
    # they coast to rest after the stop (as the stop rule counts it), which is what the end
    # wall's stop leaves; a robot whose wheels answer late otherwise reaches the stop still
    # turning (the motors the rides identify, 0.16 s behind their commands: L angle p95 0.0109
    # -> 0.0094 rad). Only there: the wheels' speed difference it adds is a yaw-rate feedback,
    # which a late PWM turns into oscillation (loop-latency, L: 211 -> 368 tracking faults in
    # 1000 with it all through FINAL, 211 with it here). 0 (legacy): its angle now
    aim_at_rest_s: float = non_negative(0.5)
    # At the end wall a docking still landing on the side wall (ALIGN) is docked if it holds
    # the stop band there; with the trim at rest on (TrimConfig), which sets the angle
    # afterwards (and with its sidestep the distance), if its distance error is within
    # end_wall_band_mm (0: the stop's distance tolerance), whatever its angle: driving along
    # the wall, a robot whose wheels scatter its heading holds the side distance no closer
    # than a few mm (vc200-identified.yaml: those that settled reach the end wall p95 5.6 mm
    # off), and the stop's 2 mm for 0.2 s left 17 of 1000 L dockings unaligned (2 at 5 mm,
    # none at 10 mm, what one sidestep takes out)
    end_wall_band_mm: float = non_negative(0.0)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class FailureConfig:
    """When a docking gives up: no valid side reading for wall_lost_time_s, or a phase that
    lasts longer than its timeout (with the trim at rest on, a robot in ALIGN at its timeout
    within the stop's docked bands ends its side docking there instead: README "Phases")."""

    wall_lost_time_s: float = positive(0.5)
    approach_timeout_s: float = positive(60.0)
    align_timeout_s: float = positive(30.0)
    final_timeout_s: float = positive(60.0)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class SafetyConfig:
    """The goals a docking accepts. A distance setpoint below the robot's half-width plus a
    margin would drive its body into the wall (legacy robot: 150 mm + 30 mm); a base speed
    must be one the motors can run (they top out at 20 rad/s) and above 0 (the minimum
    wheel speed would silently replace it)."""

    min_distance_setpoint_mm: float = positive(180.0)
    max_base_speed_rad_s: float = positive(20.0)

    def __post_init__(self) -> None:
        check_fields(self)

    def goal_problem(self, distance_setpoint_mm: float, base_speed_rad_s: float) -> Optional[str]:
        """Why a goal is refused (naming the value and the limit), or None."""
        if not (math.isfinite(distance_setpoint_mm) and math.isfinite(base_speed_rad_s)):
            return "distance setpoint and base speed must be finite numbers"
        if distance_setpoint_mm < self.min_distance_setpoint_mm:
            return (
                f"distance setpoint {distance_setpoint_mm:g} mm is below the safe minimum "
                f"{self.min_distance_setpoint_mm:g} mm (half-width plus margin)"
            )
        if not 0.0 < base_speed_rad_s <= self.max_base_speed_rad_s:
            return (
                f"base speed {base_speed_rad_s:g} rad/s is outside (0, "
                f"{self.max_base_speed_rad_s:g}] rad/s"
            )
        return None


@dataclass(frozen=True)
class RetryConfig:
    """Retries (a docking's ``max_retries``, 0 by default): an attempt that fails in a
    recoverable way (``RECOVERABLE``), or leaves the abort corridor, backs the robot off to
    ``retry_staging_offset_mm`` beyond the farther of its distance and the setpoint (the
    undocking law, ``nodes.control.undock``) and approaches again; after the last failure
    the robot backs off too, then reports it. The corridor: in ALIGN, from
    ``retry_corridor_after_s`` on, the distance error within ``retry_corridor_mm`` and the
    angle within ``retry_corridor_rad``; it is left once outside it for
    ``retry_corridor_hold_s``."""

    retry_corridor_mm: float = positive(40.0)
    retry_corridor_rad: float = positive(0.15)
    retry_corridor_after_s: float = non_negative(2.0)
    # a corridor exit counts once the robot has stayed outside this long (0: at once); agv-sim
    # tune sets 1 s for a robot whose wheels scatter its heading, whose ALIGN swings past the
    # 0.15 rad and back (vc200-identified.yaml: 696 of 1000 straight trials backed off)
    retry_corridor_hold_s: float = non_negative(0.0)
    retry_staging_offset_mm: float = positive(100.0)
    # a straight wall's back-off is done at or beyond its staging distance with the angle
    # within this (the approach that follows starts from any heading the capture band takes:
    # one held to the undock's 0.03 rad hunted along the wall on motors off the tuned ones
    # until the wall ended behind the robot, README "Retries")
    retry_staging_angle_rad: float = positive(0.15)
    retry_wait_readings_s: float = positive(2.0)  # backing off, invalid readings for so long

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class TrimConfig:
    """The heading trimmed at rest (off by default; README "Trim at rest"): a docking that
    meets the stop rule with its angle at rest predicted within ``trim_stop_angle_rad``
    (instead of ``stop.angle_tolerance_rad``) stops and enters TRIM. There, once the angle
    estimate has stayed within ``trim_settle_rad`` for ``trim_rest_s`` (the robot at rest: a
    braked wheel can creep on for seconds, and a noisy encoder reads a resting wheel as
    turning now and then), it is judged: within ``trim_tolerance_rad`` the docking is done;
    else a pulse turns the robot toward parallel about one wheel, the other driven forward
    at ``trim_speed_rad_s`` for ``trim_dead_steps`` control steps (those a pulse from rest
    spends before its wheel turns: the command delay and the dead zone) plus round(|angle| /
    ``trim_turn_per_step_rad``) (1 to ``trim_max_steps``; with ``trim_learn`` that turn per
    step rescaled by what each pulse turned, per robot), and it waits for rest again. An L's
    pulse drives its wheel backward where the robot is nearer the end wall than its front
    setpoint. After ``trim_max_pulses`` pulses it is done as it lies (its error reported).
    The pulses' turns scatter (a VC200's shortest pulse turns it about 0.02-0.04 rad, its
    speed noise acting on the wheel loop's brake at the dead zone), so TRIM is a search that
    ends when one lands within the tolerance. A robot whose wheels scatter its heading while
    they are driven (the real VC200's: README "The wheels' scatter") cannot stop within a
    tight angle band while moving; at rest the scatter stops too. ``agv-sim tune`` fits the
    pulses to a profile's motors. At ``trim_timeout_s`` in TRIM a robot whose wheels rest
    between pulses is done as it lies; one still moving ends in TIMEOUT.

    Sidestep (``trim_distance_band_mm`` > 0; 0 off): a docking trimmed parallel whose
    distance estimate is more than that band off its setpoint moves sideways at rest by four
    pivots, each about one wheel (the other driven by the same pulses, judged at rest as
    above, within ``trim_sidestep_tolerance_rad`` of its heading): backward to -phi and back
    to 0, then forward to +phi and back to 0 (toward the wall; the mirror away from it), which
    moves the axle by 2 track (1 - cos phi) sideways and not along the wall, phi for the
    distance error (up to SIDESTEP_MAX_MM); then it is trimmed parallel and judged again,
    at most ``trim_max_sidesteps`` times. A stage that spends ``trim_max_pulses`` pulses ends
    the sidestep (parallel next). None starts after half of ``trim_timeout_s``.

    A trimming robot whose heading gets more than ``trim_abort_rad`` from where its stage
    aims (its pulses turned it the wrong way, or its wheels run on) ends in TRACKING_FAULT:
    its wheels do not do what the pulses ask, and more pulses would spin it."""

    trim_enabled: bool = False
    trim_stop_angle_rad: float = positive(0.03)
    trim_tolerance_rad: float = positive(0.006)
    trim_rest_s: float = positive(1.0)
    trim_settle_rad: float = positive(0.002)
    trim_speed_rad_s: float = positive(2.5)
    trim_turn_per_step_rad: float = positive(0.0158)
    trim_dead_steps: int = non_negative(0)
    trim_max_steps: int = at_least_one(5)
    trim_max_pulses: int = at_least_one(12)
    # each pulse's turn, as the robot comes to rest, rescales its next pulses (a robot whose
    # motors differ from those its pulses were fitted to; useless where a pulse's turn is
    # mostly its wheels' scatter)
    trim_learn: bool = False
    trim_timeout_s: float = positive(60.0)
    trim_distance_band_mm: float = non_negative(0.0)
    trim_sidestep_tolerance_rad: float = positive(0.02)
    trim_max_sidesteps: int = non_negative(2)
    trim_abort_rad: float = positive(0.3)

    def __post_init__(self) -> None:
        check_fields(self)


_PARTS: Dict[str, Any] = {
    "estimator": EstimatorConfig,
    "steering": SteeringConfig,
    "stop": StopRuleConfig,
    "corner": CornerConfig,
    "failure": FailureConfig,
    "safety": SafetyConfig,
    "monitor": MonitorConfig,
    "undock": UndockConfig,
    "retry": RetryConfig,
    "trim": TrimConfig,
}


@dataclass(frozen=True)
class DockingConfig:
    """Every number of the docking controller, by concern; ``legacy_preset`` gives the
    original robot's."""

    distance_pid: PIDConfig = field(default_factory=_distance_pid)
    align_pid: PIDConfig = field(default_factory=_align_pid)
    layout: SideSensorLayout = field(default_factory=SideSensorLayout)
    wheel_radius_mm: float = positive(47.3)
    track_width_mm: float = positive(300.0)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    steering: SteeringConfig = field(default_factory=SteeringConfig)
    stop: StopRuleConfig = field(default_factory=StopRuleConfig)
    corner: CornerConfig = field(default_factory=CornerConfig)
    failure: FailureConfig = field(default_factory=FailureConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    undock: UndockConfig = field(default_factory=UndockConfig)
    retry: RetryConfig = field(default_factory=RetryConfig)
    trim: TrimConfig = field(default_factory=TrimConfig)
    laser: LaserFitConfig = field(default_factory=LaserFitConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    # the range sensors' linear errors taken out of their readings (identity: as read)
    range_correction: RangeCorrection = field(default_factory=RangeCorrection)

    def __post_init__(self) -> None:
        check_fields(self)

    def for_source(self, source: str) -> DockingConfig:
        """This config as a reading source runs it: the laser sources (laser, fused) with
        their measurement lag and angle time constant, and the scan period's watchdog."""
        if source not in LASER_SOURCES:
            return self
        est, monitor = self.estimator, self.monitor
        if est.estimator_time_s > 0:
            est = dataclasses.replace(
                est,
                measurement_lag_s=est.laser_measurement_lag_s,
                estimator_time_s=est.laser_estimator_time_s,
            )
        monitor = dataclasses.replace(monitor, stale_reading_s=monitor.scan_stale_reading_s)
        return dataclasses.replace(self, estimator=est, monitor=monitor)

    def reading_source(self, source: str, n: int) -> ReadingSource:
        """The four channels' source for N robots of this controller."""
        return ReadingSource(
            source,
            n,
            self.estimator.median_window,
            self.layout,
            (self.corner.forward_sensor_x_mm, self.corner.forward_sensor_y_mm),
            self.laser,
            self.fusion,
            self.range_correction,
        )

    def with_values(self, **values: Any) -> DockingConfig:
        """This config with fields replaced by name, wherever they live
        (``with_values(settle_time_s=0.0, distance_pid=...)``)."""
        changes = {k: v for k, v in values.items() if k in _TOP_FIELDS}
        for part, cls in _PARTS.items():
            mine = {k: v for k, v in values.items() if k in cls.__dataclass_fields__}
            if mine:
                changes[part] = dataclasses.replace(getattr(self, part), **mine)
        unknown = sorted(set(values) - _FIELD_NAMES)
        require(not unknown, "controller", f"unknown fields {unknown}")
        return dataclasses.replace(self, **changes)


_TOP_FIELDS = {f for f in DockingConfig.__dataclass_fields__ if f not in _PARTS}
# every name with_values can set: the top-level fields and those of each part
_FIELD_NAMES = _TOP_FIELDS | {f for cls in _PARTS.values() for f in cls.__dataclass_fields__}


def legacy_preset() -> DockingConfig:
    """The original controller: distance PID as its code ran it (0.001/0/0), stop at +-10 %."""
    return DockingConfig().with_values(
        distance_pid=PIDConfig(0.001, 0.0, 0.0, -0.3, 0.3),
        align_pid=_legacy_align_pid(),
        angle_tolerance_rad=0.005,
        landing_time_s=0.0,
        distance_estimator_time_s=2.5,
        startup_averaging=False,
        angle_from_distance_gain=0.0,
        pair_distance=False,
        reject_side_wall=False,
        run_in_s=0.0,
        aim_at_rest_s=0.0,
        stop_rule="legacy",
        docked_distance_band_mm=0.0,  # (the script's band is judged alone)
        docked_angle_band_rad=0.0,
        zero_angle_in_band=True,
        allocation="clamp",
        settle_time_s=0.0,
        capture_time_s=0.0,
        estimator_time_s=0.0,
        setpoint_feedforward=False,
        conditional_integration=False,
    )


PRESETS = {"default": DockingConfig, "legacy": legacy_preset}


def undocking_for(
    config: DockingConfig, n: int, wall_lost_time_s: float, retry: bool = False
) -> Undocking:
    """The undocking law of this controller config (its alignment gains, sensor layout and
    wheels' minimum speed), for N robots; it gives up after ``wall_lost_time_s`` without
    valid side readings. ``retry``: a retry's back-off (its loose robots done anywhere at or
    beyond the staging distance, with the angle within ``retry.retry_staging_angle_rad``)."""
    return Undocking(
        config.undock,
        config.align_pid,
        config.layout,
        n,
        wall_lost_time_s,
        config.steering.min_wheel_speed_rad_s,
        config.retry.retry_staging_angle_rad if retry else 0.0,
    )


@dataclass
class DockingTargets:
    """Per-robot goals of one docking (arrays of shape (N,))."""

    distance_setpoint_mm: FloatArray
    base_speed_rad_s: FloatArray
    is_l: BoolArray
    front_setpoint_mm: FloatArray  # ignored where not is_l
    max_retries: Optional[np.ndarray] = None  # (N,) ints; None: no retries


@dataclass
class Telemetry:
    """What one control step computed, for plots and bags (arrays of shape (N,))."""

    front_mm: FloatArray
    rear_mm: FloatArray
    angle_rad: FloatArray
    distance_mm: FloatArray
    angle_setpoint_rad: FloatArray
    distance_error_mm: FloatArray
    front_distance_mm: FloatArray
    align_output_rad_s: FloatArray

    def rows(self, targets: DockingTargets, phase: np.ndarray) -> FloatArray:
        """The /docking/telemetry rows (N, len(TELEMETRY_FIELDS)) in the layout's field order:
        this step's values with the goals it worked toward and the phase after it. The one
        definition of a telemetry row (the ROS node and the headless recorder both use it)."""
        columns = {
            "front_mm": self.front_mm,
            "rear_mm": self.rear_mm,
            "angle_rad": self.angle_rad,
            "distance_mm": self.distance_mm,
            "angle_setpoint_rad": self.angle_setpoint_rad,
            "distance_setpoint_mm": targets.distance_setpoint_mm,
            "distance_error_mm": self.distance_error_mm,
            "front_distance_mm": self.front_distance_mm,
            "front_setpoint_mm": np.where(targets.is_l, targets.front_setpoint_mm, np.nan),
            "align_output_rad_s": self.align_output_rad_s,
            "phase_code": phase.astype(float),
        }
        result: FloatArray = np.stack([columns[name] for name in TELEMETRY_FIELDS], axis=1)
        return result


def _columns(*columns: np.ndarray) -> np.ndarray:
    """The 1-D arrays side by side, (N, len(columns)): np.stack(columns, axis=1), cheaper."""
    out = np.empty((len(columns[0]), len(columns)), dtype=np.result_type(*columns))
    for i, column in enumerate(columns):
        out[:, i] = column
    return out


HISTORY_STEPS = 16  # first size of the estimate history (0.32 s at 50 Hz); grown on demand


class DockingController:
    """N docking controllers in lockstep."""

    def __init__(self, config: DockingConfig, n: int, sensor: str = "pololu") -> None:
        """``sensor``: the reading source (``nodes.common.names.SOURCES``): the fault
        monitor's tolerance grows with its noise; a laser source runs with its lag, angle
        time constant and watchdog (``DockingConfig.for_source``)."""
        config = config.for_source(sensor)
        self.config = config
        self.n = n
        stop = config.stop
        coast = np.array([c if c > 0 else stop.stop_time_s for c in stop.wheel_coast_s])
        self._wheel_coast = coast  # (stop.wheel_coast_s: [left, right])
        self.distance_pid = PID(config.distance_pid, n)
        self.align_pid = PID(config.align_pid, n)
        # the share of the alignment PID's output each robot keeps, its swings since that was
        # last halved and the side its angle error last swung to (align_learn_swings)
        self.align_gain = np.ones(n)
        self.align_swings = np.zeros(n, dtype=np.int64)
        self.align_side = np.zeros(n)
        self.phase = np.full(n, Phase.IDLE, dtype=np.int64)
        self._active_for: np.ndarray | None = None
        self._active = np.zeros(n, dtype=bool)
        self.phase_time_s = np.zeros(n)
        self.settled_s = np.zeros(n)
        self.invalid_s = np.zeros(n)
        self.estimate = np.full((n, 3), np.nan)  # [angle_rad, distance_mm, front_mm]
        # estimates of the last steps, a ring (grown when measurement_lag_s needs more steps)
        self.history = np.full((HISTORY_STEPS, n, 3), np.nan)
        self.history_pos = 0
        self.correction = np.zeros((n, 3))
        self.samples = np.zeros((n, 3))  # valid corrections of each channel since the start
        self.front_unseen_s = np.zeros(n)  # time since the last valid front reading
        self.last_angle_sp = np.full(n, np.nan)
        self.targets = DockingTargets(np.zeros(n), np.zeros(n), np.zeros(n, bool), np.zeros(n))
        # time limit of each phase (indexed by phase value; none for the others)
        self._phase_limits_s = np.full(len(Phase), np.inf)
        self._phase_limits_s[_APPROACH] = config.failure.approach_timeout_s
        self._phase_limits_s[_ALIGN] = config.failure.align_timeout_s
        self._phase_limits_s[_FINAL] = config.failure.final_timeout_s
        self._gain: Tuple[float, FloatArray] = (np.nan, np.zeros(3))  # (step length, gains)
        # the side sensors' midpoint as a one-sensor layout (the pair's mean reading's lever)
        self._midpoint = dataclasses.replace(
            config.layout, behind_mm=config.layout.behind_mm + 0.5 * config.layout.spacing_mm
        )
        self.monitor = FaultMonitor(
            config.monitor,
            n,
            config.layout,
            config.wheel_radius_mm,
            config.track_width_mm,
            config.steering.min_wheel_speed_rad_s,
            config.estimator.measurement_lag_s,
            sensor,
        )
        self.last_setpoints = np.zeros((n, 2))  # sent last step (the monitor's reference)
        # retries: allowed and used per robot, the phase to report once backed off (IDLE:
        # approach again), and the back-off manoeuvre
        self.max_retries = np.zeros(n, dtype=np.int64)
        self.retries = np.zeros(n, dtype=np.int64)
        self.pending = np.zeros(n, dtype=np.int64)
        self.cause = np.zeros(n, dtype=np.int64)  # the failure that began the back-off
        self.outside_s = np.zeros(n)  # how long it has been outside the corridor
        self.backoff = undocking_for(config, n, config.retry.retry_wait_readings_s, retry=True)
        self._phase_limits_s[_TRIM] = config.trim.trim_timeout_s
        # TRIM: how long each robot has been at rest (its angle within trim_settle_rad of
        # trim_held_rad), the steps left of its pulse, its sense (+1: to a smaller angle),
        # and the pulses it has had
        self.trim_rest_s = np.zeros(n)
        self.trim_held_rad = np.full(n, np.nan)
        self.trim_steps = np.zeros(n, dtype=np.int64)
        self.trim_sense = np.zeros(n)
        self.trim_pulses = np.zeros(n, dtype=np.int64)
        # ... what its pulses turn it, per trim_turn_per_step_rad (learnt from each pulse), the
        # angle its last pulse began at and the turn that pulse was meant to make
        self.trim_scale = np.ones(n)
        self.trim_from_rad = np.full(n, np.nan)
        self.trim_meant_rad = np.zeros(n)
        self.trim_back = np.zeros(n, dtype=bool)  # its pulse drives a wheel backward
        # ... its sidestep: the stage (0: trimming parallel), its pivot angle and how many
        self.trim_stage = np.zeros(n, dtype=np.int64)
        self.trim_turn_rad = np.zeros(n)
        self.trim_sidesteps = np.zeros(n, dtype=np.int64)
        # where a docking that meets the stop rule goes: TRIM, or DOCKED at once
        self._done = _TRIM if config.trim.trim_enabled else _DOCKED

    def start(self, targets: DockingTargets, mask: BoolArray) -> None:
        """Begin docking for the robots in ``mask`` with ``targets``."""
        for name in ("distance_setpoint_mm", "base_speed_rad_s", "is_l", "front_setpoint_mm"):
            getattr(self.targets, name)[mask] = getattr(targets, name)[mask]
        allowed = targets.max_retries if targets.max_retries is not None else 0
        self.max_retries = np.where(mask, allowed, self.max_retries)
        self.retries[mask] = 0
        self.pending[mask] = _IDLE
        self.cause[mask] = _IDLE
        self._attempt(mask)
        self.distance_pid.arm(mask)  # (a retry's approach is no first step)
        self.align_pid.arm(mask)
        self.align_gain[mask] = 1.0  # (a retry keeps what the robot's swings taught)
        self.align_swings[mask] = 0
        self.align_side[mask] = 0.0

    def _attempt(self, mask: BoolArray) -> None:
        """A fresh approach for the robots in ``mask`` (the start, or a retry)."""
        self.distance_pid.reset(mask)
        self.align_pid.reset(mask)
        self._enter(_APPROACH, mask)
        self.invalid_s[mask] = 0.0
        self.estimate[mask] = np.nan
        self.history[:, mask] = np.nan
        self.correction[mask] = 0.0
        self.samples[mask] = 0.0
        self.front_unseen_s[mask] = 0.0
        self.last_angle_sp[mask] = np.nan
        self.monitor.reset(mask)
        self.last_setpoints[mask] = 0.0

    def take(self, index: np.ndarray) -> None:
        """Keep only the robots at ``index`` (in that order); used to drop finished trials."""
        self.distance_pid.take(index)
        self.align_pid.take(index)
        for name in (
            "phase",
            "phase_time_s",
            "settled_s",
            "invalid_s",
            "estimate",
            "last_angle_sp",
            "align_gain",
            "align_swings",
            "align_side",
        ):
            setattr(self, name, getattr(self, name)[index])
        self.history = self.history[:, index]
        self.correction = self.correction[index]
        self.samples = self.samples[index]
        self.front_unseen_s = self.front_unseen_s[index]
        self.monitor.take(index)
        self.last_setpoints = self.last_setpoints[index]
        self.max_retries = self.max_retries[index]
        self.retries = self.retries[index]
        self.pending = self.pending[index]
        self.cause = self.cause[index]
        self.outside_s = self.outside_s[index]
        self.backoff.take(index)
        for name in _TRIM_STATE:
            setattr(self, name, getattr(self, name)[index])
        t = self.targets
        self.targets = DockingTargets(
            t.distance_setpoint_mm[index],
            t.base_speed_rad_s[index],
            t.is_l[index],
            t.front_setpoint_mm[index],
        )
        self.n = len(index)

    def stop(self, phase: Phase, mask: BoolArray) -> None:
        """End docking of the still-active robots in ``mask`` with ``phase`` (e.g. CANCELLED)."""
        self.backoff.stop(UndockPhase.CANCELLED, mask & (self.phase == _BACKOFF))
        self._enter(phase, mask & self.active)

    @property
    def active(self) -> BoolArray:
        """Robots still docking (read-only; cached until the phases change)."""
        if self._active_for is not self.phase:
            self._active = is_active(self.phase)
            self._active_for = self.phase
        return self._active

    @property
    def motor_stop(self) -> BoolArray:
        """Robots whose wheel loop cannot be trusted to stop them (a tracking fault, a
        driver's fault, or a docking held while the wheel loop's PWM is late): the motor
        driver's stop input should be set."""
        failed = (self.phase == Phase.TRACKING_FAULT) | (self.phase == Phase.FAULT)
        result: BoolArray = failed | (self.active & self.monitor.output_hold)
        return result

    def _enter(self, phase: int, mask: BoolArray) -> None:
        if not np.count_nonzero(mask):  # (ndarray.any costs several times more on few robots)
            return
        self.phase = np.where(mask, phase, self.phase)
        self.phase_time_s = np.where(mask, 0.0, self.phase_time_s)
        self.settled_s = np.where(mask, 0.0, self.settled_s)
        if phase == _TRIM:
            self.trim_rest_s[mask] = 0.0
            self.trim_held_rad[mask] = np.nan
            self.trim_steps[mask] = 0
            self.trim_pulses[mask] = 0
            self.trim_scale[mask] = 1.0
            self.trim_from_rad[mask] = np.nan
            self.trim_stage[mask] = 0
            self.trim_turn_rad[mask] = 0.0
            self.trim_sidesteps[mask] = 0

    def step(
        self,
        side_mm: FloatArray,
        forward_mm: FloatArray,
        wheel_rad_s: FloatArray,
        dt_s: ArrayLike,
        inputs: Optional[MonitorInputs] = None,
        reading_age_s: Optional[FloatArray] = None,
    ) -> Tuple[FloatArray, Telemetry]:
        """One control step: (N, 2) side [front, rear] and forward [left, right] readings in mm
        (NaN = no valid reading), (N, 2) measured wheel speeds [left, right] rad/s; with
        ``inputs`` (what arrived, the wheel loop's output) the fault monitor runs too.
        ``reading_age_s`` (N,): how old the readings are (a laser source's scan, held until
        the next one), added to the measurement lag; None: the lag alone.

        Returns the (N, 2) wheel speed setpoints [left, right] rad/s and the telemetry.
        """
        cfg = self.config
        tgt = self.targets
        active = self.active
        front, rear = side_mm[:, 0], side_mm[:, 1]
        valid = np.isfinite(front) & np.isfinite(rear)
        angle = get_angle(rear - front, cfg.layout.spacing_mm)
        distance = distance_at_angle(front, angle, cfg.layout)
        front_distance = self._front_reading(forward_mm, angle, distance)
        speed = self._axle_speed(wheel_rad_s)
        if cfg.estimator.estimator_time_s > 0:
            self._forget_stale_front(np.isfinite(front_distance), dt_s)
            measured = _columns(angle, distance, front_distance)
            ok = _columns(valid, valid, np.isfinite(front_distance))
            est = self._estimate(measured, ok, wheel_rad_s, dt_s, side_mm, reading_age_s)
            angle, distance, front_distance = est[:, 0], est[:, 1], est[:, 2]
        else:
            front_distance = front_distance - speed * cfg.estimator.front_lag_s
        error = distance - tgt.distance_setpoint_mm
        before = self.phase
        hold = self._check_faults(inputs, side_mm, forward_mm, wheel_rad_s, angle, dt_s)
        active = self.active
        backing = self.phase == _BACKOFF
        trimming = self.phase == _TRIM
        docking = active & ~backing & ~trimming
        run = docking & valid & ~hold

        integrate = None
        if cfg.steering.conditional_integration:
            integrate = (self.phase == _ALIGN) | (self.phase == _FINAL)
        angle_sp = self.distance_pid(
            -tgt.distance_setpoint_mm,
            -np.where(valid, distance, 0.0),
            dt_s,
            active=run,
            integrate=integrate,
        )
        angle_sp = self._shape_angle_setpoint(angle_sp, error, speed, run, distance)
        steered = self._steered_angle(angle, valid, wheel_rad_s, front_distance, speed)
        u = self.align_pid(angle_sp, steered, dt_s, active=run)
        if cfg.steering.align_learn_swings:
            u = u * self._learn_swings(angle_sp - steered, run)
        u = u + self._feedforward(angle_sp, run, dt_s)
        u = np.where(self._running_in(front_distance, speed) | self._settling(dt_s), 0.0, u)
        speeds = self._allocate(tgt.base_speed_rad_s, u)

        self._advance(docking, valid, error, angle, front_distance, wheel_rad_s, speed, dt_s)
        if np.count_nonzero(trimming):
            speeds = self._trim(
                trimming, speeds, angle, error, valid, front_distance, wheel_rad_s, dt_s
            )
        moving = self.active & valid & ~hold
        if self.max_retries.any():
            speeds = self._retry(before, error, angle, valid, speeds, side_mm, hold, dt_s)
            moving = self.active & ~hold & (valid | (self.phase == _BACKOFF))
        speeds = np.where(moving[:, None], speeds, 0.0)
        self.last_setpoints = speeds
        telemetry = Telemetry(front, rear, angle, distance, angle_sp, error, front_distance, u)
        return speeds, telemetry

    def _learn_swings(self, error: FloatArray, run: BoolArray) -> FloatArray:
        """SteeringConfig.align_learn_swings: each robot's share of its alignment PID's
        output, halved once its angle ``error`` has swung that many times across
        +-align_swing_rad while steering in ALIGN or FINAL."""
        steering = self.config.steering
        aligning = run & ((self.phase == _ALIGN) | (self.phase == _FINAL))
        beyond = steering.align_swing_rad
        side = np.where(error > beyond, 1.0, np.where(error < -beyond, -1.0, 0.0))
        aligning &= side != 0.0
        swung = aligning & (self.align_side != 0.0) & (side != self.align_side)
        self.align_side = np.where(aligning, side, self.align_side)
        self.align_swings += swung
        learnt = self.align_swings >= steering.align_learn_swings
        self.align_gain = np.where(
            learnt, np.maximum(0.5 * self.align_gain, ALIGN_GAIN_FLOOR), self.align_gain
        )
        self.align_swings[learnt] = 0
        return self.align_gain

    def _retry(
        self,
        before: np.ndarray,
        error: FloatArray,
        angle: FloatArray,
        valid: BoolArray,
        speeds: FloatArray,
        side_mm: FloatArray,
        hold: BoolArray,
        dt_s: ArrayLike,
    ) -> FloatArray:
        """Retries: an attempt that failed this step in a recoverable way, or left the
        corridor, backs off (and approaches again while retries are left); robots backing
        off get the back-off's wheel speeds; a finished back-off starts the next attempt or
        reports the failure it was keeping. Returns the wheel speed setpoints."""
        cfg = self.config.retry
        left = self.retries < self.max_retries
        allowed = self.max_retries > 0
        was_docking = is_active(before) & (before != _BACKOFF)
        failed = was_docking & np.isin(self.phase, RECOVERABLE) & allowed
        outside = (
            (self.phase == _ALIGN)
            & valid
            & (self.phase_time_s >= cfg.retry_corridor_after_s)
            & ((np.abs(error) > cfg.retry_corridor_mm) | (np.abs(angle) > cfg.retry_corridor_rad))
        )
        self.outside_s = np.where(outside, self.outside_s + dt_s, 0.0)
        corridor = outside & left & (self.outside_s >= cfg.retry_corridor_hold_s - 0.5 * dt_s)
        begin = failed | corridor
        if begin.any():
            self.pending = np.where(begin, np.where(left, _IDLE, self.phase), self.pending)
            self.cause = np.where(begin, np.where(failed, self.phase, _IDLE), self.cause)
            estimated = np.where(np.isfinite(self.estimate[:, 1]), self.estimate[:, 1], 0.0)
            farther = np.maximum(estimated, self.targets.distance_setpoint_mm)
            # (an L's back-off keeps the undock's band: it also wins back its run-up to the
            # end wall, and loosened, slow motors' second approaches met that wall)
            loose = ~self.targets.is_l
            self.backoff.start(farther + cfg.retry_staging_offset_mm, begin, loose)
            self.monitor.forgive(begin, dt_s, cfg.retry_wait_readings_s)
            self._enter(_BACKOFF, begin)
        backing = self.phase == _BACKOFF
        if not backing.any():
            return speeds
        held = np.where(hold[:, None], np.nan, side_mm)  # no reversing on a late reading
        reverse = self.backoff.step(np.where(backing[:, None], held, np.nan), one_step(dt_s))
        done = backing & (self.backoff.phase != UndockPhase.UNDOCKING)
        if done.any():
            staged = done & (self.backoff.phase == UndockPhase.UNDOCKED)
            again = staged & (self.pending == _IDLE)
            self.retries = np.where(again, self.retries + 1, self.retries)
            self._attempt(again)
            # a back-off that failed reports what began it (a fault, not the wall it lost
            # because of it), or, after a corridor exit, how it failed itself
            timed_out = self.backoff.phase == UndockPhase.TIMEOUT
            own = np.where(timed_out, _TIMEOUT, int(Phase.WALL_LOST))
            failed_backoff = np.where(self.cause != _IDLE, self.cause, own)
            report = np.where(staged, self.pending, failed_backoff)
            self.phase = np.where(done & ~again, report, self.phase)
        backing = self.phase == _BACKOFF
        result: FloatArray = np.where(backing[:, None], reverse, speeds)
        return result

    def _check_faults(
        self,
        inputs: Optional[MonitorInputs],
        side_mm: FloatArray,
        forward_mm: FloatArray,
        wheel_rad_s: FloatArray,
        angle: FloatArray,
        dt_s: ArrayLike,
    ) -> BoolArray:
        """Run the fault monitor (with ``inputs``): failed robots enter their fault phase;
        returns the robots to hold still this step."""
        if inputs is None:
            return np.zeros(self.n, dtype=bool)
        readings = np.empty((self.n, 4))
        readings[:, FORWARD] = forward_mm
        readings[:, SIDE] = side_mm
        hold, sensor, tracking = self.monitor.step(
            inputs,
            readings,
            wheel_rad_s,
            self.last_setpoints,
            self.active,
            self.targets.is_l,
            angle,
            dt_s,
        )
        self._enter(Phase.SENSOR_FAULT, sensor & self.active)
        self._enter(Phase.TRACKING_FAULT, tracking & self.active)
        return hold

    def _forget_stale_front(self, seen: BoolArray, dt_s: ArrayLike) -> None:
        """Without a valid front reading for corner.front_stale_s the front estimate is
        unknown again (odometry alone would carry an old or wrong reading on for metres)."""
        self.front_unseen_s = np.where(seen, 0.0, self.front_unseen_s + dt_s)
        stale = self.front_unseen_s >= self.config.corner.front_stale_s
        self.estimate[:, 2] = np.where(stale, np.nan, self.estimate[:, 2])
        self.samples[:, 2] = np.where(stale, 0.0, self.samples[:, 2])

    def _grow_history(self, lag: int) -> None:
        """Grow the estimate history to reach ``lag`` steps back (a long measurement lag or
        a slow loop); the older entries it never held are unknown (NaN)."""
        size = len(self.history)
        oldest_first = np.roll(self.history, -(self.history_pos + 1), axis=0)
        grown = np.full((lag + 1, *self.history.shape[1:]), np.nan)
        grown[-size:] = oldest_first
        self.history, self.history_pos = grown, lag

    def _estimate(
        self,
        measured: FloatArray,
        valid: BoolArray,
        wheel_rad_s: FloatArray,
        dt_s: ArrayLike,
        side_mm: FloatArray,
        age_s: Optional[FloatArray] = None,
    ) -> FloatArray:
        """Odometry-aided estimate (N, 3) of [angle, distance, front distance].

        Each channel is predicted from the wheel speeds every step and pulled toward its
        measurement (where ``valid``), which is compared with the estimate of
        ``measurement_lag_s`` ago because the median filter and the sensor rate delay it.
        A channel starts from its first valid measurement.
        """
        cfg = self.config
        est = self.estimate
        np.copyto(est, measured, where=~np.isfinite(est) & valid)
        dt_s = one_step(dt_s)
        lag = int(round(cfg.estimator.measurement_lag_s / dt_s))
        # readings of a given age reach further back (half the first history's size; one
        # older than that is stale, and the monitor holds the wheels)
        reach = lag if age_s is None else lag + HISTORY_STEPS // 2
        if reach >= len(self.history):
            self._grow_history(reach)
        if age_s is None:
            past = self.history[(self.history_pos - lag) % len(self.history)]
        else:
            lags = np.rint((cfg.estimator.measurement_lag_s + age_s) / dt_s).astype(np.int64)
            lags = np.minimum(lags, len(self.history) - 1)
            past = self.history[(self.history_pos - lags) % len(self.history), np.arange(self.n)]
        past = np.where(np.isfinite(past), past + self.correction, est)
        rates = cfg.estimator
        if rates.pair_distance:
            angle_then = np.where(np.isfinite(past[:, 0]), past[:, 0], measured[:, 0])
            mean_side = 0.5 * (side_mm[:, 0] + side_mm[:, 1])
            measured[:, 1] = distance_at_angle(mean_side, angle_then, self._midpoint)
        if self._gain[0] != dt_s:  # steps of one length in a run: compute the gains once
            times = np.array(
                [
                    rates.estimator_time_s,
                    rates.distance_estimator_time_s,
                    rates.front_estimator_time_s,
                ]
            )
            self._gain = (dt_s, np.minimum(dt_s / times, 1.0))
        gain = self._gain[1]
        ok = valid & np.isfinite(est)
        if rates.startup_averaging:
            self.samples += ok
            gain = np.maximum(gain, 1.0 / np.maximum(self.samples, 1.0))
        innovation = np.where(ok, measured - past, 0.0)
        delta = gain * innovation
        speed, yaw_rate = body_twist(wheel_rad_s, cfg.wheel_radius_mm, cfg.track_width_mm)
        if rates.angle_from_distance_gain > 0:
            fast = speed > rates.coupling_min_speed_mm_s
            rate = rates.angle_from_distance_gain * dt_s / np.maximum(speed, 1.0)
            delta[:, 0] -= np.where(fast & ok[:, 0], rate * innovation[:, 1], 0.0)
        est += delta
        self.correction += delta
        result = est.copy()
        est[:, 0] += yaw_rate * dt_s
        est[:, 1] -= speed * np.sin(est[:, 0]) * dt_s
        est[:, 2] -= speed * np.cos(est[:, 0]) * dt_s
        self.history_pos = (self.history_pos + 1) % len(self.history)
        # stored without the corrections so far: every later correction shifts the whole
        # history alike, so a stored value plus the correction total is its corrected value
        self.history[self.history_pos] = est - self.correction
        return result

    def _steered_angle(
        self,
        angle: FloatArray,
        valid: BoolArray,
        wheel_rad_s: FloatArray,
        front: FloatArray,
        speed_mm_s: FloatArray,
    ) -> FloatArray:
        """The angle the alignment PID steers (0 without valid readings): for an L in FINAL
        within ``corner.aim_at_rest_s`` before its run-in, the angle at rest (plus
        ``_coast_turn``)."""
        seen = np.where(valid, angle, 0.0)
        corner = self.config.corner
        if corner.aim_at_rest_s <= 0:
            return seen
        near = self._near_front(front, speed_mm_s, corner.run_in_s + corner.aim_at_rest_s)
        if not np.count_nonzero(near):  # (most steps: no robot near its stop)
            return seen
        result: FloatArray = np.where(near, seen + self._coast_turn(wheel_rad_s), seen)
        return result

    def _feedforward(self, angle_sp: FloatArray, run: BoolArray, dt_s: ArrayLike) -> FloatArray:
        cfg = self.config
        if not cfg.steering.setpoint_feedforward:
            return np.zeros_like(angle_sp)
        rate = np.where(
            np.isfinite(self.last_angle_sp), (angle_sp - self.last_angle_sp) / dt_s, 0.0
        )
        limit = cfg.steering.max_feedforward_rate_rad_s
        rate = clamp(rate, -limit, limit)
        self.last_angle_sp = np.where(run, angle_sp, np.nan)
        wheel_diff = wheel_difference(rate, cfg.wheel_radius_mm, cfg.track_width_mm)
        result: FloatArray = np.where(run, 0.5 * wheel_diff, 0.0)
        return result

    def _shape_angle_setpoint(
        self,
        angle_sp: FloatArray,
        error: FloatArray,
        speed_mm_s: FloatArray,
        run: BoolArray,
        distance_mm: FloatArray,
    ) -> FloatArray:
        cfg = self.config
        if cfg.steering.zero_angle_in_band:
            in_band = self._in_band(error, np.zeros_like(error))
            angle_sp = np.where(in_band, 0.0, angle_sp)
        if cfg.steering.capture_time_s > 0:
            speed = np.maximum(speed_mm_s, 1.0)
            capture = np.arctan(error / (speed * cfg.steering.capture_time_s))
            limit = cfg.distance_pid.output_max
            capture = clamp(capture, -limit, limit)
            steeper = np.abs(capture) > np.abs(angle_sp)
            angle_sp = np.where(steeper & run, capture, angle_sp)
        if cfg.steering.tail_margin_mm > 0:
            away = tail_limit_rad(distance_mm, cfg.steering)
            angle_sp = np.where(run, np.maximum(angle_sp, -away), angle_sp)
        return angle_sp

    def _axle_speed(self, wheel_rad_s: FloatArray) -> FloatArray:
        cfg = self.config
        return body_twist(wheel_rad_s, cfg.wheel_radius_mm, cfg.track_width_mm)[0]

    def _running_in(self, front: FloatArray, speed_mm_s: FloatArray) -> BoolArray:
        """L robots in FINAL within ``corner.run_in_s`` (plus the coast) of the front setpoint."""
        if self.config.corner.run_in_s <= 0:
            return np.zeros(len(front), dtype=bool)
        return self._near_front(front, speed_mm_s, self.config.corner.run_in_s)

    def _near_front(self, front: FloatArray, speed_mm_s: FloatArray, ahead_s: float) -> BoolArray:
        """L robots in FINAL within ``ahead_s`` plus the stop's coast (at the axle speed) of
        the front setpoint."""
        reach = np.abs(speed_mm_s) * (ahead_s + self.config.stop.stop_time_s)
        result: BoolArray = (
            (self.phase == _FINAL)
            & np.isfinite(front)
            & (front - self.targets.front_setpoint_mm <= reach)
        )
        return result

    def _settling(self, dt_s: ArrayLike) -> BoolArray:
        """Side dockings in the band whose step ends within ``stop.settle_time_s`` of when
        they may end (``stop.settle_straight``; off: none)."""
        stop = self.config.stop
        if not stop.settle_straight:
            return np.zeros(len(self.phase), dtype=bool)
        side = self.phase == _ALIGN
        if stop.landing_time_s <= 0:
            side = side | (self.phase == _APPROACH)
        near_end = self.phase_time_s + 1.5 * dt_s >= stop.landing_time_s - stop.settle_time_s
        result: BoolArray = side & near_end & (self.settled_s > 0)
        return result

    def _allocate(self, base: FloatArray, u: FloatArray) -> FloatArray:
        left, right = base - u, base + u
        if self.config.steering.allocation == "shift":
            lift = np.maximum(
                self.config.steering.min_wheel_speed_rad_s - np.minimum(left, right), 0.0
            )
            left, right = left + lift, right + lift
        return _columns(left, right)

    def _front_reading(
        self, forward_mm: FloatArray, angle: FloatArray, distance: FloatArray
    ) -> FloatArray:
        """Distance of the forward sensors from the end wall along the side wall.

        The mean of both forward readings when they agree within ``front_agreement_mm`` and
        neither can be the side wall (``_side_wall_hit``); NaN otherwise.
        """
        cfg = self.config
        left, right = forward_mm[:, 0], forward_mm[:, 1]
        agree = np.abs(left - right) <= cfg.corner.front_agreement_mm  # False where either is NaN
        angle = np.where(np.isfinite(angle), angle, 0.0)
        if cfg.corner.reject_side_wall:
            agree &= ~self._side_wall_hit(forward_mm, angle, distance)
        raw = np.where(agree, 0.5 * (left + right), np.nan)
        result: FloatArray = raw * np.cos(angle)
        return result

    def _side_wall_hit(
        self, forward_mm: FloatArray, angle: FloatArray, distance: FloatArray
    ) -> BoolArray:
        """Robots whose forward readings may be the side wall: turned toward it (angle > 0),
        a beam meets it at (sensor's distance from it) / sin(angle), and a reading reaches
        that range less the margin. Without a valid side distance any angled reading may be."""
        corner = self.config.corner
        sin, cos = np.sin(angle), np.cos(angle)
        toward = sin > 1e-6
        ahead = distance - corner.forward_sensor_x_mm * sin  # beams start ahead of the axle
        per_sin = 1.0 / np.where(toward, sin, 1.0)
        hit = np.zeros(len(angle), dtype=bool)
        for column, side in ((0, 1.0), (1, -1.0)):  # left beam nearer the wall
            reach = (ahead - side * corner.forward_sensor_y_mm * cos) * per_sin
            reach = np.where(np.isfinite(distance), reach, 0.0)
            hit |= toward & (forward_mm[:, column] >= reach - corner.side_wall_margin_mm)
        return hit

    def _coast_turn(self, wheel_rad_s: FloatArray) -> FloatArray:
        """Yaw change while the wheels coast to rest after a stop: each wheel runs on for its
        coast time (stop.wheel_coast_s, stop_time_s where that is 0) at its speed."""
        cfg = self.config
        run_on = wheel_rad_s * self._wheel_coast  # (rad: each wheel's turn after the stop)
        result: FloatArray = body_twist(run_on, cfg.wheel_radius_mm, cfg.track_width_mm)[1]
        return result

    def _in_band(self, error: FloatArray, angle: FloatArray) -> BoolArray:
        cfg, tgt = self.config, self.targets
        if cfg.stop.stop_rule == "legacy":
            side_diff = cfg.layout.spacing_mm * np.tan(angle)
            result: BoolArray = (
                np.abs(error) < cfg.stop.legacy_band_fraction * tgt.distance_setpoint_mm
            ) & (np.abs(side_diff) < cfg.stop.legacy_side_difference_mm)
            return result
        trim = cfg.trim
        tolerance = trim.trim_stop_angle_rad if trim.trim_enabled else cfg.stop.angle_tolerance_rad
        within: BoolArray = (np.abs(error) <= cfg.stop.distance_tolerance_mm) & (
            np.abs(angle) <= tolerance
        )
        return within

    def _trim(
        self,
        trimming: BoolArray,
        speeds: FloatArray,
        angle: FloatArray,
        error: FloatArray,
        valid: BoolArray,
        front_mm: FloatArray,
        wheel_rad_s: FloatArray,
        dt_s: ArrayLike,
    ) -> FloatArray:
        """TRIM (TrimConfig): the wheel setpoints of the trimming robots (a pulse's, or 0),
        their pulses begun, their sidesteps' stages and their dockings ended; the others'
        ``speeds`` as they are."""
        cfg = self.config.trim
        spare = 0.5 * dt_s
        self.phase_time_s = np.where(trimming, self.phase_time_s + dt_s, self.phase_time_s)
        pulsing = trimming & (self.trim_steps > 0)
        held = np.abs(angle - self.trim_held_rad) <= cfg.trim_settle_rad  # (NaN: not held)
        resting = trimming & ~pulsing & valid & held
        self.trim_rest_s = np.where(resting, self.trim_rest_s + dt_s, 0.0)
        self.trim_held_rad = np.where(trimming & ~resting, angle, self.trim_held_rad)
        judged = resting & (self.trim_rest_s >= cfg.trim_rest_s - spare)
        stepping = self.trim_stage > 0
        off = angle - SIDESTEP_TARGETS[self.trim_stage] * self.trim_turn_rad
        self._enter(Phase.TRACKING_FAULT, trimming & valid & (np.abs(off) > cfg.trim_abort_rad))
        judged &= self.phase == _TRIM
        # (a pivot within its tolerance, or a quarter of its angle where that is less)
        pivot = np.minimum(cfg.trim_sidestep_tolerance_rad, 0.25 * np.abs(self.trim_turn_rad))
        tolerance = np.where(stepping, pivot, cfg.trim_tolerance_rad)
        reached = judged & (np.abs(off) <= tolerance)
        spent = judged & ~reached & (self.trim_pulses >= cfg.trim_max_pulses)
        changed = self._sidestep(reached & ~stepping, reached & stepping, spent & stepping, error)
        aligned = reached & ~stepping & ~changed
        spent = spent & ~stepping
        # at the timeout a robot at rest between pulses is done as it lies (one still moving
        # times out below)
        still = np.abs(wheel_rad_s).max(axis=1) < REST_SPEED_RAD_S
        late = trimming & ~pulsing & still & (self.phase_time_s >= cfg.trim_timeout_s - spare)
        spent = spent | late
        self._dock(aligned | spent, error, angle)
        # (a robot whose sidestep changed its stage is judged against its next heading at
        # the next step, still at rest)
        begin = judged & ~reached & ~spent & ~changed
        if cfg.trim_learn:
            self._learn_pulse(begin, angle)
        per_step = cfg.trim_turn_per_step_rad * self.trim_scale
        longest = np.where(stepping, SIDESTEP_STEPS * cfg.trim_max_steps, cfg.trim_max_steps)
        steps = np.clip(np.rint(np.abs(off) / per_step).astype(np.int64), 1, longest)
        self.trim_steps = np.where(begin, cfg.trim_dead_steps + steps, self.trim_steps)
        self.trim_sense = np.where(begin, np.sign(off), self.trim_sense)
        self.trim_from_rad = np.where(begin, angle, self.trim_from_rad)
        self.trim_meant_rad = np.where(begin, steps * per_step, self.trim_meant_rad)
        # an L's pulse drives its wheel backward where the robot is nearer the end wall than
        # its front setpoint (the other wheel: the same turn), so the trim does not creep
        # into that wall; else forward, where the axle moves along the wall; a sidestep's as
        # its stage says: its pivot's wheel, forward or backward for the turn's sense (a
        # correction turns about the same wheel)
        back = self.targets.is_l & (front_mm < self.targets.front_setpoint_mm)
        wheel = SIDESTEP_WHEEL[self.trim_stage]
        wheel = np.where(self.trim_turn_rad > 0, wheel, 1 - wheel)
        back = np.where(stepping, (np.sign(off) > 0) != (wheel == 0), back)
        self.trim_back = np.where(begin, back, self.trim_back)
        self.trim_pulses = self.trim_pulses + begin
        self.trim_rest_s = np.where(begin, 0.0, self.trim_rest_s)
        self.trim_held_rad = np.where(begin, np.nan, self.trim_held_rad)
        pulse = trimming & (self.trim_steps > 0) & (self.phase == _TRIM)
        self.trim_steps = np.where(pulse, self.trim_steps - 1, self.trim_steps)
        # a smaller angle: one wheel forward about the other (the angle to the wall grows as
        # the right wheel outruns the left one), the left one for a positive angle; the axle
        # then moves along the heading, not toward the wall
        driven = np.where((self.trim_sense > 0) != self.trim_back, 0, 1)
        trimmed = np.zeros((self.n, 2))
        trimmed[np.arange(self.n), driven] = (
            np.where(self.trim_back, -1.0, 1.0) * cfg.trim_speed_rad_s
        )
        trimmed = np.where(pulse[:, None], trimmed, 0.0)
        self._check_timeouts()
        result: FloatArray = np.where(trimming[:, None], trimmed, speeds)
        return result

    def _sidestep(
        self, parallel: BoolArray, reached: BoolArray, spent: BoolArray, error: FloatArray
    ) -> BoolArray:
        """A sidestep's stages (TrimConfig): a robot trimmed ``parallel`` whose distance
        ``error`` is beyond the band begins one (stage 1; its pivot angle for that error);
        one that ``reached`` its stage's heading goes on to the next (after stage 4, 0: trimmed
        parallel again); one whose stage ``spent`` its pulses ends it (stage 0). Its pulses
        are counted afresh. Returns the robots whose stage changed."""
        cfg = self.config.trim
        if cfg.trim_distance_band_mm <= 0:
            return np.zeros(self.n, dtype=bool)
        begin = (
            parallel
            & (np.abs(error) > cfg.trim_distance_band_mm)
            & (self.trim_sidesteps < cfg.trim_max_sidesteps)
            & (self.phase_time_s < 0.5 * cfg.trim_timeout_s)
        )
        # four pivots of phi about the wheels 'track' apart move the axle 2 track (1 - cos phi)
        # sideways and, the backward S undone by the forward one, not along the wall; toward
        # the wall (> 0) where it is too far from it (error > 0)
        shift = np.minimum(np.abs(error), SIDESTEP_MAX_MM) / (2.0 * self.config.track_width_mm)
        turn = np.sign(error) * np.arccos(np.clip(1.0 - shift, -1.0, 1.0))
        self.trim_turn_rad = np.where(begin, turn, self.trim_turn_rad)
        self.trim_sidesteps = self.trim_sidesteps + begin
        stage = np.where(reached, (self.trim_stage + 1) % len(SIDESTEP_TARGETS), self.trim_stage)
        stage = np.where(spent, 0, stage)
        self.trim_stage = np.where(begin, 1, stage)
        changed: BoolArray = begin | reached | spent
        self.trim_pulses = np.where(changed, 0, self.trim_pulses)
        return changed

    def _learn_pulse(self, judged: BoolArray, angle: FloatArray) -> None:
        """After a pulse, at rest again: the robots in ``judged`` scale what their next
        pulses turn them per step by what this one turned against what it was meant to (at
        most a factor of TRIM_LEARN_STEP each time, within TRIM_SCALE_LIMITS); a pulse that
        turned it the wrong way or not at all halves it (the next is longer)."""
        after = judged & np.isfinite(self.trim_from_rad)
        if not np.count_nonzero(after):
            return
        turned = self.trim_sense * (self.trim_from_rad - angle)
        ratio = np.clip(turned / self.trim_meant_rad, 1.0 / TRIM_LEARN_STEP, TRIM_LEARN_STEP)
        scaled = np.clip(self.trim_scale * ratio, *TRIM_SCALE_LIMITS)
        self.trim_scale = np.where(after, scaled, self.trim_scale)

    def _advance(
        self,
        active: BoolArray,
        valid: BoolArray,
        error: FloatArray,
        angle: FloatArray,
        front: FloatArray,
        wheel_rad_s: FloatArray,
        speed_mm_s: FloatArray,
        dt_s: ArrayLike,
    ) -> None:
        cfg, tgt = self.config, self.targets
        self.phase_time_s = np.where(active, self.phase_time_s + dt_s, self.phase_time_s)
        self.invalid_s = np.where(active & ~valid, self.invalid_s + dt_s, 0.0)
        self._enter(Phase.WALL_LOST, active & (self.invalid_s >= cfg.failure.wall_lost_time_s))
        ok = self.active & valid
        # the band is judged on the angle the robot will have at rest; the legacy script
        # judged its readings as they were (|rear - front| now)
        legacy = cfg.stop.stop_rule == "legacy"
        at_rest = angle if legacy else angle + self._coast_turn(wheel_rad_s)
        in_tol = ok & self._in_band(error, at_rest)
        self.settled_s = np.where(in_tol, self.settled_s + dt_s, 0.0)
        # times are sums of step lengths: compared with half a step to spare, so steps that
        # differ in the last bits (a ROS clock's nanoseconds) end them on the same step
        spare = 0.5 * dt_s
        settled = in_tol & (self.settled_s >= cfg.stop.settle_time_s - spare)

        phase = self.phase
        approach = ok & (phase == _APPROACH)
        self._enter(_ALIGN, approach & (np.abs(error) <= cfg.steering.capture_band_mm))
        phase = self.phase
        done_side = settled & ((phase == _ALIGN) | (phase == _APPROACH))
        if cfg.stop.landing_time_s > 0:
            landed = (phase == _ALIGN) & (self.phase_time_s >= cfg.stop.landing_time_s - spare)
            done_side = done_side & landed
        if cfg.trim.trim_enabled:
            done_side |= self._late_landing(ok & (phase == _ALIGN), error, at_rest)
        self._end_side(done_side & ~tgt.is_l, error, at_rest)
        self._enter(_FINAL, done_side & tgt.is_l)

        coast = speed_mm_s * cfg.stop.stop_time_s
        at_front = (
            ok
            & tgt.is_l
            & np.isfinite(front)
            & (front - tgt.front_setpoint_mm <= coast + 0.5 * cfg.corner.front_tolerance_mm)
        )
        phase = self.phase
        # at the end wall a side docking is over: docked if it settled on the side wall, or
        # if it is still landing but holds the band now (the landing's length is what makes a
        # straight docking's end predictable; an L's end is the end wall)
        landed_here = in_tol
        if cfg.trim.trim_enabled:  # (the trim sets the angle: the distance alone is judged)
            band = cfg.corner.end_wall_band_mm or cfg.stop.distance_tolerance_mm
            if cfg.trim.trim_distance_band_mm > 0:  # (... and its sidesteps what they reach)
                band += cfg.trim.trim_max_sidesteps * SIDESTEP_MAX_MM
            landed_here = ok & (np.abs(error) <= band)
        ended = at_front & ((phase == _FINAL) | ((phase == _ALIGN) & landed_here))
        self._end_side(ended, error, at_rest)
        phase = self.phase
        self._enter(Phase.UNALIGNED, at_front & ((phase == _APPROACH) | (phase == _ALIGN)))
        self._check_timeouts()

    def _late_landing(self, aligning: BoolArray, error: FloatArray, angle: FloatArray) -> BoolArray:
        """The ``aligning`` robots at ALIGN's timeout whose distance ``error`` and ``angle``
        at rest lie within the stop's docked bands: their side docking ends there, trimmed at
        rest (a robot whose wheels settle slower than the stop band asks is near its setpoint
        but never within 2 mm and the angle band at once)."""
        late = aligning & (self.phase_time_s > self._phase_limits_s[_ALIGN])
        result: BoolArray = late & ~self._beyond_docked_bands(error, angle)
        return result

    def _end_side(self, mask: BoolArray, error: FloatArray, angle: FloatArray) -> None:
        """The side docking of the robots in ``mask`` is over: they trim at rest
        (TrimConfig), or are done (``_dock``)."""
        if self._done == _TRIM:
            self._enter(_TRIM, mask)
        else:
            self._dock(mask, error, angle)

    def _dock(self, mask: BoolArray, error: FloatArray, angle: FloatArray) -> None:
        """The robots in ``mask`` end their docking: docked where their distance ``error``
        and ``angle`` estimates lie within the stop's docked bands, else unaligned."""
        off = self._beyond_docked_bands(error, angle)
        self._enter(_DOCKED, mask & ~off)
        self._enter(Phase.UNALIGNED, mask & off)

    def _beyond_docked_bands(self, error: FloatArray, angle: FloatArray) -> BoolArray:
        """The robots whose distance ``error`` or ``angle`` estimate lies beyond the stop's
        docked bands (a band of 0 judges nothing; NaN: beyond)."""
        stop = self.config.stop
        off = np.zeros(self.n, dtype=bool)
        for band, value in (
            (stop.docked_distance_band_mm, error),
            (stop.docked_angle_band_rad, angle),
        ):
            if band > 0:
                off |= ~(np.abs(value) <= band)
        return off

    def _check_timeouts(self) -> None:
        limits = self._phase_limits_s[self.phase]
        self._enter(Phase.TIMEOUT, self.active & (self.phase_time_s > limits))
