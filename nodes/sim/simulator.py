"""The simulated world and robots for N trials of one wall type (no controller inside).

Drivers (the headless engine, the ROS ``sim_node``) call ``step`` with PWM commands and read
sensors by sample index, so that the same seed gives the same readings whichever drives it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np

from nodes.common.config import at_least_one, check_fields, non_negative, positive, require
from nodes.common.names import SENSOR_KINDS
from nodes.control.pid import ArrayLike, BoolArray, FloatArray, per_robot
from nodes.control.settings import CONTROL_RATE_HZ
from nodes.sim.faults import FaultConfig, FaultState, check_faults
from nodes.sim.noise import CounterNoise, LookaheadNoise
from nodes.sim.robot import Drive, MotorSpread, RobotConfig, to_world
from nodes.sim.sensors import (
    TFMINI_DEFAULT,
    EncoderConfig,
    LaserConfig,
    RangeSensorConfig,
    cast_from_mounts,
    encoder_readings,
    laser_scan,
    range_readings,
)
from nodes.sim.world import WorldConfig, build_segments, distance_to_segments, polygon_hits_walls

STREAMS = {
    "pololu": 10,
    "tfmini": 20,
    "laser": 30,
    "encoders": 40,
    "motors": 45,
    "speed_noise": 47,
    "loop_steps": 48,
}


def _tfmini() -> RangeSensorConfig:
    return TFMINI_DEFAULT


@dataclass(frozen=True)
class SimConfig:
    """Every number of the simulated robot, world and sensors, plus the step rates."""

    control_rate_hz: float = positive(CONTROL_RATE_HZ)
    physics_substeps: int = at_least_one(1)
    max_time_s: float = positive(90.0)
    # the longest a trial waits, after its docking ended, for the robot to come to rest (at
    # least as long as its slower motor takes to coast from top speed: Drive.coast_time_s)
    rest_time_s: float = positive(1.0)
    noise: bool = True
    # the motor driver stops the motors when no PWM command came for this long (0: never),
    # as the legacy robot's mega_driver would need to; see README "Faults"
    pwm_timeout_s: float = non_negative(0.2)
    faults: Tuple[FaultConfig, ...] = ()
    robot: RobotConfig = field(default_factory=RobotConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    pololu: RangeSensorConfig = field(default_factory=RangeSensorConfig)
    tfmini: RangeSensorConfig = field(default_factory=_tfmini)
    laser: LaserConfig = field(default_factory=LaserConfig)
    encoders: EncoderConfig = field(default_factory=EncoderConfig)
    # the control loop's step lengths [s] where it did not run at one rate (the legacy
    # script's loop: README "The simulator against real rides"): K >= 2 non-decreasing
    # quantiles at evenly spaced probabilities (the first the shortest step, the last the
    # longest); each control step of a trial draws its length from them (linear between
    # quantiles) from the trial's seed and its step count, and every part of the step (the
    # controller's PIDs and wheel loops, the motors, the sensors' sampling) takes that length.
    # Headless runs of a controller that takes each step's own length (the legacy preset
    # without its fault monitor: Engine refuses others), bags included; the ROS nodes step on
    # their own timers and ignore it. Off without noise. Empty (the default): every step is
    # 1 / control_rate_hz, which stays the nominal rate (the recorder's and the command
    # delay's step counts).
    loop_step_quantiles_s: Tuple[float, ...] = ()

    def __post_init__(self) -> None:
        check_fields(self)
        check_faults(self.faults)
        steps = self.loop_step_quantiles_s
        require(
            len(steps) != 1,
            "loop_step_quantiles_s",
            "needs at least 2 quantiles (the shortest and the longest step), or none",
        )
        require(
            all(step > 0 for step in steps),
            "loop_step_quantiles_s",
            f"must all be > 0 s, got {list(steps)}",
        )
        require(
            all(b >= a for a, b in zip(steps, steps[1:])),
            "loop_step_quantiles_s",
            f"must not decrease (quantiles in order), got {list(steps)}",
        )

    @property
    def dt_s(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def jittered(self) -> bool:
        """Whether each control step draws its own length (loop_step_quantiles_s)."""
        return bool(self.loop_step_quantiles_s)

    def sensor(self, kind: str) -> RangeSensorConfig:
        require(kind in SENSOR_KINDS, "sensor", f"must be one of {SENSOR_KINDS}, got {kind!r}")
        cfg: RangeSensorConfig = getattr(self, kind)
        return cfg

    def without_noise(self) -> SimConfig:
        """The same robot with every random error (noise, spikes, dropouts) switched off."""
        quiet: Dict[str, Any] = {
            "noise_sigma_mm": 0.0,
            "dropout_probability": 0.0,
            "spike_probability": 0.0,
        }
        return replace(
            self,
            noise=False,
            pololu=replace(self.pololu, **quiet),
            tfmini=replace(self.tfmini, **quiet),
            laser=replace(self.laser, noise_sigma_mm=0.0, invalid_probability=0.0),
            encoders=replace(self.encoders, noise_sigma_rad_s=0.0),
            robot=replace(self.robot, motor_spread=MotorSpread(), speed_noise_rad_s=0.0),
            loop_step_quantiles_s=(),
        )


def loop_steps_s(quantiles: Tuple[float, ...], noise: CounterNoise, step: np.ndarray) -> FloatArray:
    """Each trial's length [s] of its control step ``step`` (N,): the inverse of the
    distribution ``quantiles`` (SimConfig.loop_step_quantiles_s, linear between them) at a
    uniform drawn from the trial's seed and that step count (the same whatever its batch)."""
    q = np.asarray(quantiles, dtype=float)
    u = noise.uniform(STREAMS["loop_steps"], step, 1)[:, 0]
    x = u * (len(q) - 1)
    i = np.minimum(x.astype(np.int64), len(q) - 2)
    result: FloatArray = q[i] + (x - i) * (q[i + 1] - q[i])
    return result


def sample_index(time_s: float, rate_hz: float) -> int:
    """Index of the sensor sample current at ``time_s`` (samples at k / rate_hz)."""
    return int(math.floor(time_s * rate_hz + 1e-9))


def _draw_motors(drive: Drive, noise: CounterNoise, mask: BoolArray) -> None:
    """The robots of ``mask`` get their motors drawn from their seeds in ``noise``."""
    spread = drive.config.motor_spread
    if spread.any and mask.any():
        z = noise.normal(STREAMS["motors"], 0, 5)[mask]
        # (counter 1: a profile's modes leave the independent draws as they were)
        z_modes = noise.normal(STREAMS["motors"], 1, max(len(spread.modes), 1))[mask]
        drive.vary(mask, z, z_modes[:, : len(spread.modes)])


def rest_limit_s(config: SimConfig, drive: Drive) -> FloatArray:
    """How long each robot of ``drive`` may take, after its docking ended, to come to rest:
    ``rest_time_s``, or longer where its motors take longer to coast from top speed."""
    limit: FloatArray = np.maximum(config.rest_time_s, drive.coast_time_s())
    return limit


def trial_rest_limit_s(config: SimConfig, seed: int) -> float:
    """rest_limit_s of the one trial of noise seed ``seed`` (its drawn motors; the ROS trial
    runner's wait, which sees no Drive)."""
    config = config if config.noise else config.without_noise()
    drive = Drive(config.robot, np.zeros((1, 3)))
    _draw_motors(drive, CounterNoise(np.array([seed])), np.ones(1, dtype=bool))
    return float(rest_limit_s(config, drive)[0])


class MotorPath:
    """The PWM's way from the wheel loops to the motors of N robots: it arrives
    robot.actuation_delay_s late (in whole control steps of ``dt_s``; robots that just
    started get 0 until their first command arrives), then through the driver's ramp
    (``ramp_pwm``, robot.pwm_slew_per_s). With ``shortest_step_s`` (steps of their own
    length: SimConfig.loop_step_quantiles_s) the delay is in time instead: the command at
    the motors is the last one sent at least the delay before (``step``'s ``time_s``)."""

    def __init__(
        self, robot: RobotConfig, n: int, dt_s: float, shortest_step_s: Optional[float] = None
    ) -> None:
        self.rate = robot.pwm_slew_per_s
        self.delay_s = robot.actuation_delay_s
        self.timed = False
        if shortest_step_s is not None and self.delay_s > 0:
            self.timed = True
            # (enough of the last commands to reach one sent the delay ago at any step)
            slots = int(math.ceil(self.delay_s / shortest_step_s)) + 2
            self.sent_s = np.full((n, slots), -np.inf)  # when each was sent
        else:
            slots = int(round(robot.actuation_delay_s / dt_s))
            self.sent_s = np.zeros((n, 0))
        # the last steps' PWM on its way, and the PWM the ramp has reached
        self.in_transit = np.zeros((n, slots, 2))
        self.at_motors = np.zeros((n, 2))

    def reset(self, mask: BoolArray) -> None:
        self.in_transit[mask] = 0.0
        self.at_motors[mask] = 0.0
        self.sent_s[mask] = -np.inf

    def take(self, index: np.ndarray) -> None:
        self.in_transit, self.at_motors = self.in_transit[index], self.at_motors[index]
        self.sent_s = self.sent_s[index]

    def step(
        self,
        pwm: FloatArray,
        dt_s: Union[float, FloatArray],
        time_s: Optional[FloatArray] = None,
    ) -> FloatArray:
        """The PWM (N, 2) at the motors this step, given the one sent now (``dt_s``: the
        step's length, one for all or (N, 1) one per robot; ``time_s`` (N,): each robot's
        time now, for a delay in time)."""
        arriving = pwm
        if self.timed:
            arriving = self._arriving(pwm, np.asarray(time_s, dtype=float))
        elif self.in_transit.shape[1]:
            arriving = self.in_transit[:, 0].copy()
            self.in_transit[:, :-1] = self.in_transit[:, 1:]
            self.in_transit[:, -1] = pwm
        if self.rate <= 0:
            return arriving
        self.at_motors = ramp_pwm(arriving, self.at_motors, self.rate, dt_s)
        return self.at_motors

    def _arriving(self, pwm: FloatArray, time_s: FloatArray) -> FloatArray:
        """The last command sent at or before ``time_s`` less the delay, once ``pwm`` is
        sent now (0 where none was: a robot that just started)."""
        self.sent_s[:, :-1] = self.sent_s[:, 1:]
        self.sent_s[:, -1] = time_s
        self.in_transit[:, :-1] = self.in_transit[:, 1:]
        self.in_transit[:, -1] = pwm
        due = self.sent_s <= (time_s - self.delay_s + 1e-9)[:, None]
        last = due.shape[1] - 1 - np.argmax(due[:, ::-1], axis=1)
        result: FloatArray = self.in_transit[np.arange(len(pwm)), last]
        return result


def ou_step(value: FloatArray, keep: Any, z: FloatArray) -> FloatArray:
    """One step of a unit Ornstein-Uhlenbeck process: ``value`` decays by ``keep`` (exp(-dt /
    its correlation time); a number, or an array broadcast against ``value``) and the standard
    normals ``z`` make up the variance it lost, so it stays stationary at 1."""
    result: FloatArray = value * keep + np.sqrt(1.0 - keep**2) * z
    return result


class SpeedNoise:
    """Each wheel's speed disturbance of N robots (robot.speed_noise_rad_s; None while 0): an
    Ornstein-Uhlenbeck process per wheel, stationary from a trial's first step, its normals
    drawn from the trial's seed and its own step count, so that a trial's disturbance does
    not depend on its batch."""

    def __init__(self, robot: RobotConfig, n: int, dt_s: float) -> None:
        self.sigma = robot.speed_noise_rad_s
        self.time_s = robot.speed_noise_time_s
        self.keep = math.exp(-dt_s / self.time_s)
        self.value = np.zeros((n, 2))
        self.steps = np.zeros(n, dtype=np.int64)  # each trial's steps so far

    def reset(self, mask: BoolArray) -> None:
        self.value[mask] = 0.0
        self.steps[mask] = 0

    def take(self, index: np.ndarray) -> None:
        self.value, self.steps = self.value[index], self.steps[index]

    def step(
        self,
        noise: CounterNoise,
        step: Optional[np.ndarray] = None,
        dt_s: Optional[ArrayLike] = None,
    ) -> Optional[FloatArray]:
        """This step's disturbance (N, 2) [rad/s], or None without speed noise; ``step``:
        each trial's step count as its driver counts it (the one its sensors' samples and
        faults are timed by; default: the steps this process has taken since the trial's
        start); ``dt_s`` (N, 1): each robot's step length where they differ (one for all or
        None: the one the process was made for)."""
        if self.sigma <= 0:
            return None
        counter = self.steps if step is None else np.asarray(step, dtype=np.int64)
        z = noise.normal(STREAMS["speed_noise"], counter, 2)
        first = (self.steps == 0)[:, None]
        # (one step for all: the length the process was made for)
        each = dt_s is not None and np.ndim(dt_s) > 0
        keep = np.exp(-np.asarray(dt_s) / self.time_s) if each else self.keep
        self.value = np.where(first, z, ou_step(self.value, keep, z))
        self.steps = self.steps + 1
        result: FloatArray = self.sigma * self.value
        return result


class Simulator:
    """N robots in one world (straight wall or L corner)."""

    def __init__(
        self,
        config: SimConfig,
        wall: str,
        pose: FloatArray,
        seeds: np.ndarray,
        lookahead: int = 0,
    ) -> None:
        """``lookahead`` > 0 (one robot only): draw noise that many samples ahead at once
        (LookaheadNoise; the same values, less per-step overhead for the ROS simulator).
        A config with ``noise: false`` runs with every random error off."""
        config = config if config.noise else config.without_noise()
        self.config = config
        self.wall = wall
        self.segments = build_segments(config.world, wall)
        self.drive = Drive(config.robot, pose)
        self.noise = LookaheadNoise(seeds, lookahead) if lookahead else CounterNoise(seeds)
        self.mounts = config.robot.range_mounts()
        self._cast: Optional[Tuple[FloatArray, FloatArray]] = None
        self.footprint = config.robot.footprint()
        self.reach_mm = float(np.hypot(self.footprint[:, 0], self.footprint[:, 1]).max())
        robot = config.robot
        top_speed = max(robot.left_motor.max_speed_rad_s, robot.right_motor.max_speed_rad_s)
        self._step_travel_mm = top_speed * robot.wheel_radius_mm * config.dt_s
        self._steps_to_recheck = 0
        self._near = np.ones(len(pose), dtype=bool)
        self.collided = self.touching()
        self.faults = FaultState(config.faults, self.noise, config.dt_s)
        n = len(pose)
        self.command = np.zeros((n, 2))  # the PWM the motor driver holds
        self.command_age_s = np.zeros(n)  # since its last PWM command
        self.motor_stop = np.zeros(n, dtype=bool)  # the driver's stop input (docking faults)
        shortest = min(config.loop_step_quantiles_s) if config.jittered else None
        self.motor_path = MotorPath(config.robot, n, config.dt_s, shortest)
        self.speed_noise = SpeedNoise(config.robot, n, config.dt_s)
        self._vary_motors(np.ones(n, dtype=bool))

    def _vary_motors(self, mask: BoolArray) -> None:
        """Each new trial's motors, drawn from its seed (robot.motor_spread; none: nominal)."""
        _draw_motors(self.drive, self.noise, mask)

    def place(self, mask: BoolArray, pose: FloatArray, seeds: np.ndarray) -> None:
        """Start new trials in the slots of ``mask``: pose (k, 3) at rest, new noise seeds."""
        d = self.drive
        d.pose[mask] = pose
        d.wheel_rad_s[mask] = 0.0
        d.path_mm[mask] = 0.0
        self.noise.replace(mask, seeds)
        self._vary_motors(mask)
        self.faults.draw(mask, self.noise)
        self.command[mask] = 0.0
        self.command_age_s[mask] = 0.0
        self.motor_stop[mask] = False
        self.motor_path.reset(mask)
        self.speed_noise.reset(mask)
        self._steps_to_recheck = 0
        self.collided[mask] = self.touching()[mask]

    def take(self, index: np.ndarray) -> None:
        """Keep only the robots at ``index`` (in that order)."""
        self.drive.take(index)
        self.collided = self.collided[index]
        self._steps_to_recheck = 0
        self.noise.take(index)
        self.faults.take(index)
        self.command, self.command_age_s = self.command[index], self.command_age_s[index]
        self.motor_stop = self.motor_stop[index]
        self.motor_path.take(index)
        self.speed_noise.take(index)

    @property
    def n(self) -> int:
        return len(self.drive.pose)

    def touching(self) -> BoolArray:
        """Whether each robot's footprint touches a wall now.

        Only robots whose axle centre is within the footprint's reach of a wall get the exact
        polygon test; the others cannot touch one.
        """
        pose = self.drive.pose
        near = self._near_walls()
        hit = np.zeros(len(pose), dtype=bool)
        if near.any():
            corners = to_world(pose[near], self.footprint)
            hit[near] = polygon_hits_walls(corners, self.segments)
        return hit

    def _near_walls(self, every: int = 5) -> BoolArray:
        """Robots that could touch a wall within the next ``every`` steps (rechecked then)."""
        if self._steps_to_recheck <= 0 or len(self._near) != self.n:
            margin = self.reach_mm + every * self._step_travel_mm + 1.0
            self._near = distance_to_segments(self.drive.pose[:, :2], self.segments) <= margin
            self._steps_to_recheck = every
        self._steps_to_recheck -= 1
        return self._near

    def step(
        self,
        pwm: FloatArray,
        dt_s: Union[float, FloatArray],
        delivered: Optional[BoolArray] = None,
        time_s: Optional[FloatArray] = None,
        step: Optional[np.ndarray] = None,
    ) -> None:
        """Advance the physics by one control step of ``dt_s`` (one for all, or (N,) one per
        robot: SimConfig.loop_step_quantiles_s); robots that collided stay put.

        ``pwm`` (N, 2) is the command of the robots where ``delivered`` (default: all); the
        motor driver keeps the last one and stops the motors once none came for
        ``pwm_timeout_s``, or while ``motor_stop`` is set. ``time_s`` and ``step`` (each
        robot's trial time and step count) time the injected faults."""
        n = self.n
        each = per_robot(dt_s)
        got = np.ones(n, dtype=bool) if delivered is None else delivered
        self.command = np.where(got[:, None], pwm, self.command)
        self.command_age_s = np.where(got, 0.0, self.command_age_s + dt_s)
        timeout = self.config.pwm_timeout_s
        held = (self.command_age_s > timeout + 1e-9) if timeout > 0 else np.zeros(n, bool)
        sent = np.where((held | self.motor_stop)[:, None], 0.0, self.command)
        motors = self.motor_path.step(sent, each, time_s)
        scale = None
        if self.faults.any:
            t = np.zeros(n) if time_s is None else time_s
            k = np.zeros(n, dtype=np.int64) if step is None else step
            motors = self.faults.motor_pwm(motors, t, k, self.noise)
            scale = self.faults.ground_scale(t)
        disturbance = self.speed_noise.step(self.noise, step, each)
        sub = dt_s / self.config.physics_substeps
        frozen = self.collided.copy()
        before = self.drive.pose.copy()
        for _ in range(self.config.physics_substeps):
            self.drive.step(motors, sub, scale, disturbance)
        self.drive.pose[frozen] = before[frozen]
        self.drive.wheel_rad_s[frozen] = 0.0
        self.collided |= self.touching()

    @property
    def _at_motors(self) -> FloatArray:
        """The PWM the driver's ramp has reached (``motor_path``)."""
        return self.motor_path.at_motors

    def ranges(self, kind: str, sample: int | np.ndarray) -> FloatArray:
        """Readings [mm] (N, 4) of range sensors 0..3 of ``kind`` for sample index ``sample``."""
        cfg = self.config.sensor(kind)
        return range_readings(self._true_ranges(), cfg, self.noise, STREAMS[kind], sample)

    def _true_ranges(self) -> FloatArray:
        """True distances [mm] (N, 4) along the range sensors' beams from the current poses.
        Both sensor kinds share the mounts, so a second kind read at the same poses reuses
        the first one's raycast (kept with a copy of the poses it was cast from)."""
        pose = self.drive.pose
        cached = self._cast
        if cached is None or cached[0].shape != pose.shape or not np.array_equal(cached[0], pose):
            cached = self._cast = (pose.copy(), cast_from_mounts(pose, self.mounts, self.segments))
        return cached[1]

    def scan(
        self,
        sample: int | np.ndarray,
        beams: Optional[np.ndarray] = None,
        rows: Optional[np.ndarray] = None,
    ) -> FloatArray:
        """One laser scan [mm] (N, beams) per robot, or of the robots ``rows`` (k, beams);
        with ``beams`` only those are cast (the others NaN; ``laser_scan``)."""
        if rows is None:
            return laser_scan(
                self.drive.pose,
                self.config.laser,
                self.segments,
                self.noise,
                STREAMS["laser"],
                sample,
                beams,
            )
        index = np.asarray(sample)[rows] if np.ndim(sample) else sample
        noise = self.noise.subset(rows)
        pose = self.drive.pose[rows]
        return laser_scan(
            pose, self.config.laser, self.segments, noise, STREAMS["laser"], index, beams
        )

    def encoders(self, sample: int | np.ndarray) -> FloatArray:
        """Measured wheel speeds (N, 2) [left, right] rad/s."""
        return encoder_readings(
            self.drive.wheel_rad_s, self.config.encoders, self.noise, STREAMS["encoders"], sample
        )

    def true_distance_mm(self) -> FloatArray:
        return true_distance_mm(self.drive.pose)

    def true_front_mm(self) -> FloatArray:
        return true_front_mm(self.drive.pose, self.config)


def true_distance_mm(pose: FloatArray) -> FloatArray:
    """Axle-centre distance from the side wall for poses (N, 3)."""
    result: FloatArray = -pose[:, 1]
    return result


def true_front_mm(pose: FloatArray, config: SimConfig) -> FloatArray:
    """Distance from the forward sensors' baseline to the end wall (L), along ``x`` (at the
    baseline's height, where a corner is not square)."""
    x, y, yaw = pose[:, 0], pose[:, 1], pose[:, 2]
    fx = config.robot.forward_sensor_x_mm
    bx, by = x + fx * np.cos(yaw), y + fx * np.sin(yaw)
    result: FloatArray = config.world.end_wall_x_at(by) - bx
    return result


def ramp_pwm(
    pwm: FloatArray,
    at_motors: FloatArray,
    rate: Union[float, FloatArray],
    dt_s: Union[float, FloatArray],
) -> FloatArray:
    """The PWM at the motors after the driver's ramp (robot.pwm_slew_per_s, ``rate``: one for
    all, or (N, 1) per robot; 0: none) over ``dt_s`` (one for all, or (N, 1) per robot), from
    ``at_motors``: its magnitude grows by at most the rate times ``dt_s`` in the direction it
    had; a fall or a stop passes at once, a reversal drops to 0 and grows from there."""
    per_robot = np.ndim(rate) > 0
    if not per_robot and rate <= 0:
        return pwm
    direction = np.sign(pwm)
    had = np.where(direction * np.sign(at_motors) > 0, np.abs(at_motors), 0.0)
    result: FloatArray = direction * np.minimum(np.abs(pwm), had + rate * dt_s)
    if per_robot:
        result = np.where(np.asarray(rate) > 0, result, pwm)
    return result
