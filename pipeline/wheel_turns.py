"""How far a ride's wheels turn the robot beyond what its commands predict, against how far a
profile's speed noise turns it (``agv-sim compare``'s ``wheel_turns``,
``bench/bench_wheel_turns.py``).

A heading error is what a docking cannot take back once the wheels are told to stop, and a
turn the commands do not predict is what no controller reading its commands can foresee. Over
windows of ``WINDOW_S`` while the wheels move, each ride's logged wheel speeds turn the robot by
``R (right - left) / track`` integrated; the profile's nominal motors, driven open loop by the
script's rebuilt commands (pipeline.script_commands), predict a turn. The logged turn less the
predicted one is split into a part proportional to the prediction (``turn_gain`` = the real turn
per predicted turn: 1 for motors whose turning answers like the robot's) and the rest, whose
standard deviation is ``real_unexplained_rad``: the turn the commands leave unexplained (an
upper bound of the robot's own scatter: what the motor model misses beyond a gain is in it too).
The same motors with the profile's speed noise on (``speed_noise_rad_s``, seeded) turn it by
``simulated_rad`` more than without: the scatter the simulator gives. Their ratio says whether
the profile's robot weaves like the real one (the laser scans of ``rides_500_2`` show that the
logged wheel speeds do turn the robot: ``bench/bench_wheel_turns.py``).

``matching_speed_noise`` turns that into a measurement: the speed noise whose scatter turns the
motors' robot as far as the rides' wheels do beyond what the motors predict (the scatter grows
in proportion to the noise, but for the wheels it stops at 0: one correction for that), the
mean over MATCH_SEEDS noise seeds (one seed's scatter varies by ~8 %): ``agv-sim identify``
writes it into the profile it makes.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from nodes.sim.robot import RobotConfig
from pipeline.script_commands import WheelLog, open_loop_batch

WINDOW_S = 0.6  # about the command delay plus the lag of a VC200's wheels
MOVING_RAD_S = 0.3  # a row counts as moving while either wheel turns faster than this
NOISE_SEED = 0
MATCH_SEEDS = (0, 1, 2, 3)
PROBE_NOISE_RAD_S = 1.0  # the speed noise matching_speed_noise scales from
MAX_NOISE_RAD_S = 10.0


def turn_rate(speed_rad_s: np.ndarray, robot: RobotConfig) -> np.ndarray:
    """The yaw rate [rad/s] of wheel speeds (K, 2) [left, right] on ``robot``'s geometry."""
    result: np.ndarray = (
        robot.wheel_radius_mm * (speed_rad_s[:, 1] - speed_rad_s[:, 0]) / robot.track_width_mm
    )
    return result


def headings(time_s: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """The heading [rad] at each row, from 0 at the first: ``rate`` held from each row to the
    next."""
    result: np.ndarray = np.concatenate([[0.0], np.cumsum(rate[:-1] * np.diff(time_s))])
    return result


def window_turns(
    time_s: np.ndarray, rate: np.ndarray, moving: np.ndarray, window_s: float = WINDOW_S
) -> np.ndarray:
    """The heading change [rad] over each window from a row to the first row ``window_s``
    later, over the windows whose rows all move (``rate`` held from each row to the next)."""
    k = len(time_s)
    if k < 2:
        return np.zeros(0)
    heading = headings(time_s, rate)
    start = np.arange(k)
    end = np.searchsorted(time_s, time_s + window_s)
    inside = end < k
    start, end = start[inside], end[inside]
    stopped = np.concatenate([[0], np.cumsum(~moving)])  # stopped rows before each row
    moving_all = stopped[end + 1] - stopped[start] == 0
    result: np.ndarray = heading[end[moving_all]] - heading[start[moving_all]]
    return result


def wheel_turns(
    robot: RobotConfig,
    logs: Sequence[WheelLog],
    window_s: float = WINDOW_S,
    seed: int = NOISE_SEED,
    quiet: Optional[Sequence[np.ndarray]] = None,
) -> Optional[Dict[str, Any]]:
    """The turns of ``logs`` against ``robot``'s motors (module docstring); None without logs
    or without a window in which the wheels move throughout. ``quiet``: the motors' open-loop
    speeds without speed noise where already run (``open_loop_batch``; the noise does not
    change them)."""
    if not logs:
        return None
    quiet = open_loop_batch(robot, logs) if quiet is None else quiet
    noisy = open_loop_batch(robot, logs, noise_seed=seed) if robot.speed_noise_rad_s > 0 else quiet
    predicted: List[np.ndarray] = []
    missed: List[np.ndarray] = []
    scatter: List[np.ndarray] = []
    for log, model, disturbed in zip(logs, quiet, noisy):
        moving = (np.abs(log.speed_rad_s) > MOVING_RAD_S).any(axis=1)

        def turns(speed: np.ndarray, log: WheelLog = log, moving: np.ndarray = moving) -> Any:
            return window_turns(log.time_s, turn_rate(speed, robot), moving, window_s)

        predicted.append(turns(model))
        missed.append(turns(log.speed_rad_s - model))
        scatter.append(turns(disturbed - model))
    dp, dm, ds = (np.concatenate(x) for x in (predicted, missed, scatter))
    if len(dp) < 2 or not np.any(dp):
        return None
    beta = float(dp @ dm / (dp @ dp))
    unexplained = float(np.std(dm - beta * dp))
    simulated = float(np.std(ds))
    return {
        "window_s": window_s,
        "windows": int(len(dp)),
        "turn_gain": round(1.0 + beta, 4),
        "real_unexplained_rad": round(unexplained, 5),
        "simulated_rad": round(simulated, 5),
        "ratio": round(simulated / unexplained, 3) if unexplained > 0 else None,
    }


def matching_speed_noise(
    robot: RobotConfig, logs: Sequence[WheelLog], window_s: float = WINDOW_S
) -> Optional[Dict[str, Any]]:
    """The ``speed_noise_rad_s`` (at the robot's ``speed_noise_time_s``) whose scatter turns
    ``robot``'s motors as far over ``window_s`` as the rides' wheels turn beyond what those
    motors predict (module docstring): ``speed_noise_rad_s``, the ``real_unexplained_rad`` it
    matches and the ``simulated_rad`` it gives (mean over MATCH_SEEDS); None without logs or
    without an unexplained turn."""
    if not logs:
        return None
    quiet = open_loop_batch(robot, logs)
    probe = wheel_turns(replace(robot, speed_noise_rad_s=0.0), logs, window_s, quiet=quiet)
    if probe is None or probe["real_unexplained_rad"] <= 0:
        return None
    real = probe["real_unexplained_rad"]

    def scatter(sigma: float) -> float:
        noisy = replace(robot, speed_noise_rad_s=sigma)
        turns = [wheel_turns(noisy, logs, window_s, seed, quiet) for seed in MATCH_SEEDS]
        return float(np.mean([t["simulated_rad"] for t in turns if t is not None]))

    sigma = PROBE_NOISE_RAD_S
    for _ in range(2):  # proportional, then once more for the wheels that stop at 0
        sigma = min(sigma * real / max(scatter(sigma), 1e-12), MAX_NOISE_RAD_S)
    return {
        "window_s": window_s,
        "speed_noise_rad_s": round(sigma, 4),
        "real_unexplained_rad": real,
        "simulated_rad": round(scatter(sigma), 5),
        "seeds": len(MATCH_SEEDS),
    }
