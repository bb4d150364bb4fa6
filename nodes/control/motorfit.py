"""Each wheel's motor identified from its own driving: the wheel loops' ``identify_motor``.

A profile whose motors are uncertain (``agv-sim calibrate``'s spread: a fit from 12-16 rides)
tunes its wheel loops for the fit: lambda tuning, ``kp = tau / (K (lam + theta))``, so that
above the motor's corner the loop's gain, kp times the motor's acceleration per PWM ``K /
tau``, is ``1 / (lam + theta)`` and the loop answers in ``lam + theta``. On a motor ``l``
times slower and ``g`` times weaker that gain is ``g / l`` as large (the VC200 spread's slow
draws: 3-8 x the lag at 0.5 x the gain, a loop 6-16 x slower than tuned), and the steering,
the stop and the trim above it, tuned for wheels that answer as the fit's, swing, overrun and
spin (11 of the 14 draws in 6000 trials that did not dock); on a motor far quicker and
stronger, the loop limit-cycles.

Above its dead zone a first-order motor follows ``dw/dt = (K (u - dz) - w) / tau``: over a step
of length ``dt`` (its own: a ROS node's steps are as long as its timer's wake-ups)

    (w[k+1] - w[k]) / dt = a w[k] + b u[k] + c,    a = -1 / tau,  b = K / tau,  c = -b dz,

where ``u[k]`` is the PWM at the motor over the step (the one sent the command delay earlier)
and ``b`` its acceleration per PWM (the step's mean slope: within 1 % of the exact response for
lags above 1 s at 50 Hz, 5 % at 0.2 s). ``MotorFit`` keeps the sums of the least squares of (a,
b, c) over every step a wheel was driven in its direction of motion (its speed beyond the stall
speed, both steps told the same way), by the PWM at the motor in bins of BIN_PWM, and fits them
every SOLVE_STEPS of its driven steps (not of a driver's calls: the ROS wheel node is called a
varying number of times before a trial's first driven step, and a fit solved on its calls left
ROS and headless runs of the same trial 5-30 mm of docking distance apart, against 0.02 mm)
over the steps above the dead zone: from the least PWM its start showed turns it, then from the
dead zone that fit finds, twice (GATE_PASSES; below its dead zone a motor coasts at another
lag, and those steps would pull the fit's ``b`` down: the spread's strong draws, driven within
3-6 PWM of their dead zones, read several times weaker). A weaker ``b`` raises kp by the
profile's ``b`` over the one fitted (``(K / tau) / b^``: the loop's gain above the corner back
at ``1 / (lam + theta)``), shrunk toward 1 by SHRINK_SES standard errors of ``b^`` (a fit not
yet sure of a motor far from the profile's raises kp only as far as it is sure), at most
MAX_SCALE times, after MIN_SAMPLES such steps (1 before). A stronger one leaves kp as tuned: a
quick strong draw's loop is gentled by its swings already (``WheelConfig.gain_learn_swings``
halves both gains, down to 1/8, where a wheel limit-cycles), and kp lowered as well left such
wheels 1-2 rad/s behind their setpoints for seconds, their heading overshooting into the wall
(VC200 spread, seed 0: 4 collisions in 2000 trials, 1 without). ki stays as tuned: the integral
time grows with the scale toward a slower motor's lag (lambda tuning of ki as well, ``1 / (K^
(lam + theta))``, docked 13 of the same 14 draws that kp alone docks 13 of, with the exact
motors). The integral is held in PWM, so a change of kp moves only the output's proportional
part. A new trial (``arm``) forgets the fit: its motors may be others.
"""

from __future__ import annotations

import math
from typing import Tuple

import numpy as np

from nodes.control.pid import ArrayLike, BoolArray, FloatArray

# the least steps of driving a fit needs; how many of its standard errors the scale is
# shrunk toward 1 by (module docstring)
MIN_SAMPLES = 50
SHRINK_SES = 2.0
# kp's scale stays within 1 and MAX_SCALE (module docstring)
MAX_SCALE = 8.0
# a motor this far from the fit's is no motor of the profile (a fit gone astray)
PLAUSIBLE = 20.0
# the driven steps' sums are kept by the PWM at the motor in bins this wide; each wheel's fit
# is solved every SOLVE_STEPS of its driven steps, its dead zone found in GATE_PASSES passes (each
# takes the steps above the dead zone the pass before found)
BIN_PWM = 4.0
SOLVE_STEPS = 10
GATE_PASSES = 2


class MotorFit:
    """The fit's state for wheels of ``shape`` (N, K): ``enabled``, the profile's gain
    ``gain_rad_s_per_pwm`` and lag ``time_constant_s`` per wheel (broadcastable), the command
    delay ``delay_s`` (counted in whole steps of the first step's length) and the PWM limit.
    ``kp_scale``: each wheel's kp over the tuned one; ``lag_s``, ``gain_rad_s_per_pwm`` and
    ``dead_zone_pwm``: the motor fitted so far (NaN before)."""

    def __init__(
        self,
        enabled: ArrayLike,
        gain_rad_s_per_pwm: ArrayLike,
        time_constant_s: ArrayLike,
        delay_s: float,
        pwm_limit: float,
        shape: Tuple[int, ...],
    ) -> None:
        self.enabled = np.asarray(enabled, dtype=bool)
        self.any = bool(self.enabled.any())
        self._gain = np.where(self.enabled, gain_rad_s_per_pwm, 1.0)
        self._lag = np.where(self.enabled, time_constant_s, 1.0)
        # each wheel's driven steps' sums by the PWM at the motor (bins of BIN_PWM): the
        # normal equations' matrix (9), right-hand side (3) and the targets' squares (1), so
        # that a fit takes only the steps above the dead zone it finds itself
        bins = int(math.ceil(pwm_limit / BIN_PWM)) + 1
        self.sums = np.zeros(shape + (bins, 13)) if self.any else np.zeros(shape + (0, 13))
        # each wheel's driven steps so far (its fit is solved every SOLVE_STEPS of them: on
        # its data alone, not on how often a driver calls it)
        self.samples = np.zeros(shape, dtype=np.int64)
        self._delay_s = delay_s
        # the last PWMs sent, oldest first (made at the first step, which gives its length)
        self.sent = np.zeros(shape + (0,))
        self._made = False
        self.last_speed = np.zeros(shape)
        self.last_direction = np.zeros(shape)  # 0: not driven at the last step
        self.kp_scale = np.ones(shape)
        self.lag_s = np.full(shape, np.nan)
        self.gain_rad_s_per_pwm = np.full(shape, np.nan)
        self.dead_zone_pwm = np.full(shape, np.nan)

    def arm(self, mask: np.ndarray) -> None:
        """A new trial for the robots in ``mask`` (N,): forget their fit."""
        for array in (self.sums, self.sent, self.last_speed, self.last_direction):
            array[mask] = 0.0
        self.samples[mask] = 0
        self.kp_scale[mask] = 1.0
        for array in (self.lag_s, self.gain_rad_s_per_pwm, self.dead_zone_pwm):
            array[mask] = np.nan

    def take(self, index: np.ndarray) -> None:
        for name in (
            "sums",
            "samples",
            "sent",
            "last_speed",
            "last_direction",
            "kp_scale",
            "lag_s",
            "gain_rad_s_per_pwm",
            "dead_zone_pwm",
        ):
            setattr(self, name, getattr(self, name)[index])

    def observe(
        self,
        measured_rad_s: FloatArray,
        direction: FloatArray,
        least_pwm: FloatArray,
        stall_speed_rad_s: ArrayLike,
        dt_s: float,
    ) -> None:
        """Fold in the step that ended now: the speed measured now after the one measured at
        the last step, under the PWM at the motor over it. ``direction``: each wheel's
        direction of motion now (0: told to stand); ``least_pwm``: the least PWM that turns
        it as its start showed (a fit takes no step below it)."""
        if not self._made:
            self.sent = np.zeros(self.last_speed.shape + (delay_steps(self._delay_s, dt_s) + 1,))
            self._made = True
        along = direction * measured_rad_s
        at_motor = self.last_direction * self.sent[..., 0]
        driven = self.enabled & (direction != 0.0) & (direction == self.last_direction)
        driven &= at_motor > 0.0
        driven &= (self.last_direction * self.last_speed > stall_speed_rad_s) & (
            along > stall_speed_rad_s
        )
        if np.any(driven):
            where = np.nonzero(driven)
            # (the driven wheels' alone: the regressors, speed before and PWM at the motor, and 1)
            before = (self.last_direction * self.last_speed)[where]
            x = np.stack([before, at_motor[where], np.ones_like(before)], -1)
            # (the speed's change per second: a step of its own length, as the ROS node's are)
            y = (along[where] - x[:, 0]) / dt_s
            values = np.concatenate(
                [(x[:, :, None] * x[:, None, :]).reshape(-1, 9), x * y[:, None], (y * y)[:, None]],
                axis=1,
            )
            bins = np.minimum((at_motor[where] / BIN_PWM).astype(np.int64), self.sums.shape[-2] - 1)
            self.sums[where + (bins,)] += values
            self.samples = self.samples + driven
            due = driven & (self.samples % SOLVE_STEPS == 0)
            if np.any(due):
                self._solve(due, np.broadcast_to(least_pwm, due.shape), dt_s)
        self.last_speed = np.asarray(measured_rad_s, dtype=float)
        self.last_direction = np.asarray(direction, dtype=float)

    def sent_pwm(self, pwm: FloatArray) -> None:
        """The PWM sent at this step (after ``observe``)."""
        self.sent[..., :-1] = self.sent[..., 1:]
        self.sent[..., -1] = pwm

    def _solve(self, due: BoolArray, least_pwm: FloatArray, dt_s: float) -> None:
        """The fit of the wheels ``due`` over their steps above the dead zone (found by the
        fit itself, from ``least_pwm`` up), and their kp's scale."""
        where = np.nonzero(due)
        # (the sums of every bin from each bin up)
        above = np.cumsum(self.sums[where][:, ::-1], axis=1)[:, ::-1]
        floor = np.asarray(least_pwm, dtype=float)[where]
        first = np.ceil(np.maximum(floor, 0.0) / BIN_PWM).astype(np.int64)
        first = np.minimum(first, above.shape[1] - 1)
        gate = first
        for _ in range(GATE_PASSES):
            fit = _fit(above[np.arange(len(gate)), gate])
            dead_zone = fit[3]
            found = np.ceil(np.where(np.isfinite(dead_zone), dead_zone, 0.0) / BIN_PWM)
            gate = np.clip(found.astype(np.int64), first, above.shape[1] - 1)
        slope, b, b_share, dead_zone, valid = _fit(above[np.arange(len(gate)), gate])
        # the profile's b, as the fit reads it: its step's mean slope (0.8 % below K / tau at a
        # 1.3 s lag and 50 Hz; against K / tau the fit's own motor got kp raised that much)
        mean_slope = self._gain * (1.0 - np.exp(-dt_s / self._lag)) / dt_s
        nominal = np.broadcast_to(mean_slope, due.shape)[where]
        b_safe = np.where(valid, b, nominal)
        valid &= _within(b_safe / nominal)
        # the scale toward 1 by SHRINK_SES standard errors (a fit not yet certain of a motor
        # far from the profile's raises kp only as far as it is sure), and never below 1
        scale = nominal / (b_safe * (1.0 + SHRINK_SES * b_share))
        scale = np.clip(scale, 1.0, MAX_SCALE)
        lag = -1.0 / np.where(valid, slope, -1.0)
        for array, value in (
            (self.kp_scale, scale),
            (self.lag_s, lag),
            (self.gain_rad_s_per_pwm, b_safe * lag),
            (self.dead_zone_pwm, dead_zone),
        ):
            array[where] = np.where(valid, value, array[where])


def _fit(
    sums: FloatArray,
) -> Tuple[FloatArray, FloatArray, FloatArray, FloatArray, BoolArray]:
    """Least squares from the sums (M, 13): a, b, b's standard error over b, the dead zone
    -c / b and whether the fit is one (MIN_SAMPLES steps, a < 0, b > 0). Solved about the
    steps' means (a motor driven near its dead zone has PWMs within a few per cent of each
    other: about 0 they would leave the equations ill-conditioned)."""
    matrix = sums[:, :9].reshape(-1, 3, 3)
    moments, squares = sums[:, 9:12], sums[:, 12]
    samples = matrix[:, 2, 2]
    ready = samples >= MIN_SAMPLES
    n = np.where(ready, samples, 1.0)
    mean = matrix[:, :2, 2] / n[:, None]  # of the speed before and of the PWM
    mean_y = moments[:, 2] / n
    spread = matrix[:, :2, :2] - n[:, None, None] * mean[:, :, None] * mean[:, None, :]
    cross = moments[:, :2] - n[:, None] * mean * mean_y[:, None]
    det = spread[:, 0, 0] * spread[:, 1, 1] - spread[:, 0, 1] * spread[:, 1, 0]
    # (a wheel driven at one steady PWM alone: no fit)
    ready &= det > 1e-9 * np.abs(spread[:, 0, 0] * spread[:, 1, 1])
    det = np.where(ready, det, 1.0)
    inverse = (
        np.stack(
            [
                np.stack([spread[:, 1, 1], -spread[:, 0, 1]], -1),
                np.stack([-spread[:, 1, 0], spread[:, 0, 0]], -1),
            ],
            -2,
        )
        / det[:, None, None]
    )
    slopes = np.einsum("...ij,...j->...i", inverse, cross)
    a, b = slopes[:, 0], slopes[:, 1]  # (the speed's and the PWM's)
    c = mean_y - a * mean[:, 0] - b * mean[:, 1]
    residual = squares - n * mean_y**2 - np.einsum("...i,...i->...", slopes, cross)
    variance = np.maximum(residual, 0.0) / np.maximum(n - 3, 1)
    valid = ready & (a < 0.0) & (b > 0.0)
    b_safe = np.where(valid, b, 1.0)
    share = np.sqrt(np.maximum(variance * inverse[:, 1, 1], 0.0)) / b_safe
    dead_zone = np.where(valid, -c / b_safe, np.nan)
    return a, b, share, dead_zone, valid


def _within(ratio: FloatArray) -> BoolArray:
    """Whether a ratio to the fit's value is within PLAUSIBLE either way."""
    result: BoolArray = (ratio > 1.0 / PLAUSIBLE) & (ratio < PLAUSIBLE)
    return result


def delay_steps(delay_s: float, dt_s: float) -> int:
    """The command delay in whole steps of ``dt_s``, as the robot's command path holds it."""
    return int(round(delay_s / dt_s)) if delay_s > 0 and math.isfinite(delay_s) else 0
