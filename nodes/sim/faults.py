"""Injected faults: sensors, encoders, wheel loops and motors that fail during a trial.

A fault is config (``sim.faults``: a list of ``FaultConfig``, any subset of ``FAULT_NAMES``;
``agv-sim run --fault NAME`` adds one with its defaults). Each trial draws each fault's onset
from its ``onset_s`` range with its own noise seed, so the same seed gives the same faulty
trial headless or over ROS. ``FaultState`` holds what the faults need to remember per robot
(a frozen value, a delay line) and is applied by both drivers at the same points of a step:
the range readings before they are published, the joint states, the PWM the wheel loop
publishes, and the PWM the motors get.

Range faults act on the sensor kind the controller uses (``agv-sim run --sensor``; pololu for
``fused``); the other kind, recorded in bags with ``--record-sensors``, stays healthy. The
laser's fault acts on the scans whoever reads them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Sequence, Tuple

import numpy as np

from nodes.common.config import check_fields, non_negative, positive, require, span
from nodes.common.topics import FORWARD_CHANNELS, SIDE_CHANNELS
from nodes.control.pid import BoolArray, FloatArray
from nodes.sim.noise import CounterNoise

# name -> what it does (the README's fault table lists the same)
FAULTS: Dict[str, str] = {
    "side-front-stuck": "the front side sensor keeps publishing its reading at the onset",
    "side-rear-stuck": "the rear side sensor keeps publishing its reading at the onset",
    "side-silent": "both side sensors stop publishing",
    "side-silent-short": "both side sensors stop publishing for silence_s, then resume",
    "side-nan": "both side sensors publish NaN (no valid reading)",
    "side-dropout-burst": "both side sensors read invalid in bursts (burst_s every burst_every_s)",
    "forward-stuck": "both forward sensors keep publishing their first in-range reading "
    "at or after the onset",
    "encoder-frozen": "the joint states keep the wheel speeds of the onset",
    "wheel-loop-dead": "the wheel loop keeps publishing its last PWM, which the motors apply "
    "(a hung wheel node that republishes)",
    "wheel-node-dead": "the wheel loop stops publishing PWM (the node died); the motor "
    "driver's command timeout stops the motors",
    "motor-dead-left": "the left motor ignores its PWM",
    "wheel-slip": "the left wheel's ground speed is slip_scale x its turning speed "
    "(the encoder still reads the turning)",
    "wheel-slip-burst": "the left wheel slips (ground speed slip_scale x its turning speed) "
    "for slip_s, then grips again",
    "loop-latency": "each PWM command reaches the motors latency_s +- jitter_s late",
    "laser-silent": "the laser scanner stops publishing (its cable, its driver)",
}
FAULT_NAMES: Tuple[str, ...] = tuple(FAULTS)
FAULT_STREAM = 50  # noise stream of the onsets (per fault index) and per-step jitter


@dataclass(frozen=True)
class FaultConfig:
    """One injected fault. ``onset_s``: the range its onset time (trial time) is drawn from,
    per trial; the other fields tune the faults that use them."""

    name: str
    onset_s: Tuple[float, float] = span((1.0, 10.0))
    slip_scale: float = positive(0.7)  # wheel-slip
    latency_s: float = non_negative(0.06)  # loop-latency
    jitter_s: float = non_negative(0.04)  # loop-latency
    burst_s: Tuple[float, float] = span((0.1, 0.6))  # side-dropout-burst: burst length
    burst_every_s: Tuple[float, float] = span((1.0, 3.0))  # side-dropout-burst: period
    silence_s: Tuple[float, float] = span((0.6, 1.5))  # side-silent-short: its length
    slip_s: Tuple[float, float] = span((0.5, 2.0))  # wheel-slip-burst: its length

    def __post_init__(self) -> None:
        require(
            self.name in FAULTS,
            "name",
            f"unknown fault {self.name!r} (known: {', '.join(FAULT_NAMES)})",
        )
        check_fields(self)
        require(self.onset_s[0] >= 0, "onset_s", f"must be >= 0, got {list(self.onset_s)}")
        require(self.burst_every_s[0] > 0, "burst_every_s", "must be > 0")


def check_faults(faults: Sequence[FaultConfig]) -> None:
    names = [f.name for f in faults]
    twice = sorted({n for n in names if names.count(n) > 1})
    require(not twice, "faults", f"each fault at most once, got {twice} twice")


def _within(bounds: Tuple[float, float], u: FloatArray) -> FloatArray:
    """Uniforms ``u`` in [0, 1) mapped onto [low, high)."""
    result: FloatArray = bounds[0] + (bounds[1] - bounds[0]) * u
    return result


class FaultState:
    """The faults of N robots: onsets drawn per trial, and what the faults remember."""

    def __init__(self, faults: Sequence[FaultConfig], noise: CounterNoise, dt_s: float) -> None:
        check_faults(faults)
        self.faults = {f.name: f for f in faults}
        self.order = [f.name for f in faults]
        self.dt_s = dt_s
        n = len(noise.seeds)
        self.onset_s = np.full((n, len(faults)), np.inf)
        # per trial: burst length, burst period, silence length, slip length
        self.params = np.zeros((n, 4))
        f = self.faults.get("loop-latency")
        delay = 0 if f is None else int(np.ceil((f.latency_s + f.jitter_s) / dt_s)) + 1
        self.line = np.zeros((n, delay + 1, 2))  # loop-latency: the last PWM commands
        self.frozen_ranges = np.full((n, 4), np.nan)
        self.frozen_encoders = np.full((n, 2), np.nan)
        self.frozen_pwm = np.full((n, 2), np.nan)
        self.last_pwm = np.zeros((n, 2))
        self.draw(np.ones(n, dtype=bool), noise)

    @property
    def any(self) -> bool:
        return bool(self.order)

    def draw(self, mask: BoolArray, noise: CounterNoise) -> None:
        """New trials in the slots of ``mask``: onsets from their seeds, memories cleared."""
        for i, name in enumerate(self.order):
            f = self.faults[name]
            u = noise.uniform(FAULT_STREAM + i, 0, 3)[mask]
            self.onset_s[mask, i] = _within(f.onset_s, u[:, 0])
            if name == "side-dropout-burst":
                self.params[mask, 0] = _within(f.burst_s, u[:, 1])
                self.params[mask, 1] = _within(f.burst_every_s, u[:, 2])
            if name == "side-silent-short":
                self.params[mask, 2] = _within(f.silence_s, u[:, 1])
            if name == "wheel-slip-burst":
                self.params[mask, 3] = _within(f.slip_s, u[:, 1])
        for name in ("frozen_ranges", "frozen_encoders", "frozen_pwm"):
            getattr(self, name)[mask] = np.nan
        self.last_pwm[mask] = 0.0
        self.line[mask] = 0.0

    def take(self, index: np.ndarray) -> None:
        for name in (
            "onset_s",
            "params",
            "line",
            "frozen_ranges",
            "frozen_encoders",
            "frozen_pwm",
            "last_pwm",
        ):
            setattr(self, name, getattr(self, name)[index])

    def first_onset_s(self) -> FloatArray:
        """Each robot's earliest onset (inf without faults)."""
        if not self.order:
            return np.full(len(self.onset_s), np.inf)
        result: FloatArray = self.onset_s.min(axis=1)
        return result

    def _on(self, name: str, t: FloatArray) -> BoolArray:
        """Robots whose fault ``name`` has begun at trial times ``t``."""
        result: BoolArray = t >= self.onset_s[:, self.order.index(name)]
        return result

    def ranges(
        self, readings: FloatArray, fresh: BoolArray, t: FloatArray, max_range_mm: float
    ) -> Tuple[FloatArray, BoolArray]:
        """Readings (N, 4) of a due sample as the faulty sensors publish them, and which
        channels publish at all (``fresh`` (N,) marks the robots whose sample is due)."""
        out = readings.copy()
        published = np.repeat(fresh[:, None], 4, axis=1)
        if not self.order:
            return out, published
        side = np.zeros(4, dtype=bool)
        side[SIDE_CHANNELS] = True
        for name, channels in (
            ("side-front-stuck", [SIDE_CHANNELS.start]),
            ("side-rear-stuck", [SIDE_CHANNELS.start + 1]),
        ):
            if name in self.faults:
                self._freeze(out, self._on(name, t) & fresh, channels)
        if "forward-stuck" in self.faults:
            forward = list(range(FORWARD_CHANNELS.start, FORWARD_CHANNELS.stop))
            ahead = out[:, forward]
            in_range = ((ahead < max_range_mm) & (ahead > 0)).all(axis=1)
            frozen = np.isfinite(self.frozen_ranges[:, forward]).all(axis=1)
            self._freeze(out, self._on("forward-stuck", t) & fresh & (in_range | frozen), forward)
        if "side-nan" in self.faults:
            out[self._on("side-nan", t)[:, None] & side] = np.nan
        if "side-dropout-burst" in self.faults:
            out[self._in_burst(t)[:, None] & side] = np.nan
        if "side-silent" in self.faults:
            published &= ~(self._on("side-silent", t)[:, None] & side)
        if "side-silent-short" in self.faults:
            published &= ~(self._for_a_while("side-silent-short", t, 2)[:, None] & side)
        return out, published

    def scans_published(self, t: FloatArray) -> BoolArray:
        """Which robots' laser scanners publish at trial times ``t``."""
        if "laser-silent" not in self.faults:
            return np.ones(len(self.onset_s), dtype=bool)
        result: BoolArray = ~self._on("laser-silent", t)
        return result

    def _for_a_while(self, name: str, t: FloatArray, length_column: int) -> BoolArray:
        """Robots within fault ``name``'s window: from its onset for the length drawn per
        trial into ``params[:, length_column]``."""
        since = t - self.onset_s[:, self.order.index(name)]
        result: BoolArray = (since >= 0) & (since < self.params[:, length_column])
        return result

    def _freeze(self, out: FloatArray, on: BoolArray, channels: Sequence[int]) -> None:
        for c in channels:
            first = on & np.isnan(self.frozen_ranges[:, c])
            self.frozen_ranges[first, c] = out[first, c]
            out[on, c] = self.frozen_ranges[on, c]

    def _in_burst(self, t: FloatArray) -> BoolArray:
        since = t - self.onset_s[:, self.order.index("side-dropout-burst")]
        length, period = self.params[:, 0], self.params[:, 1]
        result: BoolArray = (since >= 0) & (np.mod(np.maximum(since, 0.0), period) < length)
        return result

    def encoders(self, measured: FloatArray, t: FloatArray) -> FloatArray:
        """Joint state velocities (N, 2) as the faulty encoders publish them."""
        if "encoder-frozen" not in self.faults:
            return measured
        on = self._on("encoder-frozen", t)
        first = on & np.isnan(self.frozen_encoders[:, 0])
        self.frozen_encoders[first] = measured[first]
        result: FloatArray = np.where(on[:, None], self.frozen_encoders, measured)
        return result

    def published_pwm(self, pwm: FloatArray, t: FloatArray) -> Tuple[FloatArray, BoolArray]:
        """The PWM (N, 2) the wheel loop publishes this step, and whether it publishes."""
        published = np.ones(len(pwm), dtype=bool)
        if not self.order:
            return pwm, published
        out = pwm
        if "wheel-loop-dead" in self.faults:
            on = self._on("wheel-loop-dead", t)
            first = on & np.isnan(self.frozen_pwm[:, 0])
            self.frozen_pwm[first] = self.last_pwm[first]
            out = np.where(on[:, None], self.frozen_pwm, pwm)
        if "wheel-node-dead" in self.faults:
            published &= ~self._on("wheel-node-dead", t)
        self.last_pwm = np.where(published[:, None], out, self.last_pwm)
        return out, published

    def motor_pwm(
        self, pwm: FloatArray, t: FloatArray, step: np.ndarray, noise: CounterNoise
    ) -> FloatArray:
        """The PWM (N, 2) the motors run on: ``pwm`` (what the motor driver holds) delayed
        by loop-latency and cut by motor-dead-left."""
        out = pwm
        if "loop-latency" in self.faults:
            f = self.faults["loop-latency"]
            self.line = np.roll(self.line, 1, axis=1)
            self.line[:, 0] = pwm
            jitter = 2.0 * noise.uniform(FAULT_STREAM + 20, step, 1)[:, 0] - 1.0
            delay = np.rint((f.latency_s + f.jitter_s * jitter) / self.dt_s).astype(np.int64)
            delay = np.clip(delay, 0, self.line.shape[1] - 1)
            delayed = self.line[np.arange(len(pwm)), delay]
            out = np.where(self._on("loop-latency", t)[:, None], delayed, out)
        if "motor-dead-left" in self.faults:
            out = out.copy()
            out[self._on("motor-dead-left", t), 0] = 0.0
        return out

    def ground_scale(self, t: FloatArray) -> FloatArray:
        """Ground speed / turning speed of each wheel (N, 2): wheel-slip's left wheel."""
        scale = np.ones((len(t), 2))
        if "wheel-slip" in self.faults:
            on = self._on("wheel-slip", t)
            scale[on, 0] = self.faults["wheel-slip"].slip_scale
        if "wheel-slip-burst" in self.faults:
            on = self._for_a_while("wheel-slip-burst", t, 3)
            scale[on, 0] = self.faults["wheel-slip-burst"].slip_scale
        return scale
