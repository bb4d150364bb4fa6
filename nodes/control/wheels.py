"""Per-wheel speed control: wheel speed setpoint [rad/s] + measured speed -> PWM command.

Legacy semantics, kept on purpose: a non-zero setpoint below the motor's minimum speed is
raised to it (motor dead band); a PID output whose sign opposes the commanded direction is cut
to 0; the dead-zone offset is added in the direction of motion; a zero setpoint commands PWM 0
and resets that wheel's PID.

``offset_trim`` (the default loops; off in the legacy ones) lets the PID trim the offset both
ways: the PWM is the offset plus the PID output in the direction of motion, floored at 0, so a
motor whose dead zone is below the offset can still run slowly (the legacy cut makes the offset
the least PWM a moving wheel gets). ``anti_windup`` (the same) keeps the integral inside what
the loop can command: from the output that floors the PWM at 0 (-offset with the trim, 0
without: an output opposing the motion is cut to PWM 0 anyway; with the trim, at most
``trim_range_pwm`` below the offset) up to ``pwm_limit - offset``. ``hold_integral`` (the
same) keeps the integral through a zero setpoint: a wheel held for a moment (the monitor's
hold on a missed reading, a retry's pause) resumes with the trim its motor needed, not from
the offset alone, which on a motor whose dead zone lies above the offset stalls it until the
integral has wound up again; it starts afresh when it resumes in the other direction. Off in
the fixed loops, whose offsets are the built-in motors' dead zones; a profile tuned by
``agv-sim tune`` (estimated dead zones) turns it on. ``stall_ramp_pwm_s`` (0, off, in the
fixed loops) raises a stalled wheel's integral (told to move, measured below
``stall_speed_rad_s``, or below ``stall_fraction`` of its setpoint) by that much per second on
top of the PID's own, so a motor whose dead zone lies above the offset starts soon however small
its ki; a profile whose dead zones are uncertain gets its offsets below them and this ramp from
``agv-sim tune``. ``dead_zone_search`` (off in the fixed loops) goes with the ramp: a stalled
wheel that starts to turn goes back to between the last PWM that did not turn it and the next,
keeps the lower one as its integral's floor and halves its ramp (``nodes.control.deadzone``),
so a motor with a high gain above its dead zone (a VC200 fit: ~1 rad/s per PWM) starts near its
setpoint instead of at the ramp's overshoot. ``brake_pwm_per_rad_s`` (0, off, in the fixed and
legacy loops) brakes a wheel told to stop that still turns: the PWM opposes its motion, so a
motor that would coast for a second (a VC200 identified from its rides' commands) stops in a
few tenths, and ``brake_boost_s`` (0, off) boosts that brake where the wheel slows far slower
than that (a motor several times slower than the fit), and ``brake_creep_pwm_s`` (0, off)
raises a brake that, once the stop should be over, still only lets its wheel coast (a dead
zone read low). ``rein_pwm_s`` (0, off, in the fixed
and legacy loops) lowers the integral of a wheel far faster than asked (the monitor's runaway
threshold) at that rate: a motor far stronger than the fit turns a few PWM into several times
its setpoint.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional, Sequence, Tuple, Union

import numpy as np

from nodes.common.config import check_fields, non_negative, positive, require
from nodes.control.deadzone import DeadZoneSearch
from nodes.control.kinematics import REST_SPEED_RAD_S
from nodes.control.motorfit import MotorFit
from nodes.control.pid import (
    PID,
    ArrayLike,
    BoolArray,
    FloatArray,
    PIDConfig,
    clamp,
    one_step,
    per_loop,
    per_robot,
)

# a wheel this much faster than asked is reined in (WheelConfig.rein_pwm_s): the fault monitor's
# runaway threshold at its defaults (MonitorConfig overspeed_factor, overspeed_margin_rad_s)
REIN_FACTOR = 2.0
REIN_MARGIN_RAD_S = 2.0
# the driven dead zone's estimate (DrivenDeadZone): steps within this fraction of their
# setpoint count as steady, averaged over this long
STEADY_FRACTION = 0.2
DEAD_ZONE_AVERAGE_S = 0.5
# a braked wheel turning this fast against its motion was braked too hard
# (WheelConfig.brake_learn): above the encoders' and the speed noise's scatter at rest
BRAKE_REVERSE_RAD_S = 0.1
# WheelConfig.brake_boost_s: the most a stop's brake force is boosted by; the least speed a
# boosted stop begins at (a docking's stop, not the end of a trim pulse, whose wheel is still
# speeding up when it is braked); and the share of that speed a wheel may lag its ramp by
# (one near rest creeps on past the ramp's end)
BRAKE_BOOST_MAX = 16.0
BOOST_FROM_RAD_S = 2.0
BOOST_MARGIN = 0.15
# WheelConfig.brake_creep_pwm_s: a braked wheel that, slowing as it does, would take longer
# than this to come to rest is coasting, not braked
CREEP_HORIZON_S = 1.0
# WheelConfig.gain_learn_swings: a swing counts toward a run within this long of the one
# before (a loop's own limit cycle swings its wheel every 0.1-0.3 s, a steering's swing on a
# slow motor every few seconds); and the least share of its PI gains a wheel's swings leave
GAIN_SWING_S = 1.0
GAIN_SCALE_FLOOR = 0.125


@dataclass(frozen=True)
class WheelConfig:
    """One wheel's speed loop."""

    pid: PIDConfig = field(default_factory=PIDConfig)
    dead_zone_offset_pwm: float = non_negative(450.0)
    min_speed_rad_s: float = non_negative(2.5)
    pwm_limit: float = positive(1000.0)
    # First-order low-pass of the measured speed before the PID (0: none, the legacy loop).
    # The derivative term on quantised encoder speeds otherwise turns their noise into PWM.
    measurement_filter_s: float = non_negative(0.0)
    # the PID trims the offset both ways, and keeps its integral within the PWM range the loop
    # commands (module docstring)
    offset_trim: bool = False
    # ... down to this far below the offset (the integral's floor; the P and D terms may go
    # further, to PWM 0): the offset's own uncertainty, not the whole offset, so a wheel that
    # overran its setpoint does not unwind its integral all the way down
    trim_range_pwm: float = non_negative(150.0)
    anti_windup: bool = False
    hold_integral: bool = False
    # A stalled wheel (told to move, measured below stall_speed_rad_s) raises its integral by
    # this much PWM per second on top of the PID's own: a motor whose dead zone lies above the
    # offset starts within a fraction of a second however small ki is. 0: off (the fixed
    # loops); ``agv-sim tune`` sets it for a profile whose dead zones are uncertain.
    stall_ramp_pwm_s: float = non_negative(0.0)
    stall_speed_rad_s: float = positive(0.3)
    # ... or below this fraction of its setpoint (0: the stall speed alone): a wheel slowing
    # toward a stop it was not told (its PWM dipped below the dead zone) ramps before it stops
    stall_fraction: float = non_negative(0.0)
    # With the ramp: a stalled wheel that starts to turn goes back halfway between the last PWM
    # that did not turn it and the next, the lower its floor from then on, and halves its ramp
    # (nodes.control.deadzone); the search looks back past search_delay_s, the motor's command
    # delay. ``agv-sim tune`` turns it on with the ramp.
    dead_zone_search: bool = False
    search_delay_s: float = non_negative(0.0)
    # A wheel told to stop (setpoint 0) that still turns in its last direction of motion is
    # braked: the PWM opposes that motion by the offset (or, with the search, the least PWM
    # its start showed it needs, if more) plus this much per rad/s of its measured speed,
    # until it turns slower than REST_SPEED_RAD_S (then 0; a wheel is never pushed
    # backwards). 0: the PWM is 0 at once and the wheel coasts (the legacy and the fixed
    # loops); ``agv-sim tune`` sets it for a motor that coasts longer than its braked stop.
    brake_pwm_per_rad_s: float = non_negative(0.0)
    # ... and a motor gain above 0 [rad/s per PWM, the profile's fit] makes the brake oppose
    # the motion from the dead zone the wheel's driving showed instead: while it runs near its
    # setpoint, its PWM less its measured speed over this gain, averaged over
    # DEAD_ZONE_AVERAGE_S (``DrivenDeadZone``). A profile whose dead zones are uncertain sets
    # its offsets below them, where a brake from the offset leaves a wheel coasting for
    # seconds on a motor whose dead zone lies above it (the VC200 spread: a 0.3 rad turn
    # after the stop). 0: from the offset
    motor_gain_rad_s_per_pwm: float = non_negative(0.0)
    # ... whose reading is low for a motor stronger than that gain (it drives at less PWM
    # above its dead zone than the fit's gain asks for its speed): with this standard
    # deviation of the motors' log gain about it (the profile's spread), a stop's brake
    # starts from that reading plus what a motor one such deviation stronger reads it low by,
    # the wheel's driven speed over the gain times (1 - exp(-sd)). A brake inside the dead
    # zone only lets the wheel coast (the VC200 spread's strong draws, 2-5 PWM under: each
    # trim pulse coasted on for seconds, 0.05-0.15 rad). 0: from the reading
    motor_gain_sd: float = non_negative(0.0)
    # ... and a moving wheel more than this faster than its setpoint whose PWM has dropped
    # below the dead zone the brake starts from (its loop asks it to slow, but a PWM inside
    # the dead zone only lets it coast) is braked too, by the brake's gain times the excess:
    # a motor far slower than its loop was tuned for otherwise overruns its setpoint by
    # rad/s for as long as it coasts (the VC200 spread's slow draws: seconds). 0: off (the
    # fixed and legacy loops, and a profile without a spread: ``agv-sim tune``)
    overrun_brake_rad_s: float = non_negative(0.0)
    # ... and a wheel its stop's brake turned backward (faster than BRAKE_REVERSE_RAD_S
    # against its motion) halves its brake gain for the rest of the trial (once per stop): a
    # motor much stronger and quicker than the fit is braked past rest within the command
    # delay, every stop and every trim pulse the same way (the VC200 spread: draws 1.7 x the
    # fit's gain and 3 x quicker, a trim that turned each pulse back). False: the gain as set
    brake_learn: bool = False
    # ... and a braked wheel whose speed stays above a ramp from its speed when the stop
    # began (past the command delay, search_delay_s) to rest in twice this time doubles its
    # brake's force beyond the dead zone every quarter of this time it stays so (up to
    # BRAKE_BOOST_MAX x), and a boosted brake lets go once the wheel, slowing as it does, would
    # reach rest within twice the command delay (braked past rest, a slow motor rolls back for
    # seconds): a motor several times slower than the fit (the VC200 spread's lags of 4-8 s)
    # is braked as hard as its lag asks, where the fit's brake let it coast on for 150-250 mm
    # (into an L's end wall). ``agv-sim tune`` sets the braked lag it tunes for, with a
    # spread. 0: off
    brake_boost_s: float = non_negative(0.0)
    # ... and a stop's brake still holding its wheel after the command delay plus the fit's
    # lag (search_delay_s + motor_time_constant_s: its stop would be over by then), that at
    # the rate it slows (the boost's) would not come to rest within CREEP_HORIZON_S, raises
    # its force by this much PWM per second until the wheel rests (from 0 again at the next
    # stop): a brake from a dead zone read a PWM or two low lies inside the true one, where
    # it only lets the wheel coast, and a slow strong motor coasts on at a few tenths of a
    # rad/s for many seconds while its twin stands (the VC200 spread: trims at rest turned
    # 0.3 rad and aborted, 5 of the 22 failures in 16000 trials). ``agv-sim tune`` sets the
    # stall ramp's rate with a spread. 0: off
    brake_creep_pwm_s: float = non_negative(0.0)
    # A wheel more than REIN_FACTOR times as fast as asked, plus REIN_MARGIN_RAD_S (the
    # monitor's runaway at its defaults), lowers its integral, and with the search its floor,
    # by this much PWM per second on top of the PID's own: a motor far stronger than the loop
    # was tuned for, started past its dead zone, has only a few PWM between standing and
    # several times its setpoint, which its ki takes too long to give back. 0: off (the fixed
    # and legacy loops); ``agv-sim tune`` sets it with the stall ramp.
    rein_pwm_s: float = non_negative(0.0)
    # A moving wheel whose speed swings across its setpoint, from more than gain_swing_rad_s
    # above it to more than that below (or back), this many times in a row, each swing
    # within GAIN_SWING_S of the one before, halves its PI gains for the rest of the trial
    # (again after as many more, down to GAIN_SCALE_FLOOR; the integral it holds is kept): a
    # motor far quicker and stronger than the fit its gains were tuned for (the VC200 spread's
    # draws at 0.2-0.3 x the fit's lag and 1.3-2.4 x its gain) holds its loop in a limit
    # cycle at 2-5 Hz, 20-40 such swings in a row, that its steering cannot settle (ALIGN
    # timed out; a healthy docking swings at most 6 times in a row beyond 1 rad/s). The
    # swing's 1.5 rad/s is ten times the VC200 profile's speed noise (docked of 3000 trials
    # per wall, straight / L: 2981 / 2982 at 1.5, 2982 / 2980 at 2, 2982 / 2977 at 1, 2974
    # straight at 0.75; off 2975 / 2977); ``agv-sim tune`` widens it to 4 sd of a noisier
    # profile's speed noise (noise is no swing). 0: off (the fixed and legacy loops);
    # ``agv-sim tune`` sets it with a spread.
    gain_learn_swings: int = non_negative(0)
    gain_swing_rad_s: float = positive(1.5)
    # The wheel's motor identified from its own driving (nodes.control.motorfit): its
    # acceleration per PWM, fitted by least squares over its driven steps above its dead zone,
    # raises kp by the profile's over the fitted one where that is weaker (shrunk toward 1 by
    # two standard errors, at most 8 x): lambda tuning's kp for the identified motor, where
    # the profile's fit is this motor_gain_rad_s_per_pwm and motor_time_constant_s. A motor
    # several times slower and weaker than the fit its loop was tuned for answers that much
    # later, and the steering above it swings (the VC200 spread's slow draws: 11 of the 14
    # draws in 6000 trials that did not dock). False: the gains as set (the fixed and legacy
    # loops; ``agv-sim tune`` turns it on with a spread)
    identify_motor: bool = False
    motor_time_constant_s: float = non_negative(0.0)

    def __post_init__(self) -> None:
        check_fields(self)
        require(
            self.dead_zone_offset_pwm < self.pwm_limit,
            "dead_zone_offset_pwm",
            "must be below pwm_limit",
        )
        require(self.stall_fraction < 1.0, "stall_fraction", "must be below 1")
        require(
            not self.dead_zone_search or self.stall_ramp_pwm_s > 0,
            "dead_zone_search",
            "needs stall_ramp_pwm_s > 0 (the ramp whose climb it brackets)",
        )
        require(
            self.brake_creep_pwm_s == 0
            or (self.brake_boost_s > 0 and self.motor_time_constant_s > 0),
            "brake_creep_pwm_s",
            "needs brake_boost_s > 0 (the slowing it reads is the boost's) and the fit's "
            "motor_time_constant_s > 0 (how long a stop takes)",
        )
        require(
            not self.identify_motor
            or (self.motor_gain_rad_s_per_pwm > 0 and self.motor_time_constant_s > 0),
            "identify_motor",
            "needs the fit's motor_gain_rad_s_per_pwm > 0 and motor_time_constant_s > 0 (the "
            "motor its gains were tuned for)",
        )


class DrivenDeadZone:
    """Each wheel's dead zone as its driving shows it (WheelConfig.motor_gain_rad_s_per_pwm):
    at steady motion a first-order motor turns at its gain times the PWM above its dead zone,
    so the PWM less the speed over the gain is the dead zone. Averaged (over
    DEAD_ZONE_AVERAGE_S) over the steps that run within STEADY_FRACTION of a non-zero
    setpoint with a PWM in the direction of motion; NaN until the first such step of a
    trial. A high-gain motor (a VC200 fit: 0.23 rad/s per PWM) drives within ~10 PWM of its
    dead zone, which a profile's spread leaves uncertain by tens: the gain's own uncertainty
    moves this estimate by a few PWM."""

    def __init__(self, gain: FloatArray, shape: Tuple[int, ...]) -> None:
        gain = np.asarray(gain, dtype=float)  # (one per wheel configuration: broadcasts)
        self._on = gain > 0
        self._gain = np.where(self._on, gain, 1.0)
        self.dead_zone_pwm = np.full(shape, np.nan)
        self.speed_rad_s = np.zeros(shape)  # the speed it drove at, averaged alike

    def arm(self, mask: np.ndarray) -> None:
        """A new trial: its motors may be others."""
        self.dead_zone_pwm[mask] = np.nan
        self.speed_rad_s[mask] = 0.0

    def take(self, index: np.ndarray) -> None:
        self.dead_zone_pwm = self.dead_zone_pwm[index]
        self.speed_rad_s = self.speed_rad_s[index]

    def observe(
        self, pwm: FloatArray, target: FloatArray, measured_rad_s: FloatArray, dt_s: ArrayLike
    ) -> None:
        """Fold in this step's PWM and measured speed where the wheel runs steadily."""
        speed = np.abs(target)
        steady = (
            self._on
            & (speed > 0)
            & (pwm * target > 0)
            & (np.abs(measured_rad_s - target) <= STEADY_FRACTION * speed)
        )
        if not np.any(steady):
            return
        seen = np.abs(pwm) - np.abs(measured_rad_s) / self._gain
        alpha = dt_s / (DEAD_ZONE_AVERAGE_S + dt_s)
        old = self.dead_zone_pwm
        mixed = np.where(np.isfinite(old), old + alpha * (seen - old), seen)
        self.dead_zone_pwm = np.where(steady, np.maximum(mixed, 0.0), old)
        last = self.speed_rad_s
        averaged = np.where(np.isfinite(old), last + alpha * (speed - last), speed)
        self.speed_rad_s = np.where(steady, averaged, last)

    def margin_pwm(self, gain_sd: FloatArray) -> FloatArray:
        """How far below its dead zone a motor ``gain_sd`` (log) stronger than the gain reads:
        the driven speed over the gain times (1 - exp(-gain_sd)); 0 before a steady step."""
        margin: FloatArray = self.speed_rad_s / self._gain * (1.0 - np.exp(-gain_sd))
        return margin


def _default(kp: float, offset: float) -> WheelConfig:
    """A default wheel loop: a 30 ms speed filter, offset trim and anti-windup."""
    pid = PIDConfig(kp, 5.0, 0.1, -1000.0, 1000.0)
    return WheelConfig(pid, offset, measurement_filter_s=0.03, offset_trim=True, anti_windup=True)


def _right_default() -> WheelConfig:
    return _default(6.0, 450.0)


def _left_default() -> WheelConfig:
    return _default(5.0, 480.0)


def legacy_wheels() -> WheelControlConfig:
    """The original robot's wheel loops: the same gains, no measurement filter, the legacy
    output stage (no offset trim, no anti-windup)."""
    base = WheelControlConfig()

    def legacy(wheel: WheelConfig) -> WheelConfig:
        return replace(
            wheel,
            measurement_filter_s=0.0,
            offset_trim=False,
            anti_windup=False,
            hold_integral=False,
        )

    return WheelControlConfig(left=legacy(base.left), right=legacy(base.right))


@dataclass(frozen=True)
class WheelControlConfig:
    """Both wheels' speed loops (legacy gains and offsets, a 30 ms measurement filter, offset
    trim and anti-windup)."""

    left: WheelConfig = field(default_factory=_left_default)
    right: WheelConfig = field(default_factory=_right_default)


def apply_min_speed(setpoint_rad_s: FloatArray, min_speed_rad_s: ArrayLike) -> FloatArray:
    """Raise non-zero setpoints below ``min_speed_rad_s`` in magnitude to it (keeps the sign)."""
    small = (setpoint_rad_s != 0.0) & (np.abs(setpoint_rad_s) < min_speed_rad_s)
    result: FloatArray = np.where(small, np.sign(setpoint_rad_s) * min_speed_rad_s, setpoint_rad_s)
    return result


class WheelController:
    """Speed loop of one wheel for N robots (arrays (N,)); given a sequence of K wheel
    configurations, of K wheels per robot (arrays (N, K), column j running configuration j)
    in the same numpy operations."""

    def __init__(self, config: Union[WheelConfig, Sequence[WheelConfig]], n: int) -> None:
        if isinstance(config, WheelConfig):
            self.pid = PID(config.pid, n)
        else:
            self.pid = PID([c.pid for c in config], n)
        fields = (
            "dead_zone_offset_pwm",
            "min_speed_rad_s",
            "pwm_limit",
            "measurement_filter_s",
            "offset_trim",
            "trim_range_pwm",
            "anti_windup",
            "hold_integral",
            "stall_ramp_pwm_s",
            "stall_speed_rad_s",
            "stall_fraction",
            "dead_zone_search",
            "search_delay_s",
            "brake_pwm_per_rad_s",
            "rein_pwm_s",
            "motor_gain_rad_s_per_pwm",
            "overrun_brake_rad_s",
            "brake_learn",
            "brake_boost_s",
            "gain_learn_swings",
            "gain_swing_rad_s",
            "motor_gain_sd",
            "identify_motor",
            "motor_time_constant_s",
            "brake_creep_pwm_s",
        )
        shape, values = per_loop(config, WheelConfig, n, *fields)
        self.dead_zone_offset_pwm, self.min_speed_rad_s, self.pwm_limit, self.filter_s = values[:4]
        # the wheels whose PID trims the offset both ways, and those with anti-windup
        self._trim = np.asarray(values[4], dtype=bool)
        self._trim_range = values[5]
        self._windup_guard = np.asarray(values[6], dtype=bool)
        self._any_guard = bool(self._windup_guard.any())
        self._hold = np.asarray(values[7], dtype=bool)
        self._any_hold = bool(self._hold.any())
        self._stall_ramp, self._stall_speed, self._stall_fraction = values[8:11]
        self._any_ramp = bool(np.any(np.asarray(self._stall_ramp) > 0))
        self.search = DeadZoneSearch(np.asarray(values[11], dtype=bool), values[12], shape)
        self._delay_s = np.asarray(values[12], dtype=float)  # the motor's command delay
        self._brake = values[13]
        self._any_brake = bool(np.any(np.asarray(self._brake) > 0))
        self._rein = values[14]
        self._any_rein = bool(np.any(np.asarray(self._rein) > 0))
        self._any_search = self._any_ramp and self.search.any
        # the dead zones a brake reads from the driving (motor_gain_rad_s_per_pwm; None: off)
        gain = np.asarray(values[15], dtype=float)
        self.driven = DrivenDeadZone(gain, shape) if np.any(gain > 0) else None
        self._overrun = values[16]
        self._any_overrun = bool(np.any(np.asarray(self._overrun) > 0))
        # with the learning: each wheel's brake gain over the set one, whether its brake has
        # acted since it was told to stop, and whether it has been halved in this stop
        self._learn = np.asarray(values[17], dtype=bool)
        self._any_learn = bool(self._learn.any())
        self.brake_scale = np.ones(shape)
        self._stop_braked = np.zeros(shape, dtype=bool)
        self._halved = np.zeros(shape, dtype=bool)
        # with the boost: its time, how long this stop has braked, the speed it began at, and
        # its brake force's factor in this stop
        self._boost_s = np.asarray(values[18], dtype=float)
        self._any_boost = bool(np.any(self._boost_s > 0))
        self._braked_s = np.zeros(shape)
        self._brake_from = np.zeros(shape)
        self.boost = np.ones(shape)
        self._last_along = np.zeros(shape)
        self._decel = np.zeros(shape)  # rad/s^2, smoothed over a few steps
        self.released = np.zeros(shape, dtype=bool)  # a boosted brake let go in this stop
        # with the gain learning: each wheel's share of its PI gains, the side of its setpoint
        # it last swung to (0: none yet), its swings in a row and the time since its last one
        self._gain_swings = np.asarray(values[19], dtype=np.int64)
        self._gain_swing = np.asarray(values[20], dtype=float)
        self._gain_sd = np.asarray(values[21], dtype=float)
        self._any_gain_learn = bool(np.any(self._gain_swings > 0))
        self.gain_scale = np.ones(shape)
        self._swing_side = np.zeros(shape)
        self._swings = np.zeros(shape, dtype=np.int64)
        self._since_swing_s = np.full(shape, np.inf)
        # with the identification: the motor's fit and the PI gains it was tuned with
        on = np.asarray(values[22], dtype=bool)
        delay = float(np.max(self._delay_s))
        self.motor = MotorFit(on, gain, values[23], delay, float(np.max(self.pwm_limit)), shape)
        self._tuned_kp = self.pid.kp
        # with the creep: its rate, when it may begin in a stop, and what it has added
        self._creep_rate = np.asarray(values[24], dtype=float)
        self._any_creep = bool(np.any(self._creep_rate > 0))
        self._creep_after_s = self._delay_s + np.asarray(values[23], dtype=float)
        self.creep = np.zeros(shape)
        self.direction = np.zeros(shape)  # each wheel's last direction of motion (0: none yet)
        self._filtering = np.asarray(self.filter_s) > 0  # the wheels with a speed filter
        self._any_filter, self._all_filter = (
            bool(self._filtering.any()),
            bool(self._filtering.all()),
        )
        self.filtered = np.full(shape, np.nan)

    def reset(self, mask: np.ndarray) -> None:
        """Start the robots in ``mask`` (N,), or the single wheels in a mask of the state's
        shape, afresh: PID and speed filter."""
        self.pid.reset(mask)
        self.filtered[mask] = np.nan
        self.search.reset(mask)

    def arm(self, mask: np.ndarray) -> None:
        """``reset``, and the next step is a trial's first (PIDConfig.first_dt_s)."""
        self.reset(mask)
        self.pid.arm(mask)
        self.direction[mask] = 0.0
        self.brake_scale[mask] = 1.0
        self._stop_braked[mask] = False
        self._halved[mask] = False
        self._braked_s[mask] = 0.0
        self.boost[mask] = 1.0
        self._decel[mask] = 0.0
        self.released[mask] = False
        self.creep[mask] = 0.0
        self.gain_scale[mask] = 1.0
        self._swing_side[mask] = 0.0
        self._swings[mask] = 0
        self._since_swing_s[mask] = np.inf
        self.search.arm(mask)
        if self.driven is not None:
            self.driven.arm(mask)
        if self.motor.any:
            self.motor.arm(mask)

    def take(self, index: np.ndarray) -> None:
        self.pid.take(index)
        self.filtered = self.filtered[index]
        self.direction = self.direction[index]
        self.brake_scale = self.brake_scale[index]
        self._stop_braked = self._stop_braked[index]
        self._halved = self._halved[index]
        self._braked_s, self._brake_from = self._braked_s[index], self._brake_from[index]
        self.boost = self.boost[index]
        self._last_along, self._decel = self._last_along[index], self._decel[index]
        self.released = self.released[index]
        self.creep = self.creep[index]
        self.gain_scale, self._swing_side = self.gain_scale[index], self._swing_side[index]
        self._swings, self._since_swing_s = self._swings[index], self._since_swing_s[index]
        self.search.take(index)
        if self.driven is not None:
            self.driven.take(index)
        if self.motor.any:
            self.motor.take(index)

    def _filter(self, measured_rad_s: FloatArray, dt_s: ArrayLike) -> FloatArray:
        if not self._any_filter:
            return measured_rad_s
        tau = self.filter_s
        alpha = dt_s / (tau + dt_s)
        prev = np.where(np.isfinite(self.filtered), self.filtered, measured_rad_s)
        self.filtered = prev + alpha * (measured_rad_s - prev)
        if self._all_filter:
            return self.filtered
        result: FloatArray = np.where(self._filtering, self.filtered, measured_rad_s)
        return result

    def compute_pwm(
        self, setpoint_rad_s: FloatArray, measured_rad_s: FloatArray, dt_s: ArrayLike
    ) -> FloatArray:
        """PWM command for this step, of the setpoints' shape."""
        moving = setpoint_rad_s != 0.0
        target = apply_min_speed(setpoint_rad_s, self.min_speed_rad_s)
        direction = np.sign(target)
        held = self.pid.integral.copy() if self._any_hold else None
        # a wheel told to stand starts afresh: PID and speed filter, as at a trial's start
        # (hold_integral: its integral is kept, below)
        self.reset(~moving)
        if held is not None:
            # ... and one that resumes the other way starts its integral afresh
            turned = self._hold & moving & (direction * self.direction < 0)
            self.pid.integral = np.where(turned, 0.0, self.pid.integral)
        measured = self._filter(measured_rad_s, dt_s)
        if self.motor.any:
            floor = self._least_pwm()  # (the fit's dead zone is sought from there up)
            self.motor.observe(measured_rad_s, direction, floor, self._stall_speed, one_step(dt_s))
            self.pid.kp = self._tuned_kp * self.motor.kp_scale
        setpoint = target
        if self._any_gain_learn:
            # (the PID's error scaled: its kp and ki, with the integral it holds as it is)
            scale = self._learn_gain(moving, target, measured_rad_s, dt_s)
            setpoint = np.where(scale < 1.0, measured + scale * (target - measured), target)
        out = self.pid(setpoint, measured, dt_s, active=moving)
        stalled = self._ramp(moving, target, direction, measured_rad_s, dt_s)
        if self._any_rein:
            self._rein_in(moving, target, direction, measured_rad_s, dt_s)
        if self._any_guard:
            self._bound_integral(direction)
        if held is not None:  # (the reset, and the bounds, zeroed a standing wheel's)
            self.pid.integral = np.where(self._hold & ~moving, held, self.pid.integral)
        offset = self.dead_zone_offset_pwm
        if stalled is not None and self._any_search:
            # (this step's output too: it was made from the integral before the search)
            before = self.pid.integral
            standing = moving & (np.abs(measured_rad_s) < self._stall_speed)
            step = one_step(dt_s)  # (the search's look-back counts whole steps)
            self.pid.integral = self.search.step(before, stalled, direction, offset, step, standing)
            out = out + (self.pid.integral - before)
        self.direction = np.where(moving, direction, self.direction)
        # legacy: an output opposing the motion is cut, else the offset is added
        cut = np.where(out * direction > 0.0, out + direction * offset, 0.0)
        # trim: the offset plus the output, floored at PWM 0 in the direction of motion
        trimmed = direction * np.maximum(direction * out + offset, 0.0)
        out = np.where(self._trim, trimmed, cut)  # (a standing wheel: direction 0, PWM 0)
        limit = self.pwm_limit
        result: FloatArray = clamp(out, -limit, limit)
        if self.driven is not None:
            self.driven.observe(result, target, measured_rad_s, dt_s)
        if self._any_brake:
            result = self._braked(result, moving, measured_rad_s, target, dt_s)
        if self.motor.any:
            self.motor.sent_pwm(result)
        return result

    def _least_pwm(self) -> FloatArray:
        """The least PWM known to turn each wheel: the offset, or the least PWM its start
        showed it needs where its loop searched (DeadZoneSearch.least_pwm), if more."""
        result: FloatArray = np.maximum(self.dead_zone_offset_pwm, self.search.least_pwm)
        return result

    def _braked(
        self,
        pwm: FloatArray,
        moving: BoolArray,
        measured_rad_s: FloatArray,
        target: FloatArray,
        dt_s: ArrayLike,
    ) -> FloatArray:
        """WheelConfig.brake_pwm_per_rad_s: the PWM of a wheel told to stop that still turns
        in its last direction of motion opposes it (within the PWM limit); with
        ``overrun_brake_rad_s``, so does that of a moving wheel that far faster than its
        setpoint ``target`` whose PWM no longer drives it, by the brake's gain times the
        excess; with ``brake_learn``, at the gain each wheel's stops have left."""
        along = self.direction * measured_rad_s  # (> 0: still turning the way it was driven)
        rate = np.asarray(self._brake)
        braking = ~moving & (rate > 0) & (along >= REST_SPEED_RAD_S)
        if self._any_learn:
            rate = rate * self._learnt(braking, moving, along)
        # from the dead zone (an offset set below an uncertain dead zone would not brake)
        base = self._least_pwm()
        if self.driven is not None:
            seen = self.driven.dead_zone_pwm
            base = np.where(np.isfinite(seen), seen, base)
        speed = along
        if self._any_overrun:
            # a moving wheel overrunning its setpoint whose PWM no longer drives it
            excess = along - np.abs(target)
            margin = np.asarray(self._overrun)
            overrun = moving & (rate > 0) & (margin > 0) & (excess > margin)
            overrun &= self.direction * pwm < base
            braking = braking | overrun
            speed = np.where(overrun, excess, along)
        if self.driven is not None:
            # (a stop's brake: from where a motor that much stronger than the fit is at rest)
            above = self.driven.margin_pwm(self._gain_sd)
            base = base + np.where(np.isfinite(seen) & ~moving, above, 0.0)
        excess = rate * speed
        if self._any_boost:
            excess = excess * self._boosted(braking & ~moving, moving, along, dt_s)
        if self._any_creep:
            base = base + np.where(moving, 0.0, self._crept(braking & ~moving, moving, along, dt_s))
        force = np.minimum(base + excess, self.pwm_limit)
        result: FloatArray = np.where(braking, -self.direction * force, pwm)
        return result

    def _boosted(
        self, braking: BoolArray, moving: BoolArray, along: FloatArray, dt_s: ArrayLike
    ) -> FloatArray:
        """WheelConfig.brake_boost_s: each wheel's brake force factor in this stop, doubled
        every quarter of its boost time that it stays above a ramp from the speed it began
        braking at to rest in twice that time, and 1 again once it is let go."""
        boost_s = np.where(self._boost_s > 0, self._boost_s, np.inf)
        first = braking & (self._braked_s == 0.0)
        self._brake_from = np.where(first, along, self._brake_from)
        self._braked_s = np.where(braking, self._braked_s + dt_s, self._braked_s)
        rate = np.where(first, 0.0, (self._last_along - along) / dt_s)
        self._decel = np.where(braking, 0.5 * (self._decel + rate), 0.0)
        self._last_along = along
        # (the ramp begins once the brake reaches the motor: search_delay_s, its command delay)
        late_s = np.maximum(self._braked_s - self._delay_s, 0.0)
        ramp = self._brake_from * np.maximum(0.0, 1.0 - late_s / (2.0 * boost_s))
        # (by more than a share of that speed: a wheel near rest creeps past the ramp's end;
        # and no more once it slows as fast as the ramp: the boost it has still reaches it)
        margin = BOOST_MARGIN * self._brake_from
        behind = braking & ~self.released & (along > ramp + margin)
        behind &= self._brake_from >= BOOST_FROM_RAD_S
        behind &= self._decel < self._brake_from / (2.0 * boost_s)
        grown = self.boost * 2.0 ** (dt_s / (0.25 * boost_s))
        self.boost = np.where(behind, np.minimum(grown, BRAKE_BOOST_MAX), self.boost)
        # a boost ends once the wheel would come to rest within twice the command delay at the
        # rate it slows now (what it commands reaches the motor that much later, its slowing
        # still growing): a slow motor braked past rest rolls back for seconds; the plain
        # brake takes it to rest
        horizon = 2.0 * (self._delay_s + dt_s)
        self.released |= braking & (self.boost > 1.0) & (along <= self._decel * horizon)
        # (a wheel not in a stop, e.g. one driven again and braked for overrunning, gets none)
        boost = np.where(self.released | ~braking, 1.0, self.boost)
        # a wheel driven again, or at rest, begins its next stop afresh
        afresh = moving | (along < REST_SPEED_RAD_S)
        self._braked_s = np.where(afresh, 0.0, self._braked_s)
        self.boost = np.where(afresh, 1.0, boost)
        self.released = self.released & ~afresh
        return boost

    def _crept(
        self, braking: BoolArray, moving: BoolArray, along: FloatArray, dt_s: ArrayLike
    ) -> FloatArray:
        """WheelConfig.brake_creep_pwm_s: what each wheel's stop adds to its brake at this
        step (its steps so far grew it); for the next one grown where the stop has braked
        past its fit's time and the wheel, at the rate the boost saw it slow, would not rest
        within CREEP_HORIZON_S, and 0 again once it is driven or at rest."""
        added = self.creep
        coasting = braking & (self._braked_s > self._creep_after_s)
        coasting &= along > np.maximum(self._decel, 0.0) * CREEP_HORIZON_S
        grown = self.creep + self._creep_rate * dt_s
        self.creep = np.where(coasting, grown, self.creep)
        self.creep = np.where(moving | (along < REST_SPEED_RAD_S), 0.0, self.creep)
        return added

    def _learnt(self, braking: BoolArray, moving: BoolArray, along: FloatArray) -> FloatArray:
        """WheelConfig.brake_learn: each wheel's brake gain scale, halved where its stop's
        brake has turned it backward."""
        self._stop_braked = ~moving & (self._stop_braked | braking)
        reversed_ = self._learn & self._stop_braked & ~self._halved
        reversed_ &= along < -BRAKE_REVERSE_RAD_S
        self.brake_scale = np.where(reversed_, 0.5 * self.brake_scale, self.brake_scale)
        self._halved = ~moving & (self._halved | reversed_)
        return self.brake_scale

    def _learn_gain(
        self, moving: BoolArray, target: FloatArray, measured_rad_s: FloatArray, dt_s: ArrayLike
    ) -> FloatArray:
        """WheelConfig.gain_learn_swings: each wheel's share of its PI gains, halved once its
        speed has swung across its setpoint that many times in a row, quickly."""
        error = np.sign(target) * (measured_rad_s - target)  # (> 0: faster than asked)
        swing = self._gain_swing
        side = np.where(error > swing, 1.0, np.where(error < -swing, -1.0, 0.0))
        beyond = moving & (side != 0.0) & (self._gain_swings > 0)
        self._since_swing_s = self._since_swing_s + dt_s
        swung = beyond & (self._swing_side != 0.0) & (side != self._swing_side)
        quick = self._since_swing_s <= GAIN_SWING_S
        self._swings = np.where(swung, np.where(quick, self._swings + 1, 0), self._swings)
        self._since_swing_s = np.where(swung, 0.0, self._since_swing_s)
        self._swing_side = np.where(beyond, side, self._swing_side)
        learnt = swung & (self._swings >= self._gain_swings)
        halved = np.maximum(0.5 * self.gain_scale, GAIN_SCALE_FLOOR)
        self.gain_scale = np.where(learnt, halved, self.gain_scale)
        self._swings = np.where(learnt, 0, self._swings)
        return self.gain_scale

    def _ramp(
        self,
        moving: BoolArray,
        target: FloatArray,
        direction: FloatArray,
        measured_rad_s: FloatArray,
        dt_s: ArrayLike,
    ) -> Optional[BoolArray]:
        """stall_ramp_pwm_s: the stalled wheels' integrals climb (at the search's scale);
        with the search, a wheel at its floor and faster than asked lowers the floor by as
        much. Returns the stalled wheels (None: no ramp)."""
        if not self._any_ramp:
            return None
        slowest = np.maximum(self._stall_speed, self._stall_fraction * np.abs(target))
        stalled: BoolArray = moving & (np.abs(measured_rad_s) < slowest)
        step = np.asarray(self._stall_ramp) * self.search.ramp_scale * dt_s
        self.pid.integral = self.pid.integral + np.where(stalled, direction * step, 0.0)
        if self._any_search:
            along = direction * self.pid.integral + self.dead_zone_offset_pwm
            fast = moving & (direction * measured_rad_s > direction * target)
            self.search.relax(fast & (along <= self.search.least_pwm + 1e-6), step)
        return stalled

    def _rein_in(
        self,
        moving: BoolArray,
        target: FloatArray,
        direction: FloatArray,
        measured_rad_s: FloatArray,
        dt_s: ArrayLike,
    ) -> None:
        """rein_pwm_s: a wheel far faster than asked lowers its integral (and its search
        floor) by that much per second."""
        limit = REIN_FACTOR * direction * target + REIN_MARGIN_RAD_S
        far = moving & (direction * measured_rad_s > limit)
        step = np.asarray(self._rein) * dt_s
        self.pid.integral = self.pid.integral - np.where(far, direction * step, 0.0)
        if self._any_search:
            self.search.relax(far, step)

    def _bound_integral(self, direction: FloatArray) -> None:
        """Anti-windup: the integral of the guarded moving wheels, in their direction of
        motion, within [-min(trim_range, offset) (trim) or 0, pwm_limit - offset]."""
        offset = np.asarray(self.dead_zone_offset_pwm)
        room = np.maximum(np.asarray(self.pwm_limit) - offset, 0.0)
        floor = np.where(self._trim, -np.minimum(self._trim_range, offset), 0.0)
        if self._any_search:  # (a wheel whose start showed its dead zone: not below it)
            floor = np.minimum(np.maximum(floor, self.search.least_pwm - offset), room)
        along = np.clip(direction * self.pid.integral, floor, room)
        # (a standing wheel's integral was reset to 0, which the bounds keep)
        self.pid.integral = np.where(self._windup_guard, direction * along, self.pid.integral)


class WheelPair:
    """Left and right wheel loops; ``compute_pwm`` returns (left, right)."""

    def __init__(self, config: WheelControlConfig, n: int) -> None:
        self.loops = WheelController((config.left, config.right), n)

    def take(self, index: np.ndarray) -> None:
        self.loops.take(index)

    def reset(self, mask: np.ndarray) -> None:
        self.loops.reset(mask)

    def arm(self, mask: np.ndarray) -> None:
        """A trial starts for the robots in ``mask`` (see WheelController.arm)."""
        self.loops.arm(mask)

    def compute_pwm(
        self, setpoints: FloatArray, measured: FloatArray, dt_s: ArrayLike
    ) -> FloatArray:
        """``setpoints`` and ``measured`` are (N, 2) [left, right] rad/s; returns (N, 2) PWM.
        ``dt_s``: the step's length, one for all or (N,) one per robot."""
        return self.loops.compute_pwm(setpoints, measured, per_robot(dt_s))
