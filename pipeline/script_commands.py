"""The legacy script's wheel commands rebuilt from a ride's log, and a robot profile's motors
driven by them open loop (the motors alone, in ``agv-sim calibrate``'s report and in
``agv-sim compare``).

A ``rides_500_2`` log holds, for every iteration of the script's loop, the angle and angle
setpoint it used and the wheel speeds it measured, but no PWM. The PWM follows from them, as
the script computed it: its alignment PID (the legacy preset's gains, its first step over the
script's pause, ``Ride.start_pause_s``) turns the logged angle error into the wheel speed
difference, the wheel setpoints are the base speed less and plus it, and its wheel loops (the
legacy ones: gains, dead-zone offsets, the minimum speed, an output opposing the motion cut to
0) turn each setpoint and the logged speed into the PWM. Fed to a profile's motors open loop
(``nodes.sim.robot.Drive``, the simulator's own motor model, behind the profile's command
delay and driver ramp), that PWM gives the wheel speeds the profile predicts for the ride;
their miss against the logged speeds tells how well the profile's motors are the robot's,
apart from the rest of the loop (the closed-loop replay folds the controller's and the
trajectory's differences into the same speeds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from nodes.control.pid import PID
from nodes.control.wheels import WheelConfig, WheelController
from nodes.sim.robot import Drive, RobotConfig, motor_table
from nodes.sim.settings import AgvConfig
from nodes.sim.simulator import ou_step, ramp_pwm
from pipeline.rides import Ride

CONTROLLER = "legacy"
WHEEL_COLUMNS = ("left_speed_rad_s", "right_speed_rad_s")
COMMAND_COLUMNS = ("time_s", "angle_rad", "angle_setpoint_rad") + WHEEL_COLUMNS


@dataclass(frozen=True)
class WheelLog:
    """One ride's loop iterations: their times [s], the PWM the script sent at each (K, 2)
    [left, right] within the range our legacy wheel loops send (their ``pwm_limit``: what
    the motors get), the wheel speeds it measured there (K, 2), and the script's own PWM
    before that limit (``script_pwm`` ``limited=False``; None: not kept)."""

    name: str
    time_s: np.ndarray
    pwm: np.ndarray
    speed_rad_s: np.ndarray
    sent_pwm: Optional[np.ndarray] = None


def script_pwm(
    config: AgvConfig,
    time_s: np.ndarray,
    angle_rad: np.ndarray,
    angle_setpoint_rad: np.ndarray,
    speed_rad_s: np.ndarray,
    base_speed_rad_s: float,
    pause_s: float,
    limited: bool = True,
) -> np.ndarray:
    """The PWM (K, 2) the legacy script sent at each logged iteration (module docstring); a
    reading the log leaves blank (NaN: the rows before the first valid one) counts as 0, as
    the script's zero-filled median had it. ``limited``: within our legacy loops'
    ``pwm_limit`` (what reaches the motors); else the script's own range, its wheel PID's
    limit plus the dead-zone offset (``script_pwm_limit``; the PID's state is the same)."""
    docking = config.controller(CONTROLLER)
    wheels = config.wheel_loops(CONTROLLER)
    align = PID(replace(docking.align_pid, first_dt_s=pause_s), 1)
    loops = [
        replace(
            w,
            pid=replace(w.pid, first_dt_s=pause_s),
            pwm_limit=w.pwm_limit if limited else script_pwm_limit(w),
        )
        for w in (wheels.left, wheels.right)
    ]
    control = WheelController(loops, 1)
    angle = np.nan_to_num(np.asarray(angle_rad, dtype=float))
    setpoint = np.nan_to_num(np.asarray(angle_setpoint_rad, dtype=float))
    speed = np.nan_to_num(np.asarray(speed_rad_s, dtype=float))
    steps = np.diff(np.asarray(time_s, dtype=float), prepend=math.nan)
    out = np.zeros((len(steps), 2))
    for i, dt in enumerate(steps):
        dt = float(dt) if dt > 0 else 1e-3  # (the first row: its PID steps span the pause)
        u = align(setpoint[i : i + 1], angle[i : i + 1], dt)
        wheel_setpoints = np.array([[base_speed_rad_s - u[0], base_speed_rad_s + u[0]]])
        out[i] = control.compute_pwm(wheel_setpoints, speed[i : i + 1], dt)[0]
    return out


def script_pwm_limit(wheel: WheelConfig) -> float:
    """The largest PWM the legacy script could send on a wheel: its PID's output limit plus
    the dead-zone offset it adds (1480 on the left, 1450 on the right)."""
    pid = wheel.pid
    return max(pid.output_max, -pid.output_min) + wheel.dead_zone_offset_pwm


def command_range(config: AgvConfig, logs: Sequence[WheelLog]) -> Optional[Dict[str, Any]]:
    """How far the script's own commands (``WheelLog.sent_pwm``) reached against the range
    our legacy wheel loops send (their ``pwm_limit``, ±1000: the commands beyond it are
    cut there): ``peak_pwm`` (the largest magnitude), ``rows`` and ``beyond_rows`` (the
    iterations where either wheel's command was beyond the limit) and ``limit_pwm`` (the
    smaller wheel's limit); None without a log that kept them."""
    sent = [log.sent_pwm for log in logs if log.sent_pwm is not None]
    if not sent:
        return None
    wheels = config.wheel_loops(CONTROLLER)
    limits = np.array([wheels.left.pwm_limit, wheels.right.pwm_limit])
    every = np.abs(np.concatenate(sent))
    return {
        "peak_pwm": round(float(every.max()), 1),
        "rows": int(len(every)),
        "beyond_rows": int((every > limits + 1e-9).any(axis=1).sum()),
        "limit_pwm": float(limits.min()),
    }


def wheel_log(ride: Ride, config: AgvConfig) -> Optional[WheelLog]:
    """The ride's WheelLog (None: its log holds no wheel speeds, or cannot be read again)."""
    from dataset.errors import DatasetError
    from dataset.legacy import read_ride

    if not ride.source:
        return None
    try:
        steps = read_ride(Path(ride.source)).steps
    except (DatasetError, OSError):
        return None
    if not all(c in steps for c in COMMAND_COLUMNS):
        return None
    time_s = np.asarray(steps["time_s"], dtype=float)
    speed = np.stack([np.asarray(steps[c], dtype=float) for c in WHEEL_COLUMNS], axis=1)
    sent = script_pwm(
        config,
        time_s,
        steps["angle_rad"],
        steps["angle_setpoint_rad"],
        speed,
        ride.base_speed_rad_s,
        ride.start_pause_s,
        limited=False,
    )
    wheels = config.wheel_loops(CONTROLLER)
    limit = np.array([wheels.left.pwm_limit, wheels.right.pwm_limit])
    pwm = np.clip(sent, -limit, limit)  # (our loops' limit: what reaches the motors)
    return WheelLog(ride.name, time_s, pwm, np.nan_to_num(speed), sent)


def wheel_logs(rides: Sequence[Ride], config: AgvConfig) -> List[WheelLog]:
    """The WheelLogs of the rides that log wheel speeds."""
    logs = (wheel_log(r, config) for r in rides)
    return [log for log in logs if log is not None]


def open_loop_speeds(robot: RobotConfig, log: WheelLog) -> np.ndarray:
    """The wheel speeds (K, 2) that ``robot``'s nominal motors give at the log's rows when
    the script's PWM drives them (``open_loop_batch`` of the one log)."""
    return open_loop_batch(robot, [log])[0]


def open_loop_batch(
    robot: RobotConfig, logs: Sequence[WheelLog], noise_seed: Optional[int] = None
) -> List[np.ndarray]:
    """``open_loop_speeds`` of each log, all in one batch of robots: each row's command
    reaches the motors ``actuation_delay_s`` after it was sent (the last one sent by then
    acts; in continuous time, where the simulator rounds the delay to whole steps), through
    the driver's ramp (``pwm_slew_per_s``), and holds to the next row. With ``noise_seed``
    the motors' speeds are disturbed as the simulator disturbs them (``speed_noise_rad_s``:
    an Ornstein-Uhlenbeck process per wheel of ``speed_noise_time_s``, here over each row's
    own step, drawn from the seed); None: the nominal motors alone."""
    return open_loop_many([robot], logs, noise_seed)[0]


def open_loop_many(
    robots: Sequence[RobotConfig], logs: Sequence[WheelLog], noise_seed: Optional[int] = None
) -> List[List[np.ndarray]]:
    """``open_loop_batch`` of each of ``robots`` (their motors, command delays and ramps; the
    speed noise and top speeds of the first), all in one batch: per robot, the speeds of each
    log, each the same as that robot's own batch gives (a least squares' steps in one run)."""
    n = len(robots) * len(logs)
    rows = max(len(log.time_s) for log in logs)
    pwm = np.zeros((n, rows, 2))
    time_s = np.zeros((n, rows))
    sent = np.full((n, rows), -1)
    for r, robot in enumerate(robots):
        for i, log in enumerate(logs):
            b, k = r * len(logs) + i, len(log.time_s)
            pwm[b, :k] = log.pwm
            time_s[b, :k] = log.time_s
            time_s[b, k:] = log.time_s[-1] + 1e-9 * np.arange(1, rows - k + 1)  # (past its end)
            late = log.time_s - robot.actuation_delay_s + 1e-9
            sent[b, :k] = np.searchsorted(log.time_s, late, side="right") - 1
    steps = np.maximum(np.diff(time_s, axis=1), 1e-9)  # (a repeated stamp: no time passes)
    first = robots[0]
    drive = Drive(first, np.zeros((n, 3)))
    drive.set_motors(np.repeat(np.stack([motor_table(r) for r in robots]), len(logs), axis=0))
    rates = np.repeat([r.pwm_slew_per_s for r in robots], len(logs))[:, None]  # (each its own)
    # the command at the motors' end of the delay at each row (0 before the first arrives)
    arrived = pwm[np.arange(n)[:, None], np.maximum(sent, 0)]
    commands = np.where((sent >= 0)[..., None], arrived, 0.0)
    at_motors = np.zeros((n, 2))
    out = np.zeros((n, rows, 2))
    noisy = noise_seed is not None and first.speed_noise_rad_s > 0
    rng = np.random.default_rng(noise_seed)
    state = rng.standard_normal((n, 2)) if noisy else None
    for j in range(rows):
        out[:, j] = drive.wheel_rad_s
        if j + 1 == rows:
            break
        command = commands[:, j]
        dt = steps[:, j : j + 1]
        at_motors = ramp_pwm(command, at_motors, rates, dt)
        disturbance = None
        if state is not None:
            keep = np.exp(-dt / first.speed_noise_time_s)
            state = ou_step(state, keep, rng.standard_normal((n, 2)))
            disturbance = first.speed_noise_rad_s * state
        drive.wheel_rad_s = drive.wheel_response(at_motors, dt, disturbance)[0]
    first_row = [r * len(logs) for r in range(len(robots))]
    return [[out[b + i, : len(log.time_s)] for i, log in enumerate(logs)] for b in first_row]


def open_loop_rms(robot: RobotConfig, logs: Sequence[WheelLog]) -> float:
    """The RMS miss [rad/s] of ``open_loop_speeds`` against the logged speeds, over every
    row and both wheels of ``logs`` (NaN without logs)."""
    if not logs:
        return math.nan
    misses = [model - log.speed_rad_s for model, log in zip(open_loop_batch(robot, logs), logs)]
    return float(np.sqrt(np.mean(np.concatenate(misses) ** 2)))
