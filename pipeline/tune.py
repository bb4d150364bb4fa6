"""``agv-sim tune PROFILE -o OUT``: our default controller's robot-dependent settings, derived
from a robot profile's motors (``sim.robot.{left,right}_motor``: dead zone, gain, lag).

The fixed defaults suit the built-in robot (gain 0.5 rad/s per PWM, 0.08 s lag, dead zones at
the wheel loops' offsets). On other motors they fail: a calibrated VC200 profile (0.06-0.14
rad/s per PWM, 0.25 s lag) docks 65 % of its trials with them. For each motor (gain ``K``, lag
``tau``, dead zone ``dz``) and a wanted wheel-loop response ``lam`` (lambda tuning of a PI loop
on a first-order plant: the PI zero cancels the motor's pole, the closed loop is a first-order
lag of ``lam``; for a profile whose motors vary, at least what keeps a strong, quick drawn
motor stable: ``wheel_response_s``):

- ``wheels.<side>.dead_zone_offset_pwm = dz`` (the PID trims it both ways: ``offset_trim``),
  ``pid.kp = tau / (K (lam + theta))``, ``pid.ki = 1 / (K (lam + theta))``, ``pid.kd = 0``,
  where ``theta`` is the robot's ``actuation_delay_s`` (lambda tuning with a dead time; for a
  profile whose lags vary, log-lag standard deviation ``sl``, ki over ``exp(SPREAD_SDS sl)``:
  the integral time of a motor that much slower, whose loop otherwise winds up and overruns
  its setpoint for seconds, while a quicker one is only slower to close its last error); for a
  profile whose dead zones vary from trial to trial (``sim.robot.motor_spread``, standard
  deviation ``sd`` per motor) the offset is ``dz - BELOW_SDS sd`` instead (a drawn motor whose
  dead zone lies below the offset runs away at it: a fault), ``stall_ramp_pwm_s = (BELOW_SDS +
  ABOVE_SDS) sd / (start - lag)`` lifts a stalled wheel's integral from there to ABOVE_SDS sd
  above the dead zone within ``start = max(START_S, 4 lag)`` less a wheel lag (``lag = max(tau +
  theta, 0.1)``), ``dead_zone_search`` (with ``search_delay_s = theta``) brackets the dead zone
  as the wheel starts and ``stall_fraction = STALL_FRACTION`` ramps a wheel that slows below
  half its setpoint before it stops (``nodes.control.deadzone``: a high-gain motor, ~1 rad/s
  per PWM, otherwise starts at the ramp's overshoot, a runaway), ``rein_pwm_s =
  REIN_FRACTION stall_ramp_pwm_s`` lowers the integral of a wheel far faster than asked (a
  drawn motor far stronger than the fit), and the monitor's ``tracking_start_s = start`` lets
  a starting wheel search that long;
- ``wheels.<side>.brake_pwm_per_rad_s = (tau / tau_b - 1) / K`` for a motor that lags more
  than a braked stop, ``tau_b = max(2 theta, lam)`` (else 0: it coasts): a wheel told to stop
  is braked so that it slows with the lag ``tau_b``, not its motor's (twice the delay: a brake
  whose command arrives that late would overshoot into reverse); with a spread,
  ``motor_gain_rad_s_per_pwm = K`` makes that brake start from the dead zone the wheel's
  driving showed, not from the offset below it (``nodes.control.wheels.DrivenDeadZone``: a
  drawn motor whose dead zone lies above the offset otherwise coasts on for seconds, and on
  the VC200 spread, seed 0, 400 straight trials, 151 docked against 351 with it), and
  ``motor_gain_sd`` = the spread's log-gain sd makes a stop's brake start that far above it
  (the reading is low for a motor stronger than ``K``: 2-5 PWM on the spread's strong draws,
  a brake inside the dead zone that let each trim pulse coast on), and
  ``overrun_brake_rad_s = OVERRUN_BRAKE_RAD_S`` brakes a moving wheel that overruns its
  setpoint with its PWM inside the dead zone (a drawn motor far slower than the fit), and
  ``brake_boost_s = tau_b`` doubles the brake of a stopping wheel that stays behind a ramp
  to rest in ``2 tau_b`` (a drawn motor several times slower than the fit, which the fit's
  brake let coast on for 150-250 mm into an L's end wall), and ``brake_creep_pwm_s =
  stall_ramp_pwm_s`` raises a brake that still only lets its wheel coast once its stop should
  be over (a dead zone read a PWM or two low: a strong slow draw coasted on for seconds and
  its trim at rest spun it 0.3 rad), and ``gain_learn_swings =
  GAIN_LEARN_SWINGS`` halves the PI gains of a wheel whose speed swings quickly about its
  setpoint (a drawn motor far quicker and stronger than the fit, whose loop limit-cycles)
  beyond ``gain_swing_rad_s = max(1.5, GAIN_SWING_SDS speed_noise)`` (noise is no swing),
  and ``identify_motor`` with ``motor_time_constant_s = tau`` scales kp to the motor the
  wheel's own driving identifies (``nodes.control.motorfit``: a drawn motor several times
  slower and weaker than the fit answers that much later);
- ``controllers.default.stop.wheel_coast_s``: each wheel's run-on after a stop, simulated as
  its tuned loop stops it (``run_on_s``): about the delay and then ``tau_b`` (braked; less
  behind a long delay) or its coasting lag ``tau_c`` (``coast_time_constant_s``, its driven
  lag where that is 0): the stop rule's turn (each wheel's speed times its own run-on);
  ``stop_time_s`` their mean (the coasting distance), ``angle_tolerance_rad =
  TUNED_ANGLE_TOLERANCE_RAD`` (0.006 rad against the fixed 0.012: what a long coast adds
  beyond its prediction) and ``settle_straight`` (the last
  settle before a side docking ends steers straight, so the wheels turn alike when stopped:
  a coast of 0.64 s turns a robot by its wheels' speed difference times that, which noisy
  encoders cannot predict);
- ``controllers.default.align_pid`` kp and ki: the fixed 6 and 4 times ``r`` and ``r**2``,
  ``r = min(1, ALIGN_REFERENCE_S / (lam + theta), COAST_REFERENCE_S / tau_c)`` (the longer
  coasting lag): wheels that answer late, or that the loop can slow no faster than they coast,
  make the fixed gains swing the robot into the wall;
- ``controllers.default.monitor.tracking_response_s = lam + tau + theta`` (the reference of a
  healthy wheel: the loop's response behind the motor's lag and delay),
  ``runaway_time_s = max(0.1, tau + theta)`` (a wheel must run away for one motor lag before
  it counts) and ``tracking_time_s`` the same, or for a profile whose gains vary (log-gain
  standard deviation ``sg``, the larger motor's) ``(lam + theta) exp(TRACKING_GAIN_SDS sg)``
  where that is longer: a wheel loop tuned for the fit answers a motor ``g`` times weaker in
  ``(lam + theta) / g``, and a wheel must stay short that long before it counts as stalled;
- ``controllers.default.trim.trim_enabled``: on motors drawn per trial (``motor_spread``),
  whatever their stops scatter, with pulses fitted to the nominal motors, SPREAD_TRIM_PULSES
  of them in
  SIDESTEP_TRIM_S, a sidestep beyond SPREAD_SIDESTEP_BAND_MM, an L docking at its end wall
  within SIDESTEP_MAX_MM
  (``corner.end_wall_band_mm``), each wheel's brake halved where it reverses the wheel
  (``wheels.<side>.brake_learn``) and the alignment PID halved for a robot that swings
  (``steering.align_learn_swings = ALIGN_LEARN_SWINGS``) with its integral held within
  ``align_pid.integral_limit = ALIGN_INTEGRAL_LIMIT_RAD_S`` (wound up over a slow draw's
  swings, it held the robot turned toward the wall while it unwound; 0 and false without a
  spread);
  else on where a stop scatters the heading (the robot's speed noise over its run-on,
  ``stop_scatter_rad``) so far that twice it, a stop's p95, is beyond TRIM_REACH_RAD, what a
  trim at rest reaches (nodes.control.docking.TrimConfig), its pulses fitted to the motors
  (``trim_pulse``: dead steps, turn per step, learnt per robot); on calm motors, with the
  stop's own band and fitted pulses where these turn the robot as fitted;
- ``controllers.default.retry.retry_corridor_hold_s``: RETRY_HOLD_S for such a robot (its
  ALIGN swings past the retry corridor's angle and back), SPREAD_RETRY_HOLD_S for one whose
  motors are drawn per trial and trimmed, else 0; and with fitted pulses its
  sidestep at rest (``trim_distance_band_mm = SIDESTEP_BAND_MM``, the moving stop's
  ``distance_tolerance_mm`` the same, ``corner.end_wall_band_mm = SIDESTEP_MAX_MM``, a trim of
  SIDESTEP_TRIM_S and ``sim.max_time_s`` for it; else the stop's 2 mm and no end-wall band);
- ``controllers.default.steering.tail_margin_mm = TAIL_MARGIN_MM`` with the body's rear and
  half width from ``sim.robot``'s footprint: near the wall the angle away from it is limited
  so that the rear corner stays that far off the wall (a robot whose wheels lag overshoots the
  turn; on a calibrated VC200, 0.59 s lag, a start 259 mm from the wall aimed 0.3 rad at it
  swung its tail into the wall without it).

Built-in motors give nearly the fixed defaults' monitor (0.18 s / 0.1 s against 0.15 / 0.1).
"""

from __future__ import annotations

import math
import os
import textwrap
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any, Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from nodes.common.config import from_mapping, merge, read_yaml, require
from nodes.common.errors import DockingError
from nodes.common.outputs import refuse_existing, write_text
from nodes.control.docking import (
    SIDESTEP_MAX_MM,
    DockingConfig,
    FailureConfig,
    StopRuleConfig,
    TrimConfig,
)
from nodes.control.kinematics import REST_SPEED_RAD_S
from nodes.control.wheels import WheelConfig, WheelControlConfig, WheelPair
from nodes.sim.robot import Drive, MotorConfig, MotorSpread, RobotConfig
from nodes.sim.sensors import RangeSensorConfig
from nodes.sim.simulator import MotorPath, SimConfig, ou_step

ALIGN_PID = DockingConfig().align_pid  # the default controller's (what ALIGN_REFERENCE_S scales)

DEFAULT_RESPONSE_S = 0.1
# a profile whose motors vary (motor_spread): the wheel loops answer no faster than keeps a
# drawn motor SPREAD_SDS standard deviations stronger (log gain, the larger motor's) and
# quicker (log lag) than the fit PHASE_MARGIN_RAD of phase margin behind the command delay
# (``wheel_response_s``; the VC200 spread, seed 0, 400 trials each, docked straight / L:
# response 0.1 s 351 / 334, 0.2 s 372 / 372, 0.3 s 377 / 370, 0.45 s 367 / 358)
SPREAD_SDS = 1.5
PHASE_MARGIN_RAD = math.pi / 4
# ... and a moving wheel this much faster than its setpoint, its PWM inside the dead zone, is
# braked (WheelConfig.overrun_brake_rad_s; the VC200 spread, seed 0, 1000 trials each, docked
# straight / L, collisions: off 959 / 956, 4 / 11; 0.5 974 / 966, 1 / 2; 1.0 969 / 957, 1 / 1;
# on the fitted motors it moved the straight angle p95 0.0094 -> 0.0085 rad, the L 0.0104 ->
# 0.0111: off without a spread)
OVERRUN_BRAKE_RAD_S = 0.5
TAIL_MARGIN_MM = 60.0
# the stop rule's angle tolerance (the fixed 0.012 rad leaves the built-in robot at p95 0.0088
# rad): a robot whose wheels coast longer adds more yaw after the stop than the coast model
# predicts (a VC200 fit with 0.64 s of lag and delay, settling straight: p95 0.0097 rad at 0.012,
# 0.0086 at 0.008, over 1000 straight trials at rest; without settle_straight 0.0119 at 0.008;
# the motors identified from the rides' commands, braked from a 0.87 s lag: 0.0104 at 0.008,
# 0.0087 at this; the VC200 fit: 0.0087 at 0.008, 0.0076 at this, 0.06 s longer to dock)
TUNED_ANGLE_TOLERANCE_RAD = 0.006
# a profile whose dead zones vary (motor_spread): the offsets this many standard deviations
# below them (few drawn motors run away at the offset), and a stalled wheel's ramp that climbs
# from there to ABOVE_SDS above them (BELOW_SDS + ABOVE_SDS sd) within START_S less a wheel lag,
# searching the dead zone (nodes.control.deadzone); the monitor gives a starting wheel START_S
BELOW_SDS = 2.5
ABOVE_SDS = 2.0
START_S = 0.4
# ... and a wheel below this fraction of its setpoint counts as stalled (it ramps before it
# stops: a high-gain motor whose PWM dipped below its dead zone)
STALL_FRACTION = 0.5
# ... and a wheel far faster than asked (the monitor's runaway threshold) lowers its integral at
# this fraction of that ramp (on the VC200 spread, seed 0: 99.8 / 99.6 % docked against 99.3 /
# 98.7 % without; the whole ramp 99.0 / 98.8 %, a quarter 99.7 / 99.6 %)
REIN_FRACTION = 0.5
# ... and a wheel whose speed swings across its setpoint this many times in a row, quickly,
# halves its PI gains (WheelConfig.gain_learn_swings; the VC200 spread, seeds 0-2, 3000
# trials each, docked straight / L at swings beyond 1 rad/s: off 2975 / 2977, 8 2982 / 2977,
# 6 2980 / 2977; a healthy docking on the fitted motors swings at most 6 times in a row, the
# limit cycles 20-40)
GAIN_LEARN_SWINGS = 8
# ... beyond the loops' swing band (WheelConfig.gain_swing_rad_s, 1.5 rad/s) or this many
# standard deviations of the profile's speed noise where that is more (a wheel whose encoders
# scatter as the real VC200's, ~1.3 rad/s, would otherwise count its noise as swings)
GAIN_SWING_SDS = 4.0
# a profile whose gains vary: the monitor waits, before a wheel short of its reference counts
# as stalled, for the response of a wheel loop on a motor this many standard deviations weaker
# than the fit (on the VC200 spread, 0.23 s against 0.1: 99.9 / 99.7 % docked against 98.5 /
# 98.2 %; a runaway still counts after 0.1 s, as a spinning wheel swings the tail into the wall)
TRACKING_GAIN_SDS = 1.0
# the slowest wheel response the fixed alignment PID (kp 6, ki 4) suits: a robot whose wheels
# answer in lam + theta > this gets that PID's kp times ALIGN_REFERENCE_S / (lam + theta) and
# its ki times that ratio squared (the angle loop's bandwidth and its integral's with it)
ALIGN_REFERENCE_S = 0.12
# ... and wheels that coast longer than this (a wheel loop that cannot brake while driving slows
# a wheel no faster than its motor coasts) get it times COAST_REFERENCE_S / that coasting lag
# (the motors identified from the rides, 1.94 s: at 1.0, r 0.52, L 993 / 997 / 997 of 1000
# docked on seeds 0-2, the rest unaligned; at this, r 0.64, 996 / 998 / 998 and straight 1.0 s
# quicker; at r 0.7, 2 straight sensor_faults in 1000)
COAST_REFERENCE_S = 1.25
# the stop time's run-on (``run_on_s``): simulated at the engine's 50 Hz, from a docking's
# base speed (trials draw 2.5-2.8 rad/s), held that long first, and given that long to rest
RUN_ON_STEP_S = 0.02
RUN_ON_SPEED_RAD_S = 2.6
RUN_ON_HOLD_S = 3.0
RUN_ON_LIMIT_S = 10.0
NOTE = "# tune: "  # how the lines agv-sim tune adds to a profile's header begin
TUNED_NOTE = [
    NOTE + "the default controller fitted to these motors by agv-sim tune (pipeline/tune.py):",
    NOTE + "wheel loop offsets at the dead zones (with a spread: below them, and a start that",
    NOTE + "searches them), PI gains for a {response:g} s response (lambda tuning), the stop",
    NOTE + "rule's coast and the monitor's tracking reference from the lag, a straight settle",
    NOTE + "before the stop, the turn away from the wall limited to keep the tail {margin:g} mm",
    NOTE + "off it; a wheel whose motor lags more than its braked stop takes brakes at a stop,",
    NOTE + "and the alignment PID is slowed for wheels that answer slower than 0.12 s or",
    NOTE + "coast longer than {coast:g} s.",
]


def braked_stop_s(response_s: float, delay_s: float) -> float:
    """How fast a braked wheel slows (its lag under the brake): twice the command delay (a
    brake whose command arrives that late would otherwise overshoot into reverse), at least
    the wheel loop's response."""
    return max(2.0 * delay_s, response_s)


def brake_gain(motor: MotorConfig, braked_s: float) -> float:
    """WheelConfig.brake_pwm_per_rad_s that slows a wheel of ``motor`` with the lag
    ``braked_s`` (its motor's lag ``tau`` against a reverse drive of ``K * b`` per rad/s:
    tau / (1 + K b)); 0 where the motor alone stops that fast."""
    ratio = motor.time_constant_s / braked_s
    return round(max(ratio - 1.0, 0.0) / motor.gain_rad_s_per_pwm, 3)


def _wheel(
    motor: MotorConfig,
    response_s: float,
    delay_s: float,
    dead_zone_sd: float,
    gain_sd: float,
    climb_s: float,
    slow_lag: float,
    swing_rad_s: float,
) -> Dict[str, Any]:
    k, tau = motor.gain_rad_s_per_pwm, motor.time_constant_s
    # (lambda tuning with a dead time: the loop answers in lam + theta; its integral time the
    # motor's lag, or with a spread the slow draws' lag, ``slow_lag`` times it)
    k_lam = k * (response_s + delay_s)
    wheel: Dict[str, Any] = {
        "dead_zone_offset_pwm": round(max(motor.dead_zone_pwm - BELOW_SDS * dead_zone_sd, 0.0), 3),
        "pid": {
            "kp": round(tau / k_lam, 4),
            "ki": round(1.0 / (k_lam * slow_lag), 4),
            "kd": 0.0,
        },
        "offset_trim": True,
        "anti_windup": True,
        "hold_integral": True,
    }
    # (0 and off without a spread: set, so that a profile of fitted motors alone overrides
    # those of a spread profile it is based on)
    spread = dead_zone_sd > 0
    climb = (BELOW_SDS + ABOVE_SDS) * dead_zone_sd
    wheel["stall_ramp_pwm_s"] = round(climb / climb_s, 2)
    wheel["dead_zone_search"] = spread
    wheel["search_delay_s"] = round(delay_s, 4)
    wheel["stall_fraction"] = STALL_FRACTION if spread else 0.0
    wheel["rein_pwm_s"] = round(REIN_FRACTION * wheel["stall_ramp_pwm_s"], 2)
    braked_s = braked_stop_s(response_s, delay_s)
    wheel["brake_pwm_per_rad_s"] = brake_gain(motor, braked_s)
    # with a spread, the brake opposes the motion from the dead zone the driving showed (the
    # fit's gain; without one the offset is the fitted dead zone, which brakes the fit better)
    wheel["motor_gain_rad_s_per_pwm"] = round(k, 6) if spread else 0.0
    # ... from above that reading by what it misreads on a motor one sd of the spread's gain
    # stronger (its brake would only let that motor coast)
    wheel["motor_gain_sd"] = round(gain_sd, 4) if spread else 0.0
    # ... and brakes a moving wheel that overruns its setpoint (a drawn motor far slower)
    wheel["overrun_brake_rad_s"] = OVERRUN_BRAKE_RAD_S if spread else 0.0
    # ... and boosts the brake of a wheel slowing slower than the braked lag asks (a drawn
    # motor far slower than the fit: its fit's brake let it coast on)
    wheel["brake_boost_s"] = round(braked_s, 4) if spread else 0.0
    # ... and raises, at the stall ramp's rate, a brake that still only lets its wheel coast
    # once the stop should be over (a brake from a dead zone read low lies inside the true
    # one: a strong slow draw coasts on for seconds, its trim at rest spun)
    wheel["brake_creep_pwm_s"] = wheel["stall_ramp_pwm_s"] if spread else 0.0
    # ... and halves the brake of a wheel it turned backward (a drawn motor far stronger and
    # quicker: braked past rest within the command delay)
    wheel["brake_learn"] = spread
    # ... and halves the PI gains of a wheel whose speed swings quickly about its setpoint (a
    # drawn motor far quicker and stronger: its loop, tuned for the fit, limit-cycles)
    wheel["gain_learn_swings"] = GAIN_LEARN_SWINGS if spread else 0
    wheel["gain_swing_rad_s"] = round(swing_rad_s, 3)
    # ... and scales kp to the motor its driving identifies (a drawn motor several times
    # slower and weaker than the fit answers that much later: nodes.control.motorfit)
    wheel["identify_motor"] = spread
    wheel["motor_time_constant_s"] = round(tau, 6) if spread else 0.0
    return wheel


def wheel_response_s(robot: RobotConfig, requested_s: float = DEFAULT_RESPONSE_S) -> float:
    """The wheel loops' response the tune makes: ``requested_s``, or for a profile whose motors
    vary, at least what keeps the loop stable on a drawn motor ``g`` times stronger and ``l``
    times quicker than the fit (SPREAD_SDS of each): lambda-tuned on the fit, its loop gain
    beyond the motor's corner is ``g / (l (lam + theta) s)`` behind the delay ``theta``, which
    crosses over at ``g / (l (lam + theta))`` with ``pi / 2 - omega theta`` of phase to spare,
    so ``lam + theta >= g theta / (l (pi / 2 - PHASE_MARGIN_RAD))``. (A loop tuned for a 1.3 s
    lag on a motor drawn at 0.5 s with a stronger gain limit-cycles between 1.5 and 5 rad/s
    at 0.1 s.)"""
    spread = robot.motor_spread
    theta = robot.actuation_delay_s
    sds = max(spread.gain_sds()) + spread.lag_sd()
    if theta <= 0 or sds <= 0:
        return requested_s
    ratio = math.exp(SPREAD_SDS * sds)
    stable = ratio * theta / (0.5 * math.pi - PHASE_MARGIN_RAD) - theta
    return max(requested_s, round(stable, 4))


def run_on_s(robot: RobotConfig, motor: MotorConfig, wheel: Dict[str, Any]) -> float:
    """How long a wheel of ``motor`` runs on after its loop is told to stop: the angle it
    turns from the stop to rest over its speed then. Simulated as the engine drives it (one
    wheel loop: the default one with the ``wheel`` overrides, at RUN_ON_STEP_S; its PWM
    through ``robot``'s command delay and driver ramp to the motor): held at
    RUN_ON_SPEED_RAD_S, then told 0. A first-order model (the delay plus the braked or
    coasting lag) overstates a braked run-on behind a long delay: the brake acts on a speed
    that old, so it brakes harder than its design lag (0.16 s of delay, a braked lag of
    0.31 s: 0.47 s modelled, ~0.39 s run)."""
    loop = _loop_config("left", wheel)
    one = replace(robot, left_motor=motor, right_motor=motor, motor_spread=MotorSpread())
    drive = Drive(one, np.zeros((1, 3)))
    loops = WheelPair(WheelControlConfig(left=loop, right=loop), 1)
    dt = RUN_ON_STEP_S
    path = MotorPath(robot, 1, dt)
    turned, speed_at_stop = 0.0, 0.0
    hold = int(round(RUN_ON_HOLD_S / dt))
    for step in range(hold + int(round(RUN_ON_LIMIT_S / dt))):
        stopping = step >= hold
        if step == hold:
            speed_at_stop = float(drive.wheel_rad_s[0, 0])
        setpoint = np.full((1, 2), 0.0 if stopping else RUN_ON_SPEED_RAD_S)
        at_motors = path.step(loops.compute_pwm(setpoint, drive.wheel_rad_s, dt), dt)
        end, mean = drive.wheel_response(at_motors, dt)
        drive.wheel_rad_s = end
        if stopping:
            turned += float(mean[0, 0]) * dt
            if abs(float(end[0, 0])) < REST_SPEED_RAD_S:
                break
    return turned / speed_at_stop if speed_at_stop > REST_SPEED_RAD_S else 0.0


def _loop_config(side: str, overrides: Dict[str, Any]) -> WheelConfig:
    """The default wheel loop of ``side`` ("left" or "right") with ``overrides`` (a tuned
    ``wheels.<side>``)."""
    return from_mapping(WheelConfig, merge(asdict(getattr(WheelControlConfig(), side)), overrides))


STOP_SCATTER_DRAWS = 400  # robots stop_scatter_rad stops (one seed)
# trim_pulse: the robots per pulse, the longest pulse [control steps], a turn below which a
# step is dead [rad], the steps after them the turn per step is fitted over, and the largest
# one-step scatter [x the turn per step] for which the trim learns from its pulses and trims
# the tail of a precise stop
PULSE_DRAWS = 100
PULSE_MAX_STEPS = 7
PULSE_DEAD_RAD = 0.001
PULSE_FIT_STEPS = 3
PULSE_CERTAIN = 0.5
# the p95 angle at rest a trim at rest (controllers.default.trim) reaches on a robot whose
# stops scatter (vc200-identified.yaml with its measured speed noise: 0.022 rad straight, 0.021
# L, 200 trials each, against 0.117 / 0.147 stopping while moving); tune turns the trim on
# where a stop's predicted p95 (twice stop_scatter_rad) is beyond it
TRIM_REACH_RAD = 0.025
# how long such a robot must stay outside the retry corridor before a retry backs it off (its
# ALIGN swings past the corridor's angle and back: vc200-identified.yaml, 1000 trials per
# wall with --max-retries 2, docked 983 / 789 backing off at once, 997 / 943 with this hold,
# 996 / 942 without retries)
RETRY_HOLD_S = 1.0
# such a robot's sidestep at rest (TrimConfig.trim_distance_band_mm): a docking trimmed
# parallel more than SIDESTEP_BAND_MM off its side setpoint moves sideways; its moving stop
# then holds the same band (stop.distance_tolerance_mm), an L docking still landing docks at
# the end wall as far off as one sidestep takes out (CornerConfig.end_wall_band_mm), its trim
# may last SIDESTEP_TRIM_S, and the simulator's horizon (sim.max_time_s) is at least the
# phases' timeouts together (vc200-identified.yaml, 1000 trials per wall, seed 0: without the
# sidestep p95 distance straight 4.0 mm, L 6.4 mm, the L's drive along the wall leaving it
# 5.6 mm p95 off at the end wall; with it 2.9 / 2.9 mm, 1000 / 1000 docked)
SIDESTEP_BAND_MM = 3.0
STOP_TOLERANCE_MM = StopRuleConfig().distance_tolerance_mm  # (the others')
SIDESTEP_TRIM_S = 120.0
# a robot whose motors are drawn per trial (motor_spread) and whose stops scatter less: trimmed
# at rest with pulses fitted to its nominal motors (as tuned without the spread), learnt per
# robot, up to SPREAD_TRIM_PULSES of them within SIDESTEP_TRIM_S (vc200.yaml, 1000 trials per
# wall, seed 0, with the learning below: docked 990 / 997 at p95 0.0087 / 0.0092 rad, against
# 974 / 966 at 0.040 / 0.041 stopping while moving; without the brake's learning,
# WheelConfig.brake_learn, 965 / 974, 22 / 17 trims spun; with TrimConfig's 12 pulses in 60 s
# and no learning 968 / 944)
SPREAD_TRIM_PULSES = 20
# ... and a docking trimmed parallel beyond the stop's docked distance band sidesteps at rest
# (TrimConfig.trim_distance_band_mm; its moving stop keeps the 2 mm band): vc200.yaml, seeds
# 0-2, 1000 L trials each, docked 996 / 988 / 992 against 993 / 986 / 988, the straight
# dockings the same (none ends that far off), no collision. Before the brake boost
# (WheelConfig.brake_boost_s) its slow draws overran an L's front stop by up to 253 mm, and
# a sidestep's forward pivot there ran into the end wall (seed 0, trial 727); at 6 or 8 mm
# the straight dockings' sidesteps cost more than they rescue (979 / 983 docked of 1000)
SPREAD_SIDESTEP_BAND_MM = 10.0
# ... and its alignment PID's output halved after this many swings of its angle error
# (SteeringConfig.align_learn_swings: the spread's slowest draws, lagging 3-5 s, held a limit
# cycle in ALIGN until it timed out; vc200.yaml, seed 0, 1000 trials per wall, trimmed:
# docked straight 983 -> 990, L 990 -> 991; after 2 / 3 / 6 swings 992 / 991 / 987 straight)
ALIGN_LEARN_SWINGS = 4
# ... and its alignment PID's integral held within this many rad/s of wheel difference (a fifth
# of the base speed; PIDConfig.integral_limit): over the slow draws' swings it wound up to
# 1-1.6 rad/s and then, unwinding, held the robot turned toward the wall for seconds (3
# collisions and 9 timeouts in 26,000 trials, seeds 0-12; limited, none and 4; on seeds 0-7
# 0.3 collided 2 of 16,000 and failed 23, 0.7 and 1.0 failed 16, 17 without)
ALIGN_INTEGRAL_LIMIT_RAD_S = 0.5
# ... and its corridor exits held this long before a retry backs it off (vc200.yaml, 1000
# trials per wall, seed 0, --max-retries 2: docked straight / L 979 / 947 backing off at once,
# 986 / 980 held 1 s, 990 / 997 held 2 s as without retries, 12 / 0 backed off; a draw lagging
# 3.8 s, tests/test_retries.py, backed off twice at once and spun in its trim)
SPREAD_RETRY_HOLD_S = 2.0


class _Wheels:
    """``n`` robots of ``robot``'s motors (without their spread) at rest, driven by the
    ``tuned`` wheel loops (``tuned_controller``'s overrides) through the command delay and
    driver ramp at RUN_ON_STEP_S, each wheel disturbed by the speed noise as the simulator
    disturbs it (seeded)."""

    def __init__(self, robot: RobotConfig, tuned: Dict[str, Any], n: int) -> None:
        sides = [_loop_config(side, tuned["wheels"][side]) for side in ("left", "right")]
        self.drive = Drive(replace(robot, motor_spread=MotorSpread()), np.zeros((n, 3)))
        self.loops = WheelPair(WheelControlConfig(left=sides[0], right=sides[1]), n)
        self.path = MotorPath(robot, n, RUN_ON_STEP_S)
        self.rng = np.random.default_rng(0)
        noise_s = robot.speed_noise_time_s
        self.keep = math.exp(-RUN_ON_STEP_S / noise_s) if noise_s > 0 else 0.0
        self.state = self.rng.standard_normal((n, 2))
        self.noise_rad_s = robot.speed_noise_rad_s

    def step(self, setpoint: np.ndarray) -> np.ndarray:
        """One step toward the wheel ``setpoint`` (n, 2): the wheels' mean speed over it."""
        dt = RUN_ON_STEP_S
        at_motors = self.path.step(self.loops.compute_pwm(setpoint, self.drive.wheel_rad_s, dt), dt)
        self.state = ou_step(self.state, self.keep, self.rng.standard_normal(self.state.shape))
        end, mean = self.drive.wheel_response(at_motors, dt, self.noise_rad_s * self.state)
        self.drive.wheel_rad_s = end
        result: np.ndarray = mean
        return result

    @property
    def at_rest(self) -> bool:
        return bool(np.abs(self.drive.wheel_rad_s).max() < REST_SPEED_RAD_S)


def stop_scatter_rad(robot: RobotConfig, tuned: Dict[str, Any]) -> float:
    """How far the heading a stop comes to rest at scatters [rad, sd] beyond what the stop
    rule predicts, for ``robot``'s speed noise (0 without it) under the ``tuned`` controller
    (``tuned_controller``'s overrides): STOP_SCATTER_DRAWS robots (``_Wheels``), both wheels
    held at RUN_ON_SPEED_RAD_S by their tuned loops, then told 0; the heading they turn from
    then to rest less what the stop rule predicts from their speeds at the stop (each times
    its ``wheel_coast_s``). A stop rule cannot hold an angle band narrower than about twice
    this (README "The wheels' scatter")."""
    if robot.speed_noise_rad_s <= 0:
        return 0.0
    n, dt = STOP_SCATTER_DRAWS, RUN_ON_STEP_S
    coast = np.array(tuned["controllers"]["default"]["stop"]["wheel_coast_s"], dtype=float)
    wheels = _Wheels(robot, tuned, n)
    hold = int(round(RUN_ON_HOLD_S / dt))
    turned, predicted = np.zeros(n), np.zeros(n)
    for step in range(hold + int(round(RUN_ON_LIMIT_S / dt))):
        if step == hold:
            predicted = (wheels.drive.wheel_rad_s * coast) @ np.array([-1.0, 1.0])
        mean = wheels.step(np.full((n, 2), 0.0 if step >= hold else RUN_ON_SPEED_RAD_S))
        if step >= hold:
            turned += (mean[:, 1] - mean[:, 0]) * dt
            if wheels.at_rest:
                break
    scale = robot.wheel_radius_mm / robot.track_width_mm
    return float(np.std(scale * (turned - predicted)))


class TrimPulse(NamedTuple):
    """What a trim's pulse (TrimConfig) turns a robot at rest: the control steps it spends
    before its wheel turns, the turn per step after them [rad], and the scatter of a one-step
    pulse's turn [rad, sd]."""

    dead_steps: int
    turn_per_step_rad: float
    scatter_rad: float


def trim_pulse(robot: RobotConfig, tuned: Dict[str, Any]) -> Optional[TrimPulse]:
    """Fit the trim's pulses to ``robot`` under the ``tuned`` controller: from rest, one
    wheel at a time driven at the trim's speed for k = 1..PULSE_MAX_STEPS control steps, then
    told 0 until it rests (PULSE_DRAWS robots, ``_Wheels``, with the speed noise); the
    heading it turned. The leading k whose mean turn is under PULSE_DEAD_RAD are dead steps;
    the turn per step is the least-squares slope through 0 of the mean turn over the next
    PULSE_FIT_STEPS steps; the scatter is the sd of the first of them (both wheels' means).
    None where the longest pulse leaves too few steps to fit."""
    dt, speed = RUN_ON_STEP_S, TrimConfig().trim_speed_rad_s
    scale = robot.wheel_radius_mm / robot.track_width_mm
    # (at rest only once what the pulse sent has come through the command delay)
    wait = int(math.ceil(robot.actuation_delay_s / dt)) + PULSE_MAX_STEPS
    means, sds = [], []
    for k in range(1, PULSE_MAX_STEPS + 1):
        per_wheel = []
        for wheel in (0, 1):
            wheels = _Wheels(robot, tuned, PULSE_DRAWS)
            turned = np.zeros(PULSE_DRAWS)
            for step in range(int(round(RUN_ON_LIMIT_S / dt))):
                setpoint = np.zeros((PULSE_DRAWS, 2))
                setpoint[:, wheel] = speed if step < k else 0.0
                mean = wheels.step(setpoint)
                turned += (mean[:, 1] - mean[:, 0]) * dt
                if step >= k + wait and wheels.at_rest:
                    break
            per_wheel.append((scale if wheel else -scale) * turned)  # toward the pulse's side
        means.append(float(np.mean([np.mean(t) for t in per_wheel])))
        sds.append(float(np.mean([np.std(t) for t in per_wheel])))
    dead = next((i for i, m in enumerate(means) if m >= PULSE_DEAD_RAD), len(means))
    if dead + PULSE_FIT_STEPS > PULSE_MAX_STEPS:
        return None
    n_eff = np.arange(1, PULSE_FIT_STEPS + 1, dtype=float)
    fitted = np.array(means[dead : dead + PULSE_FIT_STEPS])
    per_step = float(n_eff @ fitted / (n_eff @ n_eff))
    return TrimPulse(dead, per_step, sds[dead])


def tuned_controller(
    robot: RobotConfig,
    response_s: float = DEFAULT_RESPONSE_S,
    sensor: Optional[RangeSensorConfig] = None,
) -> Dict[str, Any]:
    """The YAML overrides (``wheels``, ``controllers.default``) that fit the default controller
    to ``robot``'s motors (module docstring); with ``sensor`` (the robot's ToF sensors,
    ``sim.pololu``) misreading, the controller takes its errors out of their readings
    (``range_correction``)."""
    return _tuned(robot, response_s, sensor)[0]


def _tuned(
    robot: RobotConfig, requested_s: float, sensor: Optional[RangeSensorConfig]
) -> Tuple[Dict[str, Any], float, Optional[TrimPulse]]:
    """``tuned_controller``, its ``stop_scatter_rad`` and the trim's pulse fitted to the
    robot's motors (``trim_pulse``; None where they are drawn per trial)."""
    require(
        math.isfinite(requested_s) and requested_s > 0,
        "wheel_response_s",
        f"must be a positive number of seconds, got {requested_s!r}",
    )
    response_s = wheel_response_s(robot, requested_s)
    left, right = robot.left_motor, robot.right_motor
    delay = robot.actuation_delay_s
    # the wheels' lag behind a command: the motors' own, after the command path's delay
    lag = 0.5 * (left.time_constant_s + right.time_constant_s) + delay
    # the alignment PID slowed for wheels that answer late or coast long (ALIGN_REFERENCE_S,
    # COAST_REFERENCE_S)
    coasting = max(left.coast_lag_s, right.coast_lag_s)
    slow = min(1.0, ALIGN_REFERENCE_S / (response_s + delay), COAST_REFERENCE_S / coasting)
    sd_left, sd_right = robot.motor_spread.dead_zone_sds()
    gain_left, gain_right = robot.motor_spread.gain_sds()
    # a wheel loop on a motor TRACKING_GAIN_SDS weaker than the fit answers that much later
    gain_sd = max(gain_left, gain_right)
    weak_s = (response_s + delay) * math.exp(TRACKING_GAIN_SDS * gain_sd) if gain_sd > 0 else 0.0
    # the start's search: its ramp climbs within start_s less a wheel lag (at least 0.1 s; a
    # slow robot gets at least three lags)
    ramp_lag = max(lag, 0.1)
    start_s = max(START_S, 4.0 * ramp_lag)
    # ... and the wheel loops' integral time that of a motor SPREAD_SDS slower than the fit
    slow_lag = math.exp(SPREAD_SDS * robot.motor_spread.lag_sd())
    # ... and a swing that is no noise of its encoders (GAIN_SWING_SDS)
    swing = max(WheelConfig().gain_swing_rad_s, GAIN_SWING_SDS * robot.speed_noise_rad_s)
    climb_s = start_s - ramp_lag
    wheels = {
        "left": _wheel(left, response_s, delay, sd_left, gain_left, climb_s, slow_lag, swing),
        "right": _wheel(right, response_s, delay, sd_right, gain_right, climb_s, slow_lag, swing),
    }
    # ... and once stopped: each wheel's run-on, braked or coasting, as its loop stops it
    coast = tuple(
        round(run_on_s(robot, m, wheels[side]), 4)
        for side, m in zip(("left", "right"), (left, right))
    )
    default: Dict[str, Any] = {}
    if sensor is not None and sensor.misreads:
        default["range_correction"] = {
            "gain": list(sensor.gain),
            "offset_mm": list(sensor.offset_mm),
        }
    tuned: Dict[str, Any] = {
        "wheels": wheels,
        "controllers": {
            "default": {
                **default,
                "stop": {
                    "stop_time_s": round(0.5 * (coast[0] + coast[1]), 4),
                    "wheel_coast_s": list(coast),
                    "angle_tolerance_rad": TUNED_ANGLE_TOLERANCE_RAD,
                    "settle_straight": True,
                },
                "monitor": {
                    "tracking_response_s": round(response_s + lag, 4),
                    "tracking_time_s": round(max(0.1, lag, weak_s), 4),
                    "runaway_time_s": round(max(0.1, lag), 4),
                    "tracking_start_s": start_s if max(sd_left, sd_right) > 0 else 0.0,
                },
                "align_pid": {
                    "kp": round(ALIGN_PID.kp * slow, 4),
                    "ki": round(ALIGN_PID.ki * slow**2, 4),
                },
                "steering": {
                    "tail_margin_mm": TAIL_MARGIN_MM,
                    "body_rear_mm": robot.footprint_rear_mm,
                    "body_half_width_mm": robot.footprint_half_width_mm,
                },
            }
        },
    }
    # a stop whose run-on scatters the heading beyond what a trim at rest reaches: trimmed
    scatter = stop_scatter_rad(robot, tuned)
    # (off unless turned on below: a profile tuned again keeps no trim of an earlier tune, and
    # one based on a tuned profile none of its base's; the same for the horizon and swings)
    trim_off = TrimConfig()
    tuned["controllers"]["default"]["trim"] = {
        "trim_enabled": False,
        "trim_max_pulses": trim_off.trim_max_pulses,
        "trim_timeout_s": trim_off.trim_timeout_s,
        "trim_distance_band_mm": trim_off.trim_distance_band_mm,
    }
    tuned["sim"] = {"max_time_s": SimConfig().max_time_s}
    tuned["controllers"]["default"]["steering"]["align_learn_swings"] = (
        ALIGN_LEARN_SWINGS if robot.motor_spread.any else 0
    )
    tuned["controllers"]["default"]["align_pid"]["integral_limit"] = (
        ALIGN_INTEGRAL_LIMIT_RAD_S if robot.motor_spread.any else 0.0
    )
    tuned["controllers"]["default"]["retry"] = {"retry_corridor_hold_s": 0.0}
    tuned["controllers"]["default"]["corner"] = {"end_wall_band_mm": 0.0}
    tuned["controllers"]["default"]["stop"]["distance_tolerance_mm"] = STOP_TOLERANCE_MM
    # (without a spread the tuned loops' offsets sit at the dead zones, as the pulses need)
    pulse = None if robot.motor_spread.any else trim_pulse(robot, tuned)
    if robot.motor_spread.any:
        # motors drawn per trial: pulses fitted to the nominal motors under the loops tuned
        # for them (the spread's offsets lie below the dead zones a pulse from rest must pass),
        # however far its nominal motors' stops scatter (their brakes start above the dead
        # zone for the draws stronger than the fit, wheels.<side>.motor_gain_sd, which brakes
        # the fit itself harder: vc200.yaml's scatter 0.0102 -> 0.0148 rad)
        nominal = replace(robot, motor_spread=MotorSpread())
        fitted = _tuned(nominal, requested_s, sensor)[2]
        if fitted is not None:
            tuned["controllers"]["default"]["trim"].update(
                trim_enabled=True,
                **_fitted_pulse(fitted),
                trim_max_pulses=SPREAD_TRIM_PULSES,
                trim_timeout_s=SIDESTEP_TRIM_S,
                trim_distance_band_mm=SPREAD_SIDESTEP_BAND_MM,
            )
            # ... and an L still landing at the end wall docks (then trimmed) as far off as a
            # sidestep takes out (measured before the sidestep was made beyond
            # SPREAD_SIDESTEP_BAND_MM, vc200.yaml, 1000 L trials, seeds 0 / 1 / 2: docked 997 /
            # 988 / 990 against 991 / 978 / 986 within the stop's band, p95 3.1-3.2 mm against
            # 3.1)
            tuned["controllers"]["default"]["corner"] = {"end_wall_band_mm": SIDESTEP_MAX_MM}
            _trim_horizon(tuned, SIDESTEP_TRIM_S)
            # ... and its slow draws' alignment swings past the retry corridor and back
            # before they learn to swing less (SPREAD_RETRY_HOLD_S)
            retry = {"retry_corridor_hold_s": SPREAD_RETRY_HOLD_S}
            tuned["controllers"]["default"]["retry"] = retry
            return tuned, scatter, None
    if 2.0 * scatter > TRIM_REACH_RAD:
        # trimmed at rest from a loose stop band; with pulses fitted to the motors where they
        # are drawn from none (TrimConfig's default pulse, 0 dead steps, was dead on the
        # identified motors: their driver's ramp does not pass their dead zone in one step,
        # and 112 of 200 straight trials spent all 12 pulses at 0.021 rad p95; fitted, 0.008)
        trim = tuned["controllers"]["default"]["trim"]
        trim["trim_enabled"] = True
        if pulse is not None:
            trim.update(_fitted_pulse(pulse))
            trim.update(_sidestep(tuned))
        tuned["controllers"]["default"]["retry"] = {"retry_corridor_hold_s": RETRY_HOLD_S}
        return tuned, scatter, pulse
    if pulse is not None and pulse.scatter_rad < PULSE_CERTAIN * pulse.turn_per_step_rad:
        # a precise stop, and pulses that turn the robot as fitted: trimmed where the stop
        # leaves it outside its band, each robot's pulses rescaled to its motors as they are
        tuned["controllers"]["default"]["trim"].update(
            trim_enabled=True,
            trim_stop_angle_rad=TUNED_ANGLE_TOLERANCE_RAD,
            **_fitted_pulse(pulse),
        )
    return tuned, scatter, pulse


def _sidestep(tuned: Dict[str, Any]) -> Dict[str, Any]:
    """The sidestep at rest (SIDESTEP_BAND_MM) of a robot whose stops scatter: its trim's
    settings; the stop band, the end wall's and the simulator's horizon set in ``tuned``."""
    default = tuned["controllers"]["default"]
    default["stop"]["distance_tolerance_mm"] = SIDESTEP_BAND_MM
    default["corner"] = {"end_wall_band_mm": SIDESTEP_MAX_MM}
    _trim_horizon(tuned, SIDESTEP_TRIM_S)
    return {"trim_distance_band_mm": SIDESTEP_BAND_MM, "trim_timeout_s": SIDESTEP_TRIM_S}


def _trim_horizon(tuned: Dict[str, Any], trim_s: float) -> None:
    """The simulator's horizon in ``tuned`` (``sim.max_time_s``) for a trim of ``trim_s``: at
    least the moving phases' timeouts and the trim's together."""
    failure = FailureConfig()
    phases = failure.approach_timeout_s + failure.align_timeout_s + failure.final_timeout_s
    tuned["sim"] = {"max_time_s": max(SimConfig().max_time_s, phases + trim_s)}


def _fitted_pulse(pulse: TrimPulse) -> Dict[str, Any]:
    """The trim's pulses (TrimConfig) as ``pulse`` fits them, rescaled per robot by what its
    pulses turn it (``trim_learn``)."""
    return {
        "trim_dead_steps": pulse.dead_steps,
        "trim_turn_per_step_rad": round(pulse.turn_per_step_rad, 5),
        "trim_learn": True,
    }


def tune_profile(
    profile: Path,
    out: Path,
    response_s: float = DEFAULT_RESPONSE_S,
    force: bool = False,
) -> Noted:
    """Write ``out``: ``profile`` (its header comments and settings) with the default
    controller tuned for its motors (the robot as ``--config profile`` resolves it, ``base:``
    included). Returns the tune (``noted_controller``)."""
    import yaml

    from nodes.sim.settings import load_config

    profile, out = Path(profile), Path(out)
    if not profile.is_file():
        raise DockingError(f"PROFILE {profile}: no such file")
    if out.resolve() == profile.resolve() and not force:
        raise DockingError(f"-o {out}: is PROFILE itself; pass --force to rewrite it in place")
    refuse_existing(out, force)
    data = read_yaml(profile)
    config = load_config(profile)
    robot = config.sim.robot
    if _drive(robot) == _drive(RobotConfig()):
        raise DockingError(
            f"PROFILE {profile}: its motors (sim.robot.left_motor/right_motor and "
            "actuation_delay_s, base: included) are the built-in robot's, for which the fixed "
            "defaults are made; give a robot profile with its own motors (agv-sim calibrate "
            "writes one)"
        )
    noted = noted_controller(robot, response_s, config.sim.pololu)
    tuned, note = noted.tuned, noted.note
    header = [line for line in _leading_comments(profile.read_text()) if not line.startswith(NOTE)]
    if isinstance(data.get("base"), str):  # still the same file, seen from out's folder
        base = (profile.parent / data["base"]).resolve()
        data["base"] = os.path.relpath(base, out.resolve().parent)
    # (the profile's own trim is tune's to write: none of an earlier tune's keys stays)
    data.get("controllers", {}).get("default", {}).pop("trim", None)
    body = yaml.safe_dump(merge(data, tuned), sort_keys=True)
    write_text(out, "\n".join(header + note) + "\n" + body)
    return noted


def _drive(robot: RobotConfig) -> Tuple[MotorConfig, MotorConfig, float]:
    """What of a robot the tuning reads."""
    return robot.left_motor, robot.right_motor, robot.actuation_delay_s


def tuned_note(
    response_s: float,
    scatter_rad: Optional[float] = None,
    verdict: str = "",
) -> List[str]:
    """The header lines that say a profile's default controller was tuned (TUNED_NOTE), and
    with ``scatter_rad`` (``stop_scatter_rad``) how far its stops scatter the heading and
    the ``verdict`` on it (``scatter_verdict``)."""
    lines = [
        line.format(response=response_s, margin=TAIL_MARGIN_MM, coast=COAST_REFERENCE_S)
        for line in TUNED_NOTE
    ]
    if scatter_rad is not None:
        lines += [
            NOTE + f"a stop scatters the heading by {scatter_rad:.4f} rad (sd: the wheels' speed "
            "noise over its",
            NOTE + "run-on, pipeline/tune.py stop_scatter_rad; without the motors' spread):",
            *(NOTE + line for line in textwrap.wrap(verdict, 88)),
        ]
    return lines


def scatter_verdict(
    scatter_rad: float, trim: Optional[Dict[str, Any]] = None, drawn: bool = False
) -> str:
    """What a stop that scatters the heading by ``scatter_rad`` (sd) leaves of the tuned angle
    tolerance: the dockings' angle at rest reaches about the larger of twice the scatter and
    the tolerance, p95 (measured with agv-sim run, 1000 straight trials: 0.0087 predicted and
    0.0094 run on vc200-nominal.yaml, 0.122 and 0.117 on vc200-identified.yaml at 1.12 rad/s, both
    stopping while moving); and what the tuned ``trim`` (``controllers.default.trim``) does
    about it (``drawn``: for motors drawn per trial)."""
    p95 = 2.0 * scatter_rad
    expected = max(p95, TUNED_ANGLE_TOLERANCE_RAD)
    beyond = (
        f", beyond the stop's {TUNED_ANGLE_TOLERANCE_RAD:g} rad band"
        if p95 > TUNED_ANGLE_TOLERANCE_RAD
        else ""
    )
    verdict = f"its dockings' angle at rest should reach about {expected:.4f} rad p95{beyond}"
    trim = trim or {}
    fitted = (
        f"pulses fitted to these motors ({trim.get('trim_dead_steps')} dead steps, "
        f"{trim.get('trim_turn_per_step_rad')} rad per step, rescaled per robot"
    )
    if trim.get("trim_enabled") and "trim_stop_angle_rad" in trim:
        verdict += (
            f"; a docking that comes to rest outside the band is trimmed there by {fitted}: "
            "controllers.default.trim; vc200-nominal.yaml: 0.008 rad p95)"
        )
    elif trim.get("trim_enabled") and drawn:
        band = trim.get("trim_distance_band_mm") or 0.0
        sidestep = (
            f", one more than {band:g} mm off its side setpoint sidesteps there" if band else ""
        )
        verdict += (
            "; its motors are drawn per trial, so a docking that comes to rest outside the band"
            f" is trimmed there by {fitted.replace('these', 'its nominal')}, up to"
            f" {trim.get('trim_max_pulses')} pulses{sidestep}: controllers.default.trim; an L"
            f" meeting its end wall within {SIDESTEP_MAX_MM:g} mm docks there:"
            " controllers.default.corner), a wheel its stop's brake turns backward halves its"
            " brake (wheels.<side>.brake_learn), one its brake slows too little doubles it"
            " (wheels.<side>.brake_boost_s), one whose speed swings quickly about its"
            " setpoint halves its PI gains (wheels.<side>.gain_learn_swings), each wheel's kp"
            " follows the motor its driving identifies (wheels.<side>.identify_motor) and a"
            " robot that swings about the wall's angle halves its alignment PID"
            " (controllers.default.steering.align_learn_swings; vc200.yaml: ~0.009 rad p95)"
        )
    elif trim.get("trim_enabled"):
        pulses = (
            f"by {fitted}; vc200-identified.yaml: ~0.008 rad p95)"
            if trim.get("trim_learn")
            else "(TrimConfig's default pulses: ~0.021 rad p95 on vc200-identified.yaml)"
        )
        if trim.get("trim_distance_band_mm"):
            pulses += (
                f", a docking more than {trim['trim_distance_band_mm']:g} mm off its side"
                " setpoint sidesteps there (four pivots at rest; vc200-identified.yaml: p95"
                " 2.9 mm on both walls)"
            )
        verdict += (
            f"; so the heading is trimmed at rest (controllers.default.trim) {pulses},"
            f" and a retry backs it off only after {RETRY_HOLD_S:g} s outside its corridor"
            " (controllers.default.retry)"
        )
    return verdict + "."


class Noted(NamedTuple):
    """A tune: the overrides, its header lines, its stop's heading scatter [rad, sd] and what
    that leaves of its angle band."""

    tuned: Dict[str, Any]
    note: List[str]
    scatter_rad: float
    verdict: str  # (``scatter_verdict``)


def noted_controller(
    robot: RobotConfig,
    response_s: float = DEFAULT_RESPONSE_S,
    sensor: Optional[RangeSensorConfig] = None,
) -> Noted:
    """``tuned_controller``, its header lines (``tuned_note`` with ``stop_scatter_rad``) and
    that scatter."""
    tuned, scatter, _ = _tuned(robot, response_s, sensor)
    trim = tuned["controllers"]["default"].get("trim")
    drawn = robot.motor_spread.any
    response = wheel_response_s(robot, response_s)
    verdict = scatter_verdict(scatter, trim, drawn)
    return Noted(tuned, tuned_note(response, scatter, verdict), scatter, verdict)


def _leading_comments(text: str) -> List[str]:
    lines: List[str] = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line)
    return lines
