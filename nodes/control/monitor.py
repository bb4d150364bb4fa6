"""Fault detection of the docking controller (batched, no ROS): is every input still alive and
telling the truth, and do the wheels do what they are told?

Per control step, for each robot docking:

- **watchdog**: a range channel that delivered nothing for ``stale_reading_s``, or a side
  channel whose last ``max_invalid_readings`` readings were all invalid (one, while the robot
  is faster than ``fast_speed_mm_s``), holds the wheels at 0 at once (the docking resumes
  when good readings come back); silent for ``sensor_fault_s``: ``sensor_fault``.
- **readings against odometry**: each side reading, and the forward readings while the robot
  is nearly parallel, must change as the wheel odometry says over the last
  ``consistency_window_s`` (the wall line seen then, moved by the odometry to now, predicts
  each reading); off by more than ``consistency_tolerance_mm`` (at least
  ``consistency_noise_sigmas`` times the sensor's noise sigma) for ``consistency_steps``
  steps: ``sensor_fault`` (a frozen sensor, a frozen or slipping encoder).
- **wheel tracking**: a wheel whose measured speed stays ``tracking_error_rad_s`` below a
  reference (its setpoint through a first-order lag of ``tracking_response_s``, a healthy
  wheel loop's response) and below ``tracking_fraction`` of its setpoint for
  ``tracking_time_s`` (a dead or stalled motor, a collision nobody reported; a wheel faster
  than asked, as the wheel loops overshoot at a start, or slower while its setpoint drops, is
  not one; nor one that starts from standing and has not followed its setpoint yet within
  ``tracking_start_s``, a wheel loop searching its motor's dead zone); a wheel that runs away,
  faster in its setpoint's direction than ``overspeed_factor`` times the larger of its
  setpoint and that reference plus ``overspeed_margin_rad_s``, for ``runaway_time_s`` (a
  motor far stronger than its loop was tuned for, a driver that runs on). Either stretch
  begins again when the wheel has moved ``tracking_progress_rad_s`` toward its setpoint from
  its furthest point in the stretch: a weak motor whose loop is still lifting its PWM, or a
  strong one being reined in, is slow, not stalled or running away (a stalled, dying or
  running-on motor never closes in, and is found as quickly as without it); a wheel loop whose
  PWM stops arriving for ``output_hold_s`` holds the wheels and sets the motor driver's stop
  input (``output_hold``; released when it comes back: a late PWM on a loaded machine is not a
  dead loop); for ``output_stale_s``, or one that stays bit-identical for
  ``frozen_output_steps`` steps while its input changes (a dead or hung wheel loop):
  ``tracking_fault``. A frozen encoder shows as odometry that disagrees with the readings.

``FaultMonitor.step`` returns which robots must hold still this step and which failed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from nodes.common.config import at_least_one, check_fields, non_negative, positive
from nodes.common.topics import FORWARD_CHANNELS, SIDE_CHANNELS
from nodes.control.geometry import SideSensorLayout
from nodes.control.kinematics import body_twist
from nodes.control.pid import ArrayLike, BoolArray, FloatArray, one_step
from nodes.control.wheels import apply_min_speed

# why a robot failed (FaultMonitor.reason), 0: none
REASONS = (
    "",
    "side sensor silent",
    "side reading disagrees with odometry",
    "forward reading disagrees with odometry",
    "wheel speed does not follow its setpoint",
    "wheel loop output stopped",
    "wheel loop output frozen",
    "wheel runs away from its setpoint",
)
(
    SILENT,
    SIDE_ODOMETRY,
    FORWARD_ODOMETRY,
    TRACKING,
    OUTPUT_STALE,
    OUTPUT_FROZEN,
    RUNAWAY,
) = range(1, 8)


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds of the fault checks (see the module docstring)."""

    enabled: bool = True
    stale_reading_s: float = positive(0.09)
    # ... for the laser sources (laser, fused): 1.5 scan periods at 7.66 Hz
    scan_stale_reading_s: float = positive(0.2)
    max_invalid_readings: int = at_least_one(2)
    # faster than this (body speed), one invalid side reading holds already: by the second
    # the robot would have gone too far to stop within the travel budget (README "Faults")
    fast_speed_mm_s: float = non_negative(150.0)
    sensor_fault_s: float = positive(0.5)
    consistency_window_s: float = positive(1.0)
    consistency_tolerance_mm: float = positive(25.0)
    # ... at least this many times the noise sigma of the range sensor read (25 mm suits the
    # pololu's 3.6 mm, not the tfmini's 20 mm); the sigmas are the sensors' specs
    consistency_noise_sigmas: float = non_negative(4.0)
    pololu_noise_sigma_mm: float = non_negative(3.6)
    tfmini_noise_sigma_mm: float = non_negative(20.0)
    # a laser source's readings come from a line fit to dozens of beams
    laser_noise_sigma_mm: float = non_negative(1.0)
    fused_noise_sigma_mm: float = non_negative(1.0)
    consistency_steps: int = at_least_one(10)
    # turning widens the tolerance (the median filter's lag varies with the sample phase, and
    # a turn moves the readings fastest): this much more per radian turned in the window,
    # either way (a swing out and back counts both), at most twice the yaw's range in it
    consistency_tolerance_per_rad_mm: float = non_negative(100.0)
    forward_check_max_angle_rad: float = positive(0.1)
    tracking_error_rad_s: float = positive(1.2)
    tracking_time_s: float = positive(0.1)
    # ... and below this fraction of its target: a wheel that follows a big setpoint step
    # slowly (the wheel loops' integrators take a while above the dead zone) is not stalled
    tracking_fraction: float = non_negative(0.6)
    tracking_response_s: float = positive(0.15)
    # a wheel that starts from standing is not stalled before this long unless it followed its
    # setpoint once since (0: no allowance, the fixed defaults): a wheel loop that searches
    # its motor's dead zone at the start (``agv-sim tune`` on a profile whose dead zones are
    # uncertain) takes that long to climb to it
    tracking_start_s: float = non_negative(0.0)
    # a wheel this many times faster than asked (and the margin more) runs away; the wheel
    # loops' start overshoot stays well inside (the legacy loops': 2.3 x the 2.5 rad/s asked)
    overspeed_factor: float = positive(2.0)
    overspeed_margin_rad_s: float = non_negative(2.0)
    # ... for this long (kept short: a wheel that runs away turns the robot fastest)
    runaway_time_s: float = positive(0.1)
    # a wheel short of its reference (or running away) that has moved toward its setpoint by
    # this much since its furthest point from it is slow (or being reined in), not stalled:
    # its stretch begins again (0: off; 10 x the encoders' 0.03 rad/s noise, which a dead
    # motor's readings never climb by)
    tracking_progress_rad_s: float = non_negative(0.3)
    output_hold_s: float = positive(0.04)
    output_stale_s: float = positive(0.1)
    frozen_output_steps: int = at_least_one(3)
    saturation_pwm: float = positive(1000.0)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass
class MonitorInputs:
    """What a driver tells the monitor each step besides the readings (arrays over N)."""

    arrived: BoolArray  # (N, 4) a range reading came on each channel since the last step
    misses: np.ndarray  # (N, 4) consecutive invalid readings per channel (MedianFilter.misses)
    pwm: FloatArray  # (N, 2) the wheel loop's last published PWM [left, right]
    pwm_arrived: BoolArray  # (N,) it published since the last step


HISTORY = 80  # steps of readings and odometry kept (1.6 s at 50 Hz)


def _cross(ax: FloatArray, ay: FloatArray, bx: FloatArray, by: FloatArray) -> FloatArray:
    result: FloatArray = ax * by - ay * bx
    return result


class FaultMonitor:
    """The checks for N robots."""

    def __init__(
        self,
        config: MonitorConfig,
        n: int,
        layout: SideSensorLayout,
        wheel_radius_mm: float,
        track_width_mm: float,
        min_wheel_speed_rad_s: float,
        measurement_lag_s: float,
        sensor: str = "pololu",
    ) -> None:
        self.config = config
        sigma_mm = getattr(config, f"{sensor}_noise_sigma_mm")
        self.tolerance_mm = max(
            config.consistency_tolerance_mm, config.consistency_noise_sigmas * sigma_mm
        )
        self.layout = layout
        self.wheel = (wheel_radius_mm, track_width_mm)
        self.min_wheel = min_wheel_speed_rad_s
        self.lag_s = measurement_lag_s
        self.n = n
        self.since_arrival = np.zeros((n, 4))
        self.since_miss = np.zeros((n, 4))  # since a channel's last invalid reading
        self.seen = np.zeros((n, 4), dtype=bool)  # the channel delivered since the start
        self.odometry = np.zeros((n, 4))  # x, y, yaw, yaw turned either way since the start
        self.readings = np.full((HISTORY, n, 4), np.nan)
        self.poses = np.full((HISTORY, n, 4), np.nan)
        self.pos = 0
        self.inconsistent = np.zeros((n, 2), dtype=np.int64)  # steps in a row: side, forward
        self.off_track_s = np.zeros((n, 2))
        self.runaway_s = np.zeros((n, 2))
        # (tracking_progress_rad_s) each wheel's furthest speed from its setpoint in its
        # current stretch short of it, and beyond it (signed: toward the setpoint is up)
        self.short_from = np.zeros((n, 2))
        self.beyond_from = np.zeros((n, 2))
        # (tracking_start_s) how long each wheel has been told to move, and whether it
        # followed its setpoint since
        self.driving_s = np.zeros((n, 2))
        self.followed = np.zeros((n, 2), dtype=bool)
        self.reference = np.zeros((n, 2))  # the speed a healthy wheel loop would have now
        self.output_age_s = np.zeros(n)
        self.output_hold = np.zeros(n, dtype=bool)  # the motor driver's stop input is due
        self.frozen_steps = np.zeros(n, dtype=np.int64)
        self.last_pwm = np.full((n, 2), np.nan)
        self.last_input = np.full((n, 2), np.nan)
        self.reason = np.zeros(n, dtype=np.int64)
        # how long a watched channel may be silent before sensor_fault (longer while a retry
        # backs off: ``forgive``)
        self.silence_limit_s = np.full(n, config.sensor_fault_s)

    _PER_ROBOT = (
        "since_arrival",
        "since_miss",
        "seen",
        "odometry",
        "inconsistent",
        "off_track_s",
        "runaway_s",
        "short_from",
        "beyond_from",
        "driving_s",
        "followed",
        "reference",
        "output_age_s",
        "output_hold",
        "frozen_steps",
        "last_pwm",
        "last_input",
        "reason",
        "silence_limit_s",
    )

    def reset(self, mask: BoolArray) -> None:
        """A docking starts for the robots in ``mask``."""
        self.since_arrival[mask] = 0.0
        self.since_miss[mask] = 0.0
        self.seen[mask] = False
        self.odometry[mask] = 0.0
        self.readings[:, mask] = np.nan
        self.poses[:, mask] = np.nan
        self.inconsistent[mask] = 0
        self.off_track_s[mask] = 0.0
        self.runaway_s[mask] = 0.0
        self.short_from[mask] = 0.0
        self.beyond_from[mask] = 0.0
        self.driving_s[mask] = 0.0
        self.followed[mask] = False
        self.reference[mask] = 0.0
        self.output_age_s[mask] = 0.0
        self.output_hold[mask] = False
        self.frozen_steps[mask] = 0
        self.last_pwm[mask] = np.nan
        self.last_input[mask] = np.nan
        self.reason[mask] = 0
        self.silence_limit_s[mask] = self.config.sensor_fault_s

    def forgive(self, mask: BoolArray, dt_s: ArrayLike, silence_s: float) -> None:
        """A retry backs off after a fault (``mask``): the fault is forgiven, not forgotten.
        A channel still silent keeps the wheels held and fails after ``silence_s`` more; the
        odometry checks start afresh (a spike or a slip no longer counts)."""
        limit = self.config.stale_reading_s + dt_s
        self.since_arrival = np.where(
            mask[:, None], np.minimum(self.since_arrival, limit), self.since_arrival
        )
        self.silence_limit_s[mask] = limit + silence_s
        self.odometry[mask] = 0.0
        self.readings[:, mask] = np.nan
        self.poses[:, mask] = np.nan
        self.inconsistent[mask] = 0
        self.off_track_s[mask] = 0.0
        self.runaway_s[mask] = 0.0
        self.short_from[mask] = 0.0
        self.beyond_from[mask] = 0.0
        self.reason[mask] = 0

    def take(self, index: np.ndarray) -> None:
        for name in self._PER_ROBOT:
            setattr(self, name, getattr(self, name)[index])
        self.readings = self.readings[:, index]
        self.poses = self.poses[:, index]
        self.n = len(index)

    def step(
        self,
        inputs: MonitorInputs,
        filtered: FloatArray,
        wheel_rad_s: FloatArray,
        setpoints: FloatArray,
        active: BoolArray,
        is_l: BoolArray,
        angle_rad: FloatArray,
        dt_s: ArrayLike,
    ) -> Tuple[BoolArray, BoolArray, BoolArray]:
        """One step: ``filtered`` (N, 4) median-filtered readings, ``wheel_rad_s`` measured
        speeds, ``setpoints`` the wheel setpoints sent last step, ``angle_rad`` the
        controller's angle estimate. Returns (hold, sensor_fault, tracking_fault) masks."""
        cfg = self.config
        none = np.zeros(self.n, dtype=bool)
        speed_mm_s = np.abs(self._record(filtered, wheel_rad_s, dt_s))
        if not cfg.enabled:
            return none, none, none
        self.since_arrival = np.where(inputs.arrived, 0.0, self.since_arrival + dt_s)
        self.seen |= inputs.arrived
        self.since_miss = np.where(inputs.misses > 0, 0.0, self.since_miss + dt_s)
        # a channel is watched once it delivered; the forward ones only at an L corner
        watched = self.seen.copy()
        watched[:, FORWARD_CHANNELS] &= is_l[:, None]
        stale = watched & (self.since_arrival > cfg.stale_reading_s + 1e-9)
        limit = np.where(speed_mm_s > cfg.fast_speed_mm_s, 1, cfg.max_invalid_readings)
        invalid = inputs.misses[:, SIDE_CHANNELS] >= limit[:, None]
        hold = active & (stale.any(axis=1) | invalid.any(axis=1))
        quiet = self.since_arrival > self.silence_limit_s[:, None]
        silent = active & (watched & quiet).any(axis=1)
        side_bad, forward_bad = self._consistency(is_l, angle_rad, dt_s)
        sensor_fault = silent | (active & (side_bad | forward_bad))
        off_track, runaway, stale_out, frozen = self._tracking(
            inputs, wheel_rad_s, setpoints, active, dt_s
        )
        tracking_fault = active & ~sensor_fault & (off_track | runaway | stale_out | frozen)
        hold = hold | self.output_hold
        for code, mask in (
            (OUTPUT_FROZEN, frozen),
            (OUTPUT_STALE, stale_out),
            (TRACKING, off_track),
            (RUNAWAY, runaway),
            (FORWARD_ODOMETRY, forward_bad),
            (SIDE_ODOMETRY, side_bad),
            (SILENT, silent),
        ):
            self.reason = np.where(active & mask & (self.reason == 0), code, self.reason)
        return hold, sensor_fault, tracking_fault

    def _record(self, filtered: FloatArray, wheel_rad_s: FloatArray, dt_s: ArrayLike) -> FloatArray:
        """Keep this step's readings and odometry; returns the axle speed [mm/s]."""
        v, w = body_twist(wheel_rad_s, *self.wheel)
        odo = self.odometry
        heading = odo[:, 2] + 0.5 * w * dt_s
        odo[:, 0] += v * np.cos(heading) * dt_s
        odo[:, 1] += v * np.sin(heading) * dt_s
        odo[:, 2] += w * dt_s
        odo[:, 3] += np.abs(w) * dt_s
        self.pos = (self.pos + 1) % HISTORY
        self.readings[self.pos] = filtered
        self.poses[self.pos] = odo
        return v

    def _back(self, steps: int) -> int:
        return (self.pos - steps) % HISTORY

    def _consistency(
        self, is_l: BoolArray, angle_rad: FloatArray, dt_s: ArrayLike
    ) -> Tuple[BoolArray, BoolArray]:
        """Readings that moved differently from what the odometry says, for
        ``consistency_steps`` steps in a row: (side, forward) masks."""
        cfg = self.config
        step = one_step(dt_s)
        window = max(1, int(round(cfg.consistency_window_s / step)))
        lag = int(round(self.lag_s / step))
        window = min(window, HISTORY - 1 - lag)
        now_r, then_r = self.readings[self.pos], self.readings[self._back(window)]
        # a channel with an invalid reading in the window (a dropout, a wall at the edge of
        # the range) has a median that lagged more than usual: not checked
        steady = self.since_miss >= (window + lag) * dt_s - 1e-9
        now_r = np.where(steady, now_r, np.nan)
        # the filtered readings lag the robot by about the measurement lag: compare them with
        # the odometry of that much earlier
        now_p, then_p = self.poses[self._back(lag)], self.poses[self._back(lag + window)]
        yaw0 = then_p[:, 2]
        c, s = np.cos(yaw0), np.sin(yaw0)
        dxw, dyw = now_p[:, 0] - then_p[:, 0], now_p[:, 1] - then_p[:, 1]
        dx, dy = c * dxw + s * dyw, -s * dxw + c * dyw  # motion in the robot frame of then
        dyaw = now_p[:, 2] - yaw0
        side = self._side_residual(then_r, now_r, dx, dy, dyaw)
        # (turned either way: a robot that swings out and back has a stale median filter at
        # both ends of the window however little its net turn; at most twice the yaw's range
        # in the window, the turn of one swing out and back: a wheel that oscillates, yawing
        # the robot to and fro many times by a little, widens it by its small range, not by
        # all its swings, which would hide a frozen reading)
        either = now_p[:, 3] - then_p[:, 3]
        yaws = self.poses[(self.pos - np.arange(lag, lag + window + 1)) % HISTORY, :, 2]
        swing = 2.0 * (np.fmax.reduce(yaws, axis=0) - np.fmin.reduce(yaws, axis=0))
        turned = np.minimum(either, swing)
        tolerance = self.tolerance_mm + cfg.consistency_tolerance_per_rad_mm * turned
        side_off = np.abs(side) > tolerance[:, None]
        side_off = np.where(np.isfinite(side), side_off, False).any(axis=1)
        fwd = FORWARD_CHANNELS
        parallel = (
            is_l
            & (np.abs(angle_rad) < cfg.forward_check_max_angle_rad)
            & (np.abs(dyaw) < 0.3 * cfg.forward_check_max_angle_rad)
        )
        forward = now_r[:, fwd] - (then_r[:, fwd] - dx[:, None])
        fwd_off = parallel & np.where(
            np.isfinite(forward), np.abs(forward) > self.tolerance_mm, False
        ).all(axis=1)
        self.inconsistent[:, 0] = np.where(side_off, self.inconsistent[:, 0] + 1, 0)
        self.inconsistent[:, 1] = np.where(fwd_off, self.inconsistent[:, 1] + 1, 0)
        bad = self.inconsistent >= cfg.consistency_steps
        return bad[:, 0], bad[:, 1]

    def _side_residual(
        self,
        then_r: FloatArray,
        now_r: FloatArray,
        dx: FloatArray,
        dy: FloatArray,
        dyaw: FloatArray,
    ) -> FloatArray:
        """Each side reading now (N, 2) less the one predicted from the wall line seen then.

        Robot frame: x ahead, y toward the wall; the front side sensor sits ``behind_mm``
        behind the axle centre and ``lateral_mm`` toward the wall, the rear one
        ``spacing_mm`` further back; both beams point at the wall (+y)."""
        lay = self.layout
        xs = np.array([-lay.behind_mm, -lay.behind_mm - lay.spacing_mm])
        front, rear = then_r[:, SIDE_CHANNELS.start], then_r[:, SIDE_CHANNELS.start + 1]
        ax, ay = xs[1], lay.lateral_mm + rear  # wall points seen then
        bx, by = xs[0], lay.lateral_mm + front
        ex, ey = bx - ax, by - ay
        c, s = np.cos(dyaw), np.sin(dyaw)
        out = np.empty((len(dx), 2))
        for i in range(2):
            sx = dx + c * xs[i] - s * lay.lateral_mm  # the sensor now, in the frame of then
            sy = dy + s * xs[i] + c * lay.lateral_mm
            ux, uy = -s, c  # its beam
            with np.errstate(divide="ignore", invalid="ignore"):
                t = _cross(ax - sx, ay - sy, ex, ey) / _cross(ux, uy, ex, ey)
            out[:, i] = now_r[:, SIDE_CHANNELS.start + i] - t
        return out

    def _tracking(
        self,
        inputs: MonitorInputs,
        wheel_rad_s: FloatArray,
        setpoints: FloatArray,
        active: BoolArray,
        dt_s: ArrayLike,
    ) -> Tuple[BoolArray, BoolArray, BoolArray, BoolArray]:
        cfg = self.config
        target = apply_min_speed(setpoints, self.min_wheel)
        driving = active[:, None] & (setpoints != 0.0)
        gain = min(dt_s / cfg.tracking_response_s, 1.0)
        ref = np.where(driving, self.reference + gain * (target - self.reference), wheel_rad_s)
        self.reference = ref
        # short of the lagged reference and of the target itself: a wheel that slowed down
        # faster than the lag when its setpoint dropped is doing what it is told
        sign = np.sign(target)
        shortfall = np.minimum(sign * (ref - wheel_rad_s), sign * (target - wheel_rad_s))
        slow = sign * wheel_rad_s < cfg.tracking_fraction * sign * target
        off = driving & (shortfall > cfg.tracking_error_rad_s) & slow
        if cfg.tracking_start_s > 0:
            self.driving_s = np.where(driving, self.driving_s + dt_s, 0.0)
            self.followed = driving & (self.followed | ~slow)
            starting = ~self.followed & (self.driving_s < cfg.tracking_start_s - 1e-9)
            off &= ~starting
        closing, self.short_from = self._closing(
            off, self.off_track_s > 0, sign * wheel_rad_s, self.short_from
        )
        off &= ~closing
        self.off_track_s = np.where(off, self.off_track_s + dt_s, 0.0)
        off_track: BoolArray = np.asarray(
            (self.off_track_s >= cfg.tracking_time_s - 1e-9).any(axis=1)
        )
        # far faster than asked, and than the reference (a healthy wheel slowing down with
        # its setpoint is still near the reference)
        asked = np.maximum(sign * target, sign * ref)
        fast = sign * wheel_rad_s > cfg.overspeed_factor * asked + cfg.overspeed_margin_rad_s
        fast = driving & fast
        closing, self.beyond_from = self._closing(
            fast, self.runaway_s > 0, -sign * wheel_rad_s, self.beyond_from
        )
        fast &= ~closing
        self.runaway_s = np.where(fast, self.runaway_s + dt_s, 0.0)
        runaway: BoolArray = np.asarray((self.runaway_s >= cfg.runaway_time_s - 1e-9).any(axis=1))
        # the wheel loop's output: still arriving, and still answering its input
        self.output_age_s = np.where(inputs.pwm_arrived | ~active, 0.0, self.output_age_s + dt_s)
        stale = self.output_age_s > cfg.output_stale_s + 1e-9
        self.output_hold = active & (self.output_age_s > cfg.output_hold_s + 1e-9)
        error = target - wheel_rad_s
        # (an output at 0 or at its limit stays put by design)
        live = (inputs.pwm != 0.0) & (np.abs(inputs.pwm) < cfg.saturation_pwm)
        same_out = (inputs.pwm == self.last_pwm) & live
        input_moved = error != self.last_input
        frozen_now = (driving & same_out & input_moved).any(axis=1) & inputs.pwm_arrived
        changed = (inputs.pwm != self.last_pwm).any(axis=1)
        self.frozen_steps = np.where(
            frozen_now, self.frozen_steps + 1, np.where(changed, 0, self.frozen_steps)
        )
        self.last_pwm = np.where(inputs.pwm_arrived[:, None], inputs.pwm, self.last_pwm)
        self.last_input = error
        frozen: BoolArray = self.frozen_steps >= cfg.frozen_output_steps
        stale_out: BoolArray = np.asarray(stale)
        return off_track, runaway, stale_out, frozen

    def _closing(
        self, stretch: BoolArray, ongoing: BoolArray, speed: FloatArray, lowest: FloatArray
    ) -> Tuple[BoolArray, FloatArray]:
        """Which wheels of a ``stretch`` (short of their setpoint, or beyond it; ``ongoing``:
        since an earlier step) have moved toward it by tracking_progress_rad_s since their
        furthest point from it in the stretch (``speed``: each wheel's speed, signed so that
        toward the setpoint is up; ``lowest``: its lowest in the stretch so far), and that
        lowest now (such a wheel's stretch begins again, from its speed now)."""
        progress = self.config.tracking_progress_rad_s
        lowest = np.where(ongoing, np.minimum(lowest, speed), speed)
        closing: BoolArray = stretch & (speed > lowest + progress) & (progress > 0)
        return closing, np.where(closing, speed, lowest)

    def describe(self, i: int) -> Optional[str]:
        """Why robot ``i`` failed, in words (None if no check fired)."""
        code = int(self.reason[i])
        return REASONS[code] if code else None
