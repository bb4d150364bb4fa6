"""Range sensors (ToF and single-beam lidar), the 360-beam laser scanner and wheel encoders.

Each model is a pure function of the true pose, the walls and counter-based noise, so a
reading depends only on (trial seed, sample index). Range readings are in mm, quantised to
the sensor's resolution; a dropout reads 0 or the maximum range, as real sensors do, and
anything outside (min_range, max_range) is "no valid reading" for the controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from nodes.common.config import (
    at_least_one,
    check_fields,
    linear_identity,
    non_negative,
    positive,
    probability,
    require,
    require_linear_errors,
)
from nodes.control.laser import LaserFitConfig
from nodes.control.pid import FloatArray
from nodes.sim.noise import CounterNoise
from nodes.sim.robot import to_world
from nodes.sim.world import raycast, raycast_fan

_FIT = LaserFitConfig()


@dataclass(frozen=True)
class RangeSensorConfig:
    """Noise model of one kind of range sensor (four of them, legacy layout)."""

    rate_hz: float = positive(15.0)
    # 3.6 mm raw leaves sigma 1.95 mm after the 5-sample median at 15 Hz (DESIGN: ~2 mm in
    # the legacy logs, >= 3 mm raw); measured by tests/test_sim.py.
    noise_sigma_mm: float = non_negative(3.6)
    resolution_mm: float = positive(1.0)
    min_range_mm: float = non_negative(10.0)
    max_range_mm: float = 2000.0
    dropout_probability: float = probability(0.01)
    spike_probability: float = probability(0.03)
    spike_min_mm: float = 5.0
    spike_max_mm: float = 10.0
    # each sensor's (legacy indices 0..3) linear error before the noise: it reads
    # gain x true + offset_mm (a real ToF's range scale and offset; identity: exact)
    gain: Tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    offset_mm: Tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.max_range_mm > self.min_range_mm, "max_range_mm", "must exceed min_range_mm")
        require_linear_errors(self.gain, self.offset_mm)

    @property
    def misreads(self) -> bool:
        """Whether any sensor's ``gain`` or ``offset_mm`` is not the identity."""
        return not linear_identity(self.gain, self.offset_mm)
        require(
            0 <= self.spike_min_mm <= self.spike_max_mm,
            "spike_min_mm",
            "must satisfy 0 <= spike_min_mm <= spike_max_mm",
        )


def _tfmini() -> RangeSensorConfig:
    return RangeSensorConfig(
        rate_hz=100.0,
        noise_sigma_mm=20.0,
        resolution_mm=10.0,
        min_range_mm=100.0,
        max_range_mm=12000.0,
        dropout_probability=0.005,
        spike_probability=0.0,
    )


TFMINI_DEFAULT = _tfmini()


@dataclass(frozen=True)
class LaserConfig:
    """The 2D laser scanner, as the legacy robot's rides_500_2 bags show it (measured by
    bench/bench_laser_rides.py on the 12 shared rides): 360 beams of 1 degree, 0.15-12 m,
    7.66 scans/s, beams scattered 1.68 mm RMS about a flat wall, in whole millimetres, 0.4 %
    of them invalid (they read inf), mounted where the rides put it (the fit's
    LaserFitConfig defaults)."""

    beams: int = at_least_one(360)
    rate_hz: float = positive(7.66)
    min_range_mm: float = 150.0
    max_range_mm: float = 12000.0
    noise_sigma_mm: float = non_negative(1.68)
    resolution_mm: float = non_negative(1.0)  # the real scans hold whole millimetres
    invalid_probability: float = probability(0.004)
    mount_x_mm: float = _FIT.mount_x_mm
    mount_y_mm: float = _FIT.mount_y_mm
    mount_yaw_rad: float = _FIT.mount_yaw_rad
    # the first beam's angle; the beams go round the full circle in 360° / beams steps
    # (legacy robot, rides_500_2 bags: -3.1241 rad = -180° + 1°, up to +180°)
    angle_min_rad: float = _FIT.angle_min_rad

    def __post_init__(self) -> None:
        check_fields(self)
        require(
            -2 * math.pi <= self.angle_min_rad <= 2 * math.pi,
            "angle_min_rad",
            f"must be in [-2 pi, 2 pi], got {self.angle_min_rad!r}",
        )
        require(self.max_range_mm > self.min_range_mm, "max_range_mm", "must exceed min_range_mm")

    def angles_rad(self) -> FloatArray:
        step = 2 * math.pi / self.beams
        result: FloatArray = self.angle_min_rad + step * np.arange(self.beams, dtype=np.float64)
        return result


@dataclass(frozen=True)
class EncoderConfig:
    """Wheel speed measurement as published in /joint_states."""

    noise_sigma_rad_s: float = non_negative(0.03)
    resolution_rad_s: float = non_negative(0.04)

    def __post_init__(self) -> None:
        check_fields(self)


def quantise(values: FloatArray, step: float) -> FloatArray:
    if step <= 0:
        return values
    result: FloatArray = np.round(values / step) * step
    return result


def cast_from_mounts(pose: FloatArray, mounts: FloatArray, segments: FloatArray) -> FloatArray:
    """True distances [mm] (N, K) along the beams of mounts (K, 3) [x, y, yaw]."""
    origins = to_world(pose, mounts[:, :2])
    yaw = pose[:, 2:3] + mounts[None, :, 2]
    directions = np.stack([np.cos(yaw), np.sin(yaw)], axis=-1)
    return raycast(origins, directions, segments)


def range_readings(
    true_mm: FloatArray,
    config: RangeSensorConfig,
    noise: CounterNoise,
    stream: int,
    sample: np.ndarray | int,
) -> FloatArray:
    """Noisy, quantised readings [mm] (N, K) of the true distances for one sample index
    (each sensor's ``gain`` and ``offset_mm`` first)."""
    k = true_mm.shape[1]
    if config.misreads:
        true_mm = np.asarray(config.gain[:k]) * true_mm + np.asarray(config.offset_mm[:k])
    reading: FloatArray = true_mm + config.noise_sigma_mm * noise.normal(stream, sample, k)
    u = noise.uniform(stream + 100, sample, 3 * k)
    spike = u[:, :k] < config.spike_probability
    size = config.spike_min_mm + (config.spike_max_mm - config.spike_min_mm) * u[:, k : 2 * k]
    sign = np.where(u[:, 2 * k :] < 0.5, -1.0, 1.0)
    reading = np.where(spike, reading + sign * size, reading)
    reading = quantise(reading, config.resolution_mm)
    out_of_range = ~np.isfinite(true_mm) | (reading >= config.max_range_mm)
    reading = np.where(out_of_range, config.max_range_mm, np.maximum(reading, 0.0))
    drop = noise.uniform(stream + 200, sample, k) < config.dropout_probability
    drop_to_max = u[:, 2 * k :] < 0.5
    result: FloatArray = np.where(drop, np.where(drop_to_max, config.max_range_mm, 0.0), reading)
    return result


def valid_or_nan(readings_mm: FloatArray, min_range_mm: float, max_range_mm: float) -> FloatArray:
    """Readings with everything outside (min_range, max_range) replaced by NaN."""
    ok = np.isfinite(readings_mm) & (readings_mm > min_range_mm) & (readings_mm < max_range_mm)
    result: FloatArray = np.where(ok, readings_mm, np.nan)
    return result


def laser_scan(
    pose: FloatArray,
    config: LaserConfig,
    segments: FloatArray,
    noise: CounterNoise,
    stream: int,
    sample: np.ndarray | int,
    beams: Optional[np.ndarray] = None,
) -> FloatArray:
    """One scan [mm] (N, beams); ``inf`` where no wall is within range and for an invalid
    beam. Each beam's scatter and loss come from one hash of (trial, scan, beam)
    (``CounterNoise.beam_draws``). With ``beams`` (indices) only those are cast, the others
    read NaN: a fit that uses a sector need not pay for the whole circle, and the beams it
    gets are exactly those of the whole scan."""
    index = np.arange(config.beams) if beams is None else np.asarray(beams)
    origin = to_world(pose, np.array([[config.mount_x_mm, config.mount_y_mm]]))[:, 0]
    beam_rad = config.angles_rad()[index] + config.mount_yaw_rad
    true_mm = raycast_fan(origin, pose[:, 2], beam_rad, segments)
    scatter, lost = noise.beam_draws(stream, sample, index)
    reading = quantise(true_mm + config.noise_sigma_mm * scatter, config.resolution_mm)
    ok = np.isfinite(true_mm) & (reading >= config.min_range_mm) & (reading <= config.max_range_mm)
    ok &= lost >= config.invalid_probability
    cast: FloatArray = np.where(ok, reading, np.inf)
    if beams is None:
        return cast
    result: FloatArray = np.full((len(pose), config.beams), np.nan)
    result[:, index] = cast
    return result


def encoder_readings(
    true_rad_s: FloatArray,
    config: EncoderConfig,
    noise: CounterNoise,
    stream: int,
    sample: np.ndarray | int,
) -> FloatArray:
    """Measured wheel speeds (N, 2) [left, right] rad/s."""
    noisy = true_rad_s + config.noise_sigma_rad_s * noise.normal(stream, sample, 2)
    return quantise(noisy, config.resolution_rad_s)
