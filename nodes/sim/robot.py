"""The robot body: geometry, sensor mounts, motors and exact differential-drive kinematics.

Robot frame [mm]: origin at the axle centre, ``x`` forward, ``y`` to the left (the wall side).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Tuple, Union

import numpy as np

from nodes.common.config import check_fields, non_negative, positive, require
from nodes.control.geometry import SideSensorLayout
from nodes.control.kinematics import REST_SPEED_RAD_S, body_twist
from nodes.control.pid import BoolArray, FloatArray, per_robot


@dataclass(frozen=True)
class MotorConfig:
    """PWM -> wheel speed: no motion inside the dead zone, linear above it, first-order lag.

    Steady speed = ``gain * (|pwm| - dead_zone)`` in the direction of the PWM sign. The wheel
    follows it with ``time_constant_s`` while the motor is driven (|pwm| above the dead zone)
    and with ``coast_time_constant_s`` while it is not (a PWM cut to 0 or inside the dead
    zone: the wheel coasts down, carried by the robot's own inertia; 0: the same lag both
    ways, the built-in robot).
    """

    dead_zone_pwm: float = non_negative(450.0)
    gain_rad_s_per_pwm: float = positive(0.5)
    time_constant_s: float = positive(0.08)
    max_speed_rad_s: float = positive(20.0)
    coast_time_constant_s: float = non_negative(0.0)

    @property
    def coast_lag_s(self) -> float:
        """The lag of an undriven wheel [s]."""
        return self.coast_time_constant_s or self.time_constant_s

    def __post_init__(self) -> None:
        check_fields(self)


# A MotorSpread mode: how one direction of the motors' uncertainty moves [left log gain, right
# log gain, left dead zone PWM, right dead zone PWM, log time constant] (both lags together).
MODE_FIELDS: Tuple[str, ...] = ("left_log_gain", "right_log_gain", "left_dead_zone_pwm")
MODE_FIELDS += ("right_dead_zone_pwm", "log_time_constant")
Mode = Tuple[float, float, float, float, float]


@dataclass(frozen=True)
class MotorSpread:
    """How much the motors vary from trial to trial around their MotorConfig (a robot profile
    fitted on real rides: its battery, floor and the fit's own uncertainty). Each trial draws,
    from its noise seed, standard normals z:

    - ``modes`` (what ``agv-sim calibrate`` writes): the motors move by the sum over modes of
      z_j * mode_j (MODE_FIELDS: log gains, dead zones, log lag), so that values that the
      fits trade against each other (a higher gain with a higher dead zone) move together,
      as a multivariate normal whose covariance is the sum of the modes' outer products;
    - the independent sigmas: each motor's gain times exp(gain_sigma * z), its dead zone plus
      dead_zone_sigma_pwm * z, both time constants times exp(time_constant_sigma * z).

    Dead zones stay at least 0. All 0 and no modes (the default): every trial has the nominal
    motors. Off without noise."""

    gain_sigma: float = non_negative(0.0)
    dead_zone_sigma_pwm: float = non_negative(0.0)
    time_constant_sigma: float = non_negative(0.0)
    modes: Tuple[Mode, ...] = ()

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def any(self) -> bool:
        sigmas = (self.gain_sigma, self.dead_zone_sigma_pwm, self.time_constant_sigma)
        return any(s > 0 for s in sigmas) or any(any(m) for m in self.modes)

    def dead_zone_sds(self) -> Tuple[float, float]:
        """The (left, right) dead zones' standard deviation [PWM] that the draws have."""
        return self._sds(self.dead_zone_sigma_pwm, slice(2, 4))

    def gain_sds(self) -> Tuple[float, float]:
        """The (left, right) log gains' standard deviation that the draws have."""
        return self._sds(self.gain_sigma, slice(0, 2))

    def lag_sd(self) -> float:
        """The log lag's standard deviation that the draws have (both motors move alike)."""
        return self._sds(self.time_constant_sigma, slice(4, 5))[0]

    def _sds(self, sigma: float, fields: slice) -> Tuple[float, float]:
        """The standard deviation of the two MODE_FIELDS at ``fields``: the independent
        ``sigma`` and the modes' together."""
        sd = np.full(2, sigma)
        if self.modes:
            modes = np.asarray(self.modes, dtype=float)[:, fields]
            sd = np.sqrt(sd**2 + (modes**2).sum(axis=0))
        return float(sd[0]), float(sd[1])

    def deviations(self, z: FloatArray, z_modes: FloatArray) -> FloatArray:
        """(k, 5) deviations in MODE_FIELDS' order for the normals ``z`` (k, 5: left, right
        gain; left, right dead zone; lag) and ``z_modes`` (k, len(modes))."""
        out = np.zeros((len(z), len(MODE_FIELDS)))
        out[:, 0:2] = self.gain_sigma * z[:, 0:2]
        out[:, 2:4] = self.dead_zone_sigma_pwm * z[:, 2:4]
        out[:, 4] = self.time_constant_sigma * z[:, 4]
        if self.modes:
            out += z_modes @ np.asarray(self.modes, dtype=float)
        return out


def _left_motor() -> MotorConfig:
    return MotorConfig(dead_zone_pwm=480.0)


@dataclass(frozen=True)
class RobotConfig:
    """Every number of the robot body (legacy robot where known; see the README)."""

    wheel_radius_mm: float = positive(47.3)
    track_width_mm: float = positive(300.0)
    footprint_front_mm: float = positive(120.0)
    footprint_rear_mm: float = positive(300.0)
    footprint_half_width_mm: float = positive(150.0)
    side_sensors: SideSensorLayout = field(default_factory=SideSensorLayout)
    forward_sensor_x_mm: float = 120.0
    forward_sensor_y_mm: float = positive(100.0)
    left_motor: MotorConfig = field(default_factory=_left_motor)
    right_motor: MotorConfig = field(default_factory=MotorConfig)
    motor_spread: MotorSpread = field(default_factory=MotorSpread)
    # the PWM reaches the motors this much later than the motor driver holds it (the robot's
    # command path: serial link, motor controller; a robot profile fits it, README
    # "Calibration"), rounded to whole control steps; 0: at once (the built-in robot)
    actuation_delay_s: float = non_negative(0.0)
    # the motor driver's ramp: the PWM at the motors grows towards the command by at most this
    # much per second (a driver's acceleration limit; a robot profile fits it); a fall or a
    # stop passes at once, a reversal drops to 0 and grows again from there; 0: no ramp (the
    # built-in robot)
    pwm_slew_per_s: float = non_negative(0.0)
    # each driven wheel's speed wanders about what its PWM drives it at (the floor, the
    # casters, the motor's own roughness: what real wheels scatter beyond their commands): its
    # steady speed is disturbed by a random process (Ornstein-Uhlenbeck, one per wheel, drawn
    # from the trial's seed) of this standard deviation [rad/s] and correlation time, by at
    # most that steady speed either way (zero mean: a wheel barely above its dead zone is not
    # pushed on); an undriven wheel coasts undisturbed; 0: none (the built-in robot; a robot
    # profile fits it, README "Calibration")
    speed_noise_rad_s: float = non_negative(0.0)
    speed_noise_time_s: float = positive(0.2)

    def __post_init__(self) -> None:
        check_fields(self)
        rear_sensor = self.side_sensors.behind_mm + self.side_sensors.spacing_mm
        require(
            self.footprint_rear_mm >= rear_sensor,
            "footprint_rear_mm",
            f"must reach the rear side sensor ({rear_sensor} mm behind the axle)",
        )
        require(
            self.forward_sensor_x_mm <= self.footprint_front_mm,
            "forward_sensor_x_mm",
            "must lie on or inside the footprint",
        )

    def range_mounts(self) -> FloatArray:
        """(4, 3) mounts [x_mm, y_mm, yaw_rad] of range sensors 0..3 (legacy indices):
        0 left front and 1 right front look forward, 2 front side and 3 rear side look left."""
        s = self.side_sensors
        fx, fy = self.forward_sensor_x_mm, self.forward_sensor_y_mm
        half_pi = math.pi / 2
        return np.array(
            [
                [fx, fy, 0.0],
                [fx, -fy, 0.0],
                [-s.behind_mm, s.lateral_mm, half_pi],
                [-s.behind_mm - s.spacing_mm, s.lateral_mm, half_pi],
            ]
        )

    def footprint(self) -> FloatArray:
        """(4, 2) footprint corners in the robot frame, counter-clockwise."""
        f, r, w = self.footprint_front_mm, self.footprint_rear_mm, self.footprint_half_width_mm
        return np.array([[f, -w], [f, w], [-r, w], [-r, -w]])


def to_world(pose: FloatArray, points: FloatArray) -> FloatArray:
    """Robot-frame points (K, 2) -> world (N, K, 2) for poses (N, 3) [x_mm, y_mm, yaw_rad]."""
    c = np.cos(pose[:, 2])[:, None]
    s = np.sin(pose[:, 2])[:, None]
    out = np.empty((len(pose), len(points), 2))
    out[..., 0] = pose[:, 0:1] + c * points[None, :, 0] - s * points[None, :, 1]
    out[..., 1] = pose[:, 1:2] + s * points[None, :, 0] + c * points[None, :, 1]
    return out


def motor_steady_speed(pwm: FloatArray, config: MotorConfig) -> FloatArray:
    """Steady-state wheel speed [rad/s] for a PWM command."""
    above = np.maximum(np.abs(pwm) - config.dead_zone_pwm, 0.0)
    speed = np.minimum(config.gain_rad_s_per_pwm * above, config.max_speed_rad_s)
    result: FloatArray = np.sign(pwm) * speed
    return result


def arc_step(
    pose: FloatArray, v_mm_s: FloatArray, w_rad_s: FloatArray, dt_s: Union[float, FloatArray]
) -> FloatArray:
    """Exact pose after ``dt_s`` (one for all, or (N,)) at constant forward speed and yaw
    rate (N, 3).

    The axle centre moves along the chord of its arc: length ``v dt sinc(dth / 2)`` in the
    direction of the mean heading ``th + dth / 2`` (a straight line when ``dth = 0``).
    """
    th = pose[:, 2]
    dth = w_rad_s * dt_s
    mid = th + 0.5 * dth
    chord = v_mm_s * dt_s * _sinc(dth / (2 * np.pi))
    out = np.empty((len(pose), 3))
    out[:, 0] = pose[:, 0] + chord * np.cos(mid)
    out[:, 1] = pose[:, 1] + chord * np.sin(mid)
    out[:, 2] = th + dth
    return out


def _sinc(x: FloatArray) -> FloatArray:
    """sin(pi x) / (pi x), 1 at 0: np.sinc's operations without its argument handling (a
    third of its cost on a few robots)."""
    y = np.pi * x
    y = np.where(y != 0.0, y, _EPS)
    result: FloatArray = np.sin(y) / y
    return result


_EPS = float(np.finfo(np.float64).eps)


def motor_table(config: RobotConfig) -> FloatArray:
    """The robot's motors as Drive holds them (4, 2): dead zone, gain, driven and coasting
    lag of [left, right]."""
    motors = (config.left_motor, config.right_motor)
    fields = ("dead_zone_pwm", "gain_rad_s_per_pwm", "time_constant_s", "coast_lag_s")
    return np.array([[getattr(m, f) for m in motors] for f in fields], dtype=float)


class Drive:
    """Motors and kinematics of N robots: pose, true wheel speeds and path length."""

    def __init__(self, config: RobotConfig, pose: FloatArray) -> None:
        self.config = config
        self.pose = np.array(pose, dtype=float)
        n = len(self.pose)
        self.wheel_rad_s = np.zeros((n, 2))  # true [left, right]
        self.path_mm = np.zeros(n)
        motors = (config.left_motor, config.right_motor)
        self._nominal = motor_table(config)
        self._coasts = any(m.coast_lag_s != m.time_constant_s for m in motors)
        self._motors = np.repeat(self._nominal[None], n, axis=0)  # (N, 4, 2) each robot's
        self._max_speed = np.array([m.max_speed_rad_s for m in motors])

    def set_motors(self, motors: FloatArray) -> None:
        """Give each robot its own motors: (N, 4, 2), each a ``motor_table`` (the other
        robot fields, delay, ramp and top speed, stay the config's)."""
        self._motors = np.array(motors, dtype=float)
        self._coasts = self._coasts or bool(np.any(self._motors[:, 3] != self._motors[:, 2]))

    def vary(self, mask: BoolArray, z: FloatArray, z_modes: FloatArray) -> None:
        """The robots of ``mask`` get motors drawn around the nominal ones (MotorSpread) with
        the standard normal draws ``z`` (k, 5) and ``z_modes`` (k, modes)."""
        step = self.config.motor_spread.deviations(z, z_modes)
        motors = np.repeat(self._nominal[None], len(z), axis=0)
        motors[:, 0] = np.maximum(motors[:, 0] + step[:, 2:4], 0.0)
        motors[:, 1] *= np.exp(step[:, 0:2])
        motors[:, 2:4] *= np.exp(step[:, 4:5, None])
        self._motors[mask] = motors

    def coast_time_s(self) -> FloatArray:
        """Per robot: how long its wheels take, once the PWM is 0, to coast from top speed to
        rest (below REST_SPEED_RAD_S): the actuation delay, then ln(top / rest speed) of its
        slower motor's coasting lag."""
        lags = np.log(np.maximum(self._max_speed, REST_SPEED_RAD_S) / REST_SPEED_RAD_S)
        result: FloatArray = self.config.actuation_delay_s + (self._motors[:, 3] * lags).max(axis=1)
        return result

    def take(self, index: np.ndarray) -> None:
        """Keep only the robots at ``index`` (in that order)."""
        self.pose, self.wheel_rad_s = self.pose[index], self.wheel_rad_s[index]
        self.path_mm, self._motors = self.path_mm[index], self._motors[index]

    def step(
        self,
        pwm: FloatArray,
        dt_s: Union[float, FloatArray],
        ground_scale: Optional[FloatArray] = None,
        disturbance: Optional[FloatArray] = None,
    ) -> None:
        """Advance ``dt_s`` (one for all, or (N,) one per robot) with the PWM commands (N, 2)
        [left, right] held constant;
        ``ground_scale`` (N, 2): ground speed / turning speed of each wheel (slip; 1 default);
        ``disturbance`` (N, 2): added to each driven wheel's steady speed (robot.speed_noise).

        Each wheel follows its first-order lag exactly; the pose follows the exact arc of the
        mean wheel speeds over the step (the exact average of the exponential response).
        """
        cfg = self.config
        end, mean = self.wheel_response(pwm, per_robot(dt_s), disturbance)
        ground = mean if ground_scale is None else mean * ground_scale
        v, w = body_twist(ground, cfg.wheel_radius_mm, cfg.track_width_mm)
        self.pose = arc_step(self.pose, v, w, dt_s)
        self.path_mm = self.path_mm + np.abs(v) * dt_s
        self.wheel_rad_s = end

    def wheel_response(
        self,
        pwm: FloatArray,
        dt_s: Union[float, FloatArray],
        disturbance: Optional[FloatArray] = None,
    ) -> Tuple[FloatArray, FloatArray]:
        """The wheel speeds (N, 2) after ``dt_s`` of the PWM (N, 2) held constant, and their
        exact mean over it (``dt_s``: one step for all, or (N, 1) one per robot, > 0);
        ``disturbance`` (N, 2) [rad/s] moves a driven wheel's steady speed by at most that
        speed either way (within 0 and twice it: zero mean; a one-sided cut at 0 would push a
        wheel barely above its dead zone on by 0.4 sd on average)."""
        dead_zone, gain, tau = self._motors[:, 0], self._motors[:, 1], self._motors[:, 2]
        above = np.maximum(np.abs(pwm) - dead_zone, 0.0)
        speed = np.minimum(gain * above, self._max_speed)
        if disturbance is not None:  # (an undriven wheel's speed is 0: undisturbed)
            speed = speed + np.clip(disturbance, -speed, speed)
        target = np.sign(pwm) * speed
        if self._coasts:
            tau = np.where(above > 0.0, tau, self._motors[:, 3])
        decay = np.exp(-dt_s / tau)
        start = self.wheel_rad_s
        end = target + (start - target) * decay
        mean = target + (start - target) * (1.0 - decay) * tau / dt_s
        return end, mean
