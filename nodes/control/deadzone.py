"""Finding each motor's dead zone while it starts: the wheel loops' ``dead_zone_search``.

A motor whose gain above its dead zone is high (a VC200 fit: ~1 rad/s per PWM, 2 rad/s at +1
sd) runs its whole docking within a few PWM of that dead zone, which a calibrated profile knows
only to tens of PWM. The wheel loop's offset sits below it and a stall ramp lifts a standing
wheel's integral until it turns (``WheelConfig.stall_ramp_pwm_s``); by the time the encoders
see it turn, the ramp has climbed on through the motor's delay and lag, and such a motor starts
at several times its setpoint (a runaway for the monitor). The search brackets the dead zone
instead:

- the step that first sees a stalled wheel no longer stalled (at least its stall speed and
  ``stall_fraction`` of its setpoint: a start, or a recovery of a wheel that slowed toward a
  stop), or a wheel told to move again that still turns (a resume after a hold: its held
  integral, which the past steps all hold, becomes its floor; with it 96.4 / 96.5 % of the
  VC200 profile's drawn motors dock, straight / L, 1000 trials each, without it 95.5 / 95.7 %,
  and counting any wheel that passes its stall speed instead 94.8 / 94.8 %) knows the PWM
  commanded ``1 + max(1, ceil(search_delay_s /
  dt))`` steps before did not turn it yet and the next one did (a measurement shows the PWM
  of the step before, after the motor's command delay; looking one step further back docks
  58 %): the integral goes back to halfway between those two PWMs' (where that is less), so
  the start overshoots by about half a ramp step;
- the lower PWM becomes the wheel's floor: its integral stays at least there while it moves (a
  PWM below the dead zone only brakes, as the dead zone itself does, and delays the next
  start), until the next trial. A start the encoders saw late (a PWM just above the dead zone
  turns the wheel slowly) leaves a floor above it: a wheel at its floor and faster than asked
  lowers the floor by a ramp step each step;
- the ramp halves at each start (down to 1/4), so a wheel that stops again, just below its
  dead zone, crosses it in finer steps: each start overshoots half as much as the one before,
  while a wheel that stalls mid-docking still climbs back within its tracking time (down to
  1/16, 1 PWM per step on the VC200 profile, such a stall outlasted the monitor; the
  profile's spread, seeds 0 and 1 of each wall, 4000 trials, not docked: 17 at 1/16, 7 at
  1/8, 5 at 1/4, 11 at 1/2, 20 without halving, timeouts and unaligned L's among them).

A new trial (``arm``: the engine's at each trial, the ROS wheel node's at each simulator
reset, ``/sim/reset_done``) forgets floor and ramp: the next trial may draw other motors.
"""

from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from nodes.control.pid import ArrayLike, BoolArray, FloatArray

SMALLEST_RAMP = 1.0 / 4.0  # of stall_ramp_pwm_s, after two starts


class DeadZoneSearch:
    """The search's state for wheels of ``shape`` (``enabled`` per wheel, broadcastable)."""

    def __init__(self, enabled: ArrayLike, delay_s: ArrayLike, shape: Tuple[int, ...]) -> None:
        self.enabled = np.asarray(enabled, dtype=bool)
        self._delay_s = np.asarray(delay_s, dtype=float)
        self.any = bool(self.enabled.any())
        self.stalled = np.zeros(shape, dtype=bool)  # stalled at the last step
        self.told_to_stand = np.zeros(shape, dtype=bool)  # at the last step
        self.least_pwm = np.zeros(shape)  # the PWM each wheel's start showed it needs at least
        self.ramp_scale = np.ones(shape)  # of the stall ramp
        # the integral after each of the last steps (a ring, made on the first step, when the
        # step length is known); history[head] is the last step's
        self._history: Optional[FloatArray] = None
        self._head = 0

    def reset(self, mask: np.ndarray) -> None:
        """A wheel reset (standing, or a new trial): no stall, no past climb."""
        self.stalled[mask] = False
        self.told_to_stand[mask] = False
        if self._history is not None:
            self._history[:, mask] = 0.0

    def arm(self, mask: np.ndarray) -> None:
        """A new trial: what the last one learned about its motors is forgotten."""
        self.reset(mask)
        self.least_pwm[mask] = 0.0
        self.ramp_scale[mask] = 1.0

    def take(self, index: np.ndarray) -> None:
        self.stalled = self.stalled[index]
        self.told_to_stand = self.told_to_stand[index]
        self.least_pwm = self.least_pwm[index]
        self.ramp_scale = self.ramp_scale[index]
        if self._history is not None:
            self._history = self._history[:, index]

    def _back_steps(self, dt_s: float, shape: Tuple[int, ...]) -> np.ndarray:
        """How many steps before this one the last PWM that did not turn the wheel was
        commanded: 1 + max(1, ceil(search_delay_s / dt))."""
        late = np.ceil(self._delay_s / dt_s - 1e-9).astype(int)
        return np.broadcast_to(1 + np.maximum(late, 1), shape)

    def relax(self, mask: BoolArray, step_pwm: ArrayLike) -> None:
        """The wheels in ``mask`` ran faster than asked with their integral at the floor: the
        floor was above their dead zone (a start that crept before the encoders saw it); it
        comes down by ``step_pwm``."""
        lowered = np.maximum(self.least_pwm - np.asarray(step_pwm), 0.0)
        self.least_pwm = np.where(mask & self.enabled, lowered, self.least_pwm)

    def _past(self, steps: np.ndarray, shape: Tuple[int, ...]) -> FloatArray:
        """Each wheel's integral after the step ``steps`` before this one."""
        assert self._history is not None
        index = (self._head - (steps - 1)) % self._history.shape[0]
        past = np.take_along_axis(self._history, np.broadcast_to(index, shape)[None], 0)
        result: FloatArray = past[0]
        return result

    def step(
        self,
        integral: FloatArray,
        stalled: BoolArray,
        direction: FloatArray,
        offset_pwm: ArrayLike,
        dt_s: float,
        standing: BoolArray,
    ) -> FloatArray:
        """The integral after this step's search (module docstring), given the one the loop
        made (ramp, bounds and hold applied), which wheels are ``stalled`` now (told to move,
        measured below their stall speed or fraction) and which ``standing`` (told to move,
        below the stall speed); ``direction`` is 0 for a wheel told to stand."""
        back = self._back_steps(dt_s, integral.shape)
        size = int(back.max()) + 2
        if self._history is None or self._history.shape[0] < size:
            # (before the first step: every integral was 0, as after ``arm``)
            self._history = np.zeros((size,) + integral.shape)
            self._head = 0
        history = self._history
        size = history.shape[0]
        # (a wheel no longer stalled; or told to move again, and turning)
        started = (self.told_to_stand & ~standing) | (self.stalled & ~stalled)
        started = self.enabled & started & (direction != 0)
        if started.any():
            # the PWM commanded k steps before came from the integral after the step k + 1
            # before (plus that step's gain); the dead zone lies between the last PWM that did
            # not turn the wheel and the next
            lower = self._past(back + 1, integral.shape)
            upper = self._past(back, integral.shape)
            middle = 0.5 * (lower + upper)
            back_to = started & (direction * middle < direction * integral)
            integral = np.where(back_to, middle, integral)
            at = direction * np.where(back_to, lower, integral) + np.asarray(offset_pwm)
            self.least_pwm = np.where(started, np.maximum(self.least_pwm, at), self.least_pwm)
            halved = np.maximum(self.ramp_scale * 0.5, SMALLEST_RAMP)
            self.ramp_scale = np.where(started, halved, self.ramp_scale)
        self._head = (self._head + 1) % size
        history[self._head] = integral
        told_to_stand = direction == 0
        if told_to_stand.any():
            history[:, told_to_stand] = integral[told_to_stand]
        self.stalled, self.told_to_stand = stalled, told_to_stand
        return np.asarray(integral, dtype=float)
