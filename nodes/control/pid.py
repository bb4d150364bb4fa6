"""Batched PID controller with the legacy (simple-pid 2.x) semantics.

Per step, for each robot: ``error = setpoint - measurement``; P on the error; the integral
``+= ki * error * dt`` is clamped to the output limits (anti-windup; or tighter, to
±``integral_limit``); the derivative is on the
measurement (``-kd * d(measurement) / dt``, zero on the first call after a reset); the sum is
clamped to the output limits. ``dt_s`` is explicit; nothing reads a clock. simple-pid times its
first step from its creation: ``first_dt_s`` > 0 is what the first step after ``arm`` (a
trial's start) integrates over instead of its ``dt_s`` (the legacy script's pause before its
first step; README "The simulator against real rides").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from nodes.common.config import check_fields, non_negative, require

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
ArrayLike = Union[float, FloatArray]


def one_step(dt_s: ArrayLike) -> float:
    """The step's length for a part that counts whole steps (a delay line, the estimator's
    measurement lag, the monitor's windows): those need every robot's step of one length,
    so steps of their own length, (N,) (SimConfig.loop_step_quantiles_s, which Engine runs
    only where no such part does), are refused."""
    if np.ndim(dt_s) != 0:
        raise ValueError("a part that counts whole steps got steps of their own length")
    return float(dt_s)


def per_robot(dt_s: ArrayLike) -> ArrayLike:
    """A step's length for arrays (N, K) of N robots: one for all as it is, or (N,) one per
    robot as a column (N, 1) (SimConfig.loop_step_quantiles_s)."""
    return dt_s if np.ndim(dt_s) == 0 else np.asarray(dt_s, dtype=float)[:, None]


def clamp(values: ArrayLike, low: ArrayLike, high: ArrayLike) -> FloatArray:
    """``values`` limited to [low, high], NaN kept: np.clip's result (for non-zero bounds, where
    no signed zero can differ) at a fraction of its call overhead on small arrays."""
    result: FloatArray = np.minimum(np.maximum(values, low), high)
    return result


@dataclass(frozen=True)
class PIDConfig:
    """Gains and output limits of one PID loop."""

    kp: float = 1.0
    ki: float = 0.0
    kd: float = 0.0
    output_min: float = -1.0
    output_max: float = 1.0
    first_dt_s: float = non_negative(0.0)
    # the integral's own bound, ±integral_limit within the output limits (0: the output
    # limits alone, as simple-pid): a loop that answers through a slow plant winds its
    # integral up over the plant's lag and then holds the output against its error while it
    # unwinds (README "Trim at rest": the alignment PID over the VC200 spread's slow draws)
    integral_limit: float = non_negative(0.0)

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.output_min < self.output_max, "output_min", "must be below output_max")


def per_loop(
    config: Any, single: type, n: int, *names: str
) -> Tuple[Tuple[int, ...], List[ArrayLike]]:
    """The state shape and the values of the fields ``names`` of a batch of loops: for one
    ``single`` configuration, (n,) and its plain numbers; for a sequence of K of them,
    (n, K) and one array (K,) per field, which broadcasts over the state's columns."""
    if isinstance(config, single):
        return (n,), [getattr(config, name) for name in names]
    configs = list(config)
    values: List[ArrayLike] = [
        np.array([getattr(c, name) for c in configs], dtype=np.float64) for name in names
    ]
    return (n, len(configs)), values


class PID:
    """N independent PID loops; with a sequence of K configurations, N x K loops (column j
    runs configuration j), state of shape (N, K): one numpy operation serves every column,
    which for small N costs a fraction of K separate loops."""

    def __init__(self, config: Union[PIDConfig, Sequence[PIDConfig]], n: int) -> None:
        names = ("kp", "ki", "kd", "output_min", "output_max", "first_dt_s", "integral_limit")
        shape, values = per_loop(config, PIDConfig, n, *names)
        self.kp, self.ki, self.kd, self.low, self.high, self.first_dt = values[:6]
        # the integral's bounds: the output limits, or within them ±integral_limit
        limit = np.asarray(values[6], dtype=float)
        self.integral_low, self.integral_high = self.low, self.high
        if np.any(limit > 0):
            self.integral_low = np.where(limit > 0, np.maximum(self.low, -limit), self.low)
            self.integral_high = np.where(limit > 0, np.minimum(self.high, limit), self.high)
        self.integral = np.zeros(shape)
        self.last_measurement = np.zeros(shape)
        self.has_last = np.zeros(shape, dtype=bool)
        self.timed_first = bool(np.any(np.asarray(self.first_dt) > 0))
        self.armed = np.ones(shape, dtype=bool)  # the next step is the first one (first_dt_s)

    def take(self, index: np.ndarray) -> None:
        """Keep only the robots at ``index`` (in that order)."""
        self.integral = self.integral[index]
        self.last_measurement = self.last_measurement[index]
        self.has_last = self.has_last[index]
        self.armed = self.armed[index]

    def reset(self, mask: Optional[BoolArray] = None) -> None:
        """Forget the integral and the last measurement (of the robots in ``mask``, (N,), or
        of single loops, a mask of the state's shape)."""
        where = np.ones_like(self.has_last) if mask is None else mask
        self.integral[where] = 0.0
        self.has_last[where] = False

    def arm(self, mask: BoolArray) -> None:
        """Reset the robots in ``mask`` (N,) and time their next step as a first one."""
        self.reset(mask)
        self.armed[mask] = True

    def __call__(
        self,
        setpoint: ArrayLike,
        measurement: FloatArray,
        dt_s: ArrayLike,
        active: Optional[BoolArray] = None,
        integrate: Optional[BoolArray] = None,
    ) -> FloatArray:
        """One step; robots outside ``active`` keep their state and output 0.

        Where ``integrate`` is false the integral is held (conditional integration); by
        default it always integrates, as simple-pid does.
        """
        if not np.all(np.asarray(dt_s) > 0):
            raise ValueError(f"dt_s must be positive, got {dt_s!r}")
        lo, hi = self.low, self.high
        error = setpoint - measurement
        d_meas = np.where(self.has_last, measurement - self.last_measurement, 0.0)
        if self.timed_first:
            step_dt: ArrayLike = np.where(self.armed & (self.first_dt > 0), self.first_dt, dt_s)
            self.armed = self.armed & ~(np.ones_like(self.armed) if active is None else active)
        else:
            step_dt = dt_s
        gained = self.ki * error * step_dt
        if integrate is not None:
            gained = np.where(integrate, gained, 0.0)
        integral = clamp(self.integral + gained, self.integral_low, self.integral_high)
        output = clamp(self.kp * error + integral - self.kd * d_meas / dt_s, lo, hi)
        if active is None:
            self.integral = integral
            self.last_measurement = np.array(measurement, dtype=float)
            self.has_last[:] = True
            return output
        self.integral = np.where(active, integral, self.integral)
        self.last_measurement = np.where(active, measurement, self.last_measurement)
        self.has_last |= active
        return np.where(active, output, 0.0)
