"""``agv-sim calibrate RIDES... -o ROBOT.yaml``: the robot's motors identified from real rides.

The legacy rides log the wheels' speeds beside the readings, and the legacy wheel PID (which
the simulator runs as it ran on the robot) turns a motor's response into those speeds: how
soon the wheels move, how far they overshoot at the start, how fast they run against the
setpoint. The simulator's motors (per motor: gain above the dead zone, dead zone; the lag;
the command path's dead time, ``sim.robot.actuation_delay_s``; the motor driver's ramp,
``sim.robot.pwm_slew_per_s``) are fitted with CMA-ES (``cma``) so that the rides' starts,
replayed under the legacy preset, reproduce per ride

- the wheel speeds: each wheel's peak speed in the first 1.5 s, the time the wheels' mean
  first reaches 0.5 rad/s, each wheel's mean speed from 2 s to 6 s over the base speed, and
  there the standard deviation of each wheel's speed and of the right's less the left's (the
  legacy wheel loops' saw-tooth and the turn it makes: pipeline.rides.cruise_spread);
- the trajectory: the distance and angle at TRACK_TIMES_S (every 0.5 s over the first 5 s;
  the simulated ones the controller's, as the script logged its own, averaged over the
  repeats);
- the outcome: the docking distance and motion time (medians over ``repeats`` noise seeds),
  and over the rides the share that overshoots through the stop band.

Each candidate runs every training ride ``repeats`` times (one batch, engine recorder);
candidates of a generation run in ``jobs`` processes. Cross-validation by ride: the rides are
split into ``folds``; each fold is scored (``pipeline.rides.score``) by the motors fitted on
the other folds, its mean predictor being the mean of those folds' rides. The profile
(``-o``) is then fitted on every ride: a config override of ``sim.robot``'s motors, with its
provenance and the parameters' uncertainty (CMA-ES's standard deviations at the end, and the
spread of the folds' fits) in its header; the report (``ROBOT.report.json``) holds the
cross-validated scores, each fold's fit and every held-out ride's simulated range, and the
motors alone: how far the profile's and each fold's motors, driven open loop by the commands
the script sent (pipeline.script_commands), miss the logged wheel speeds, and the motors
that miss least (``identify``; on the shared rides 0.96 rad/s RMS against the closed-loop
fit's 13.3, yet no better in the closed loop: README "Calibration").
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import textwrap
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from nodes.common.config import from_mapping, merge
from nodes.common.errors import DockingError
from nodes.common.outputs import refuse_existing, staged_folder, write_text
from nodes.common.provenance import git_commit
from nodes.sim.engine import Engine, Recorder, StepRecord, TimeGrid, TrialResults
from nodes.sim.robot import MotorSpread, RobotConfig
from nodes.sim.settings import AgvConfig, resolve_noise
from nodes.simrun.sweep import concat_results
from pipeline.calibration_figures import Traces, merge_traces, write_figures
from pipeline.closed_loop_noise import replayed_speed_noise
from pipeline.rides import (
    CRUISE_S,
    MOVING_RAD_S,
    START_WINDOW_S,
    TRACK_TIMES_S,
    Ride,
    campaigns,
    in_campaign_order,
    mae,
    ride_trials,
    scanner_tof_errors,
    score,
    with_tof_errors,
)
from pipeline.script_commands import (
    WheelLog,
    open_loop_batch,
    open_loop_many,
    open_loop_rms,
    wheel_logs,
)
from pipeline.wheel_turns import matching_speed_noise, wheel_turns

CONTROLLER = "legacy"


@dataclass(frozen=True)
class Param:
    """One fitted number: its config field (under sim.robot), bounds, log scale or not."""

    name: str
    motor: str  # left_motor | right_motor | both | robot (a field of sim.robot itself)
    field: str
    low: float
    high: float
    log: bool
    # the field's 0 means "none" (no ramp): as good as the high bound, where a fit starts
    zero_is_high: bool = False

    def value(self, u: float) -> float:
        """The value at ``u`` in [0, 1]."""
        u = min(max(u, 0.0), 1.0)
        if self.log:
            return float(math.exp(math.log(self.low) + u * math.log(self.high / self.low)))
        return float(self.low + u * (self.high - self.low))


PARAMS = (
    Param("left_gain", "left_motor", "gain_rad_s_per_pwm", 0.01, 1.0, True),
    Param("right_gain", "right_motor", "gain_rad_s_per_pwm", 0.01, 1.0, True),
    Param("left_dead_zone", "left_motor", "dead_zone_pwm", 300.0, 620.0, False),
    Param("right_dead_zone", "right_motor", "dead_zone_pwm", 300.0, 620.0, False),
    Param("time_constant", "both", "time_constant_s", 0.02, 1.5, True),
    Param("actuation_delay", "robot", "actuation_delay_s", 0.0, 0.3, False),
    Param("pwm_slew", "robot", "pwm_slew_per_s", 300.0, 30000.0, True, zero_is_high=True),
    Param("coast_time_constant", "both", "coast_time_constant_s", 0.02, 3.0, True),
    # the wheels' own scatter (sim.robot.speed_noise_rad_s): what the closed loop's wheel cycle
    # and the turn it makes (cruise_sd, turn_sd) see; its low bound stands for none
    Param("speed_noise", "robot", "speed_noise_rad_s", 0.05, 5.0, True),
)

SPEED_NOISE = next(p for p in PARAMS if p.name == "speed_noise")
# what ``identify`` fits: PARAMS but the speed noise (open loop, the logs' own speeds drive
# the commands: a least squares on them cannot see it)
IDENTIFY_PARAMS = tuple(p for p in PARAMS if p.name != "speed_noise")
# where a fit starts the speed noise when its start has none [rad/s]: the shared rides'
# wheels scatter by ~1 rad/s in steady motion (README "Simulator")
SPEED_NOISE_START = 1.0


def _motors_of(p: Param) -> Tuple[str, ...]:
    """The motors a motor parameter sets (none for a field of sim.robot itself)."""
    return {"both": ("left_motor", "right_motor"), "robot": ()}.get(p.motor, (p.motor,))


def robot_fields(
    values: Dict[str, float], params: Sequence[Param] = PARAMS
) -> Dict[str, Dict[str, float]]:
    """The sim.robot fields that the fitted ``values`` (PARAMS names) set: ``left_motor``,
    ``right_motor`` (MotorConfig fields) and ``robot`` (fields of sim.robot itself)."""
    out: Dict[str, Dict[str, float]] = {"left_motor": {}, "right_motor": {}, "robot": {}}
    for p in params:
        if p.motor == "robot":
            out["robot"][p.field] = values[p.name]
        for motor in _motors_of(p):
            out[motor][p.field] = values[p.name]
    return out


def with_params(
    config: AgvConfig, values: Dict[str, float], params: Sequence[Param] = PARAMS
) -> AgvConfig:
    """``config`` with the fitted motor values (``params``' names) in sim.robot."""
    robot = config.sim.robot
    fields: Dict[str, Dict[str, Any]] = dict(robot_fields(values, params))
    robot = replace(
        robot,
        left_motor=replace(robot.left_motor, **fields["left_motor"]),
        right_motor=replace(robot.right_motor, **fields["right_motor"]),
        **fields["robot"],
    )
    return replace(config, sim=replace(config.sim, robot=robot))


def motor_spread_of(fits: Sequence[Dict[str, Any]]) -> Dict[str, Any]:
    """The trial-to-trial motor spread (``MotorSpread.modes``) that the folds' fits show: one
    mode per fit, its deviation from the fits' mean (MODE_FIELDS: log gains, dead zones, log
    lag) over sqrt(fits - 1), so that the draws are normal with the fits' covariance, and
    values the fits trade against each other (a gain against its dead zone, one motor against
    the other) move together instead of apart. Empty with fewer than two fits. (The delay,
    one per robot and in whole control steps, keeps its fitted value.)"""
    if len(fits) < 2:
        return {}
    x = np.array(
        [
            [
                math.log(f["left_gain"]),
                math.log(f["right_gain"]),
                f["left_dead_zone"],
                f["right_dead_zone"],
                math.log(f["time_constant"]),
            ]
            for f in fits
        ],
        dtype=float,
    )
    modes = (x - x.mean(axis=0)) / math.sqrt(len(fits) - 1)
    return {"modes": [[round(float(v), 4) for v in row] for row in modes]}


def with_spread(config: AgvConfig, spread: Dict[str, Any]) -> AgvConfig:
    """``config`` whose trials draw their motors with ``spread`` (MotorSpread fields)."""
    robot = replace(config.sim.robot, motor_spread=from_mapping(MotorSpread, spread))
    return replace(config, sim=replace(config.sim, robot=robot))


def decode(u: Sequence[float], params: Sequence[Param] = PARAMS) -> Dict[str, float]:
    return {p.name: p.value(float(x)) for p, x in zip(params, u)}


class WheelFeatures:
    """Engine recorder: each trial's wheel-speed features (module doc) from its encoders, and
    its distance and angle (the controller's, as the script logged its own) at
    TRACK_TIMES_S; a trial that has stopped keeps its last values."""

    def __init__(self, n: int) -> None:
        self.peak = np.zeros((n, 2))  # each wheel's, [left, right]
        self.moving_s = np.full(n, np.nan)
        self.cruise_sum = np.zeros((n, 2))
        self.cruise_n = np.zeros(n)
        # sums of squares over CRUISE_S: each wheel's speed, the right less the left
        self.cruise_sq = np.zeros((n, 2))
        self.turn_sum = np.zeros(n)
        self.turn_sq = np.zeros(n)
        self.last = np.full((n, 2), np.nan)  # distance mm, angle rad
        self.tracked = np.full((n, len(TRACK_TIMES_S), 2), np.nan)
        self.grid = TimeGrid(n, TRACK_TIMES_S)

    def __call__(self, rec: StepRecord) -> None:
        wheels = rec.encoders
        speed = wheels.mean(axis=1)
        on = rec.running
        t = rec.clocks_s()  # (each trial's own where steps differ)
        now = np.stack([rec.telemetry.distance_mm, rec.telemetry.angle_rad], axis=1)
        fresh = on[:, None] & np.isfinite(now)
        self.last = np.where(fresh, now, self.last)
        for rows, k in self.grid.due(t):
            self.tracked[rows, k] = self.last[rows]
        early = (on & (t <= START_WINDOW_S))[:, None]
        self.peak = np.where(early, np.maximum(self.peak, wheels), self.peak)
        first = on & np.isnan(self.moving_s) & (speed > MOVING_RAD_S)
        self.moving_s[first] = t[first]
        cruising = on & (CRUISE_S[0] <= t) & (t <= CRUISE_S[1])
        if cruising.any():
            running = np.where(cruising[:, None], wheels, 0.0)
            turn = running[:, 1] - running[:, 0]
            self.cruise_sum += running
            self.cruise_sq += running**2
            self.turn_sum += turn
            self.turn_sq += turn**2
            self.cruise_n += cruising

    def track(self) -> np.ndarray:
        """(n, len(TRACK_TIMES_S), 2): distance and angle at each time (the last values for
        the times after every trial stopped)."""
        return np.where(self.grid.left()[..., None], self.last[:, None, :], self.tracked)

    def cruise(self) -> np.ndarray:
        """(n, 2): each wheel's mean speed over CRUISE_S (NaN: never running there)."""
        return self._mean(self.cruise_sum)

    def cruise_sd(self) -> np.ndarray:
        """(n, 2): each wheel's standard deviation over CRUISE_S (pipeline.rides.cruise_spread)."""
        return self._sd(self.cruise_sum, self.cruise_sq)

    def turn_sd(self) -> np.ndarray:
        """(n,): the standard deviation of the right wheel's speed less the left's there."""
        return self._sd(self.turn_sum[:, None], self.turn_sq[:, None])[:, 0]

    def _mean(self, total: np.ndarray) -> np.ndarray:
        n = self.cruise_n[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n > 0, total / n, np.nan)

    def _sd(self, total: np.ndarray, squares: np.ndarray) -> np.ndarray:
        mean = self._mean(total)
        variance = self._mean(squares) - mean**2
        return np.where(self.cruise_n[:, None] > 1, np.sqrt(np.maximum(variance, 0.0)), np.nan)


@dataclass(frozen=True)
class Simulated:
    """What ``simulate`` gives for each ride (rides x repeats arrays; the wheels' peak and
    cruise ratio rides x repeats x [left, right])."""

    results: TrialResults
    peak: np.ndarray
    moving_s: np.ndarray
    cruise_ratio: np.ndarray
    track: np.ndarray  # rides x repeats x TRACK_TIMES_S x (distance mm, angle rad)
    cruise_sd: np.ndarray  # rides x repeats x [left, right] (rad/s)
    turn_sd: np.ndarray  # rides x repeats (rad/s)


def simulate(
    config: AgvConfig,
    rides: Sequence[Ride],
    repeats: int,
    seed: int,
    traces: Optional[List[Traces]] = None,
) -> Simulated:
    """Every ride's start ``repeats`` times under ``config`` and the legacy preset (each
    campaign with its pause: pipeline.rides.replay_config); ``rides`` in campaign order.
    ``traces``: a list that gets each campaign's Traces (its trials' time series)."""
    if list(rides) != in_campaign_order(rides):
        raise ValueError("simulate: rides must come in campaign order (in_campaign_order)")
    trials = ride_trials(rides, repeats, seed, config)
    parts, peak, moving, cruise, tracks, cruise_sd, turn_sd = [], [], [], [], [], [], []
    for campaign in campaigns(rides, repeats):
        cfg = resolve_noise(campaign.config(config, CONTROLLER), True)
        engine = Engine(cfg.sim, cfg.controller(CONTROLLER), cfg.wheel_loops(CONTROLLER))
        features = WheelFeatures(len(campaign.trials))
        recorder: Recorder = features
        if traces is not None:
            trace = Traces(len(campaign.trials), cfg.sim.max_time_s)
            traces.append(trace)

            def recorder(rec: StepRecord, f: WheelFeatures = features, t: Traces = trace) -> None:
                f(rec)
                t(rec)

        parts.append(engine.run(trials.subset(campaign.trials), recorder=recorder))
        peak.append(features.peak)
        moving.append(features.moving_s)
        cruise.append(features.cruise())
        tracks.append(features.track())
        cruise_sd.append(features.cruise_sd())
        turn_sd.append(features.turn_sd())
    shape = (len(rides), repeats)
    speeds = np.repeat([r.base_speed_rad_s for r in rides], repeats)
    return Simulated(
        concat_results(trials, parts),
        np.concatenate(peak).reshape(shape + (2,)),
        np.concatenate(moving).reshape(shape),
        (np.concatenate(cruise) / speeds[:, None]).reshape(shape + (2,)),
        np.concatenate(tracks).reshape(shape + (len(TRACK_TIMES_S), 2)),
        np.concatenate(cruise_sd).reshape(shape + (2,)),
        np.concatenate(turn_sd).reshape(shape),
    )


# how much of each term counts as one unit of loss
SCALES = {
    "distance": 300.0,
    "time": 2.0,
    "peak": 1.0,
    "moving": 0.1,
    "cruise": 0.15,
    "track_distance": 100.0,
    "track_angle": 0.15,
    "cruise_sd": 0.3,
    "turn_sd": 0.3,
}


def loss(sim: Simulated, rides: Sequence[Ride], band_fraction: float) -> float:
    """The sum of ``loss_terms``."""
    return float(sum(loss_terms(sim, rides, band_fraction).values()))


def loss_terms(sim: Simulated, rides: Sequence[Ride], band_fraction: float) -> Dict[str, float]:
    """Per SCALES term the mean over rides (and, for the tracks, over TRACK_TIMES_S) of the
    squared scaled misses; ``overshoot``: the overshoot share's squared miss over 0.1."""
    res, shape = sim.results, sim.moving_s.shape
    docked = np.asarray(res.docked).reshape(shape)
    distance = np.where(docked, res.docking_distance_mm.reshape(shape), np.nan)
    time_s = np.where(docked, res.docking_time_s.reshape(shape), np.nan)
    terms: Dict[str, float] = {}
    with warnings.catch_warnings():  # (a ride no repeat docked: all-NaN medians)
        warnings.simplefilter("ignore", RuntimeWarning)
        pairs: Dict[str, Tuple[np.ndarray, Sequence[Any]]] = {
            "distance": (
                np.nanmedian(distance, axis=1),
                [r.docking_distance_mm for r in rides],
            ),
            "time": (np.nanmedian(time_s, axis=1), [r.motion_time_s for r in rides]),
            "peak": (np.nanmean(sim.peak, axis=1), [r.start_peak_rad_s for r in rides]),
            "moving": (np.nanmean(sim.moving_s, axis=1), [r.moving_s for r in rides]),
            "cruise": (np.nanmean(sim.cruise_ratio, axis=1), [r.cruise_ratio for r in rides]),
            "cruise_sd": (np.nanmean(sim.cruise_sd, axis=1), [r.cruise_sd_rad_s for r in rides]),
            "turn_sd": (np.nanmean(sim.turn_sd, axis=1), [r.turn_sd_rad_s for r in rides]),
        }
        for k, name in enumerate(("track_distance", "track_angle")):
            # (a track miss where the ride logged nothing is NaN: skipped)
            pairs[name] = (
                np.nanmean(sim.track[..., k], axis=1),
                [_track_of(r, k) for r in rides],
            )
    for name, (simulated, real) in pairs.items():
        miss = (simulated - np.asarray(real, dtype=float)) / SCALES[name]
        # a ride the simulator never docks costs as much as a miss of 3 units
        miss = np.where(np.isnan(simulated) & np.isfinite(real), 3.0, miss)
        terms[name] = float(np.nanmean(miss**2)) if np.isfinite(miss).any() else 0.0
    setpoints = np.array([r.setpoint_mm for r in rides])
    assert res.overshoot_mm is not None
    over_sim = (res.overshoot_mm.reshape(shape) > band_fraction * setpoints[:, None]).mean()
    over_real = np.mean([r.overshoot_mm > band_fraction * r.setpoint_mm for r in rides])
    terms["overshoot"] = float(((over_sim - over_real) / 0.1) ** 2)
    return terms


def _track_of(ride: Ride, k: int) -> Tuple[float, ...]:
    """A ride's logged distance (k 0) or angle (1) at TRACK_TIMES_S (NaN where not logged)."""
    values = ride.track_distance_mm if k == 0 else ride.track_angle_rad
    return values if len(values) == len(TRACK_TIMES_S) else (math.nan,) * len(TRACK_TIMES_S)


@dataclass(frozen=True)
class FitOptions:
    generations: int = 12
    popsize: int = 8
    repeats: int = 4
    seed: int = 0
    jobs: int = 1


@dataclass(frozen=True)
class Fit:
    values: Dict[str, float]
    stds: Dict[str, float]  # CMA-ES's standard deviation at the end, in the values' units
    loss: float
    evaluations: int


def _evaluate(args: Tuple[AgvConfig, List[Ride], List[float], int, int, float]) -> float:
    config, rides, u, repeats, seed, band = args
    return loss(simulate(with_params(config, decode(u)), rides, repeats, seed), rides, band)


def _losses(
    config: AgvConfig,
    rides: Sequence[Ride],
    candidates: Sequence[Any],
    options: FitOptions,
    pool: Any,
) -> List[float]:
    """The loss of each candidate (PARAMS in [0, 1]), in ``pool``'s processes (None: here)."""
    band = config.controller(CONTROLLER).stop.legacy_band_fraction
    work = [(config, list(rides), list(c), options.repeats, options.seed, band) for c in candidates]
    return list(pool.map(_evaluate, work)) if pool else [_evaluate(w) for w in work]


def _logs_of(logs: Sequence[WheelLog], rides: Sequence[Ride]) -> List[WheelLog]:
    """The logs of ``rides`` (by name)."""
    names = {r.name for r in rides}
    return [log for log in logs if log.name in names]


IDENTIFY_EVALUATIONS = 300  # identify's budget of open-loop runs per start (~150 converge)
# ... and the (command delay s, motor lag s) it starts from beside the config's own motors:
# the fit trades the lag against the delay and a local method stays in the valley it starts
# in (the 12 shared wheel logs from the built-in motors: 0.96 rad/s RMS at a 0.87 s lag and a
# 0.018 s delay; from these, 0.83 at 0.65 s and 0.16 s, or 0.84 at 0.47 s and 0.3 s)
IDENTIFY_STARTS = tuple((delay, lag) for delay in (0.0, 0.15, 0.3) for lag in (0.1, 0.5, 1.0))


@dataclass(frozen=True)
class Identified:
    """What ``identify`` found: the IDENTIFY_PARAMS values, their standard errors, and each
    start's command delay, lag and the RMS miss [rad/s] its fit ended at."""

    values: Dict[str, float]
    standard_errors: Dict[str, Optional[float]]
    starts: List[Dict[str, float]]


def _started_at(config: AgvConfig, delay_s: float, lag_s: float) -> AgvConfig:
    """``config`` with this command delay and both motors' lag (their coast as it was)."""
    robot = config.sim.robot
    motors = {
        side: replace(
            getattr(robot, side),
            time_constant_s=lag_s,
            coast_time_constant_s=getattr(robot, side).coast_lag_s,
        )
        for side in ("left_motor", "right_motor")
    }
    robot = replace(robot, actuation_delay_s=delay_s, **motors)
    return replace(config, sim=replace(config.sim, robot=robot))


def identify(
    config: AgvConfig,
    logs: Sequence[WheelLog],
    say: Callable[[str], None] = lambda line: None,
) -> Identified:
    """The IDENTIFY_PARAMS values whose motors, driven open loop by the script's commands,
    follow the logged wheel speeds best (least squares over every row of ``logs``, scipy's
    trust-region reflective method within the bounds, from ``config``'s own motors and from
    each of IDENTIFY_STARTS, the lowest miss kept): the motors alone, apart from the rest of
    the loop (the report's ``identified``); and each value's standard error
    (``standard_errors``, at the fit kept)."""
    from scipy.optimize import least_squares  # type: ignore[import-untyped]

    params = IDENTIFY_PARAMS

    def robot_at(u: np.ndarray) -> RobotConfig:
        return with_params(config, decode(list(u), params), params).sim.robot

    def residuals(speeds: Sequence[np.ndarray]) -> np.ndarray:
        return np.concatenate([(s - log.speed_rad_s).ravel() for s, log in zip(speeds, logs)])

    def misses(u: np.ndarray) -> np.ndarray:
        return residuals(open_loop_batch(robot_at(u), logs))  # (all logs in one batch)

    def jacobian_steps(_: Any, points: Iterable[np.ndarray]) -> List[np.ndarray]:
        # least_squares' map for its finite differences (``workers``): every stepped point's
        # misses in one batch, each exactly what ``misses`` gives it
        runs = open_loop_many([robot_at(u) for u in points], logs)
        return [residuals(speeds) for speeds in runs]

    robot = config.sim.robot
    lag = 0.5 * (robot.left_motor.time_constant_s + robot.right_motor.time_constant_s)
    own = (robot.actuation_delay_s, lag)
    starts = [(config, own)] + [(_started_at(config, *s), s) for s in IDENTIFY_STARTS]
    best, tried = None, []
    for k, (start, (delay, lag)) in enumerate(starts, 1):
        found = least_squares(
            misses,
            _encode(start, params),
            bounds=(0.0, 1.0),
            diff_step=1e-3,
            max_nfev=IDENTIFY_EVALUATIONS,
            workers=jacobian_steps,
        )
        rms = math.sqrt(2.0 * float(found.cost) / max(len(found.fun), 1))
        tried.append({"actuation_delay_s": delay, "time_constant_s": lag, "rms_rad_s": rms})
        say(
            f"identify: start {k}/{len(starts)} (delay {delay:g} s, lag {lag:g} s): {rms:.3f} rad/s"
        )
        if best is None or found.cost < best.cost:
            best = found
    assert best is not None
    return Identified(decode(best.x, params), standard_errors(best, params), tried)


def standard_errors(found: Any, params: Sequence[Param]) -> Dict[str, Optional[float]]:
    """Each value's standard error from a least-squares result (scipy's: ``x`` in the fit's
    [0, 1] coordinates, ``fun`` the residuals, interleaved [left, right] per row, ``jac``):
    the Gauss-Newton covariance s^2 (J^T J)^-1, s^2 the residuals' variance inflated for their
    correlation from row to row (as an AR(1) process: (1 + rho) / (1 - rho), rho the residuals'
    lag-one autocorrelation per wheel; a log's successive rows are far from independent),
    mapped to each value by its slope there; None for a value held at its bound or one the
    residuals do not depend on. Local errors: they do not see another optimum (on subsets of
    the shared rides the fit trades the lag against a 0.3 s delay)."""
    residuals = np.asarray(found.fun, dtype=float)
    jac = np.asarray(found.jac, dtype=float)
    dof = max(len(residuals) - len(params), 1)
    lagged = np.corrcoef(residuals[:-2], residuals[2:])[0, 1]  # (the same wheel, a row later)
    rho = float(np.clip(lagged, 0.0, 0.999)) if np.isfinite(lagged) else 0.0
    variance = float(residuals @ residuals) / dof * (1.0 + rho) / (1.0 - rho)
    information = jac.T @ jac
    covariance = variance * np.linalg.pinv(information)
    diagonal = np.diag(information)
    flat = diagonal <= 1e-12 * max(float(diagonal.max()), 1e-300)  # (no say in the residuals)
    out: Dict[str, Optional[float]] = {}
    for k, p in enumerate(params):
        u = float(found.x[k])
        if found.active_mask[k] != 0 or flat[k]:
            out[p.name] = None
            continue
        h = 1e-4
        slope = (p.value(min(u + h, 1.0)) - p.value(max(u - h, 0.0))) / (
            min(u + h, 1.0) - max(u - h, 0.0)
        )
        out[p.name] = float(abs(slope) * math.sqrt(max(covariance[k, k], 0.0)))
    return out


def best_start(
    config: AgvConfig, rides: Sequence[Ride], fits: Sequence[Dict[str, Any]], options: FitOptions
) -> Tuple[Dict[str, float], Dict[str, Any]]:
    """Of ``fits`` (the folds' fitted values), the one with the lowest loss on ``rides``, and
    which it was (``fold``, ``loss``): where the fit on every ride starts (CMA-ES's short
    runs end in different optima; one the folds found can fit all rides better than a run
    from the built-in motors)."""
    values = [{p.name: float(f[p.name]) for p in PARAMS} for f in fits]
    with _pool(options.jobs) as pool:
        losses = _losses(
            config, rides, [_encode(with_params(config, v)) for v in values], options, pool
        )
    k = int(np.argmin(losses))
    return values[k], {"fold": fits[k]["fold"], "loss": round(float(losses[k]), 4)}


def fit(
    config: AgvConfig,
    rides: Sequence[Ride],
    options: FitOptions,
    say: Callable[[str], None] = lambda _: None,
    start: Optional[Dict[str, float]] = None,
) -> Fit:
    """CMA-ES over PARAMS (in [0, 1] each), started from the values ``start`` or else
    ``config``'s own motors (evaluated as it is and kept unless a candidate beats it, so the
    fit is never worse than its start)."""
    import cma  # type: ignore[import-untyped]

    x0 = _encode(config if start is None else with_params(config, start))
    es = cma.CMAEvolutionStrategy(
        x0,
        0.25,
        {
            "bounds": [0.0, 1.0],
            "popsize": options.popsize,
            "seed": options.seed + 1,  # (cma takes 0 for "from the clock")
            "maxiter": options.generations,
            "verbose": -9,
        },
    )
    best, best_loss, evaluations = list(x0), math.inf, 0
    with _pool(options.jobs) as pool:
        # the start itself, as it is: CMA-ES's bound handling moves an injected point that
        # lies near a bound (a fold's delay of a few ms), so its own evaluation of it may not
        # be the start's
        (best_loss,) = _losses(config, rides, [x0], options, pool)
        evaluations += 1
        es.inject([x0], force=True)
        while not es.stop():
            candidates = es.ask()
            losses = _losses(config, rides, candidates, options, pool)
            es.tell(candidates, losses)
            evaluations += len(candidates)
            k = int(np.argmin(losses))
            if losses[k] < best_loss:
                best, best_loss = list(candidates[k]), float(losses[k])
            say(
                f"calibrate: generation {es.countiter}/{options.generations}, "
                f"best loss {best_loss:.3f}"
            )
    values = decode(best)
    stds = {}
    for p, u, s in zip(PARAMS, best, es.result.stds):
        stds[p.name] = abs(p.value(min(1.0, u + s)) - p.value(max(0.0, u - s))) / 2.0
    return Fit(values, stds, best_loss, evaluations)


@contextlib.contextmanager
def _pool(jobs: int) -> Iterator[Any]:
    """``jobs`` worker processes, closed and joined on leaving (None for one job: here)."""
    if jobs <= 1:
        yield None
        return
    import multiprocessing

    pool = multiprocessing.get_context("fork").Pool(jobs)
    try:
        yield pool
    finally:
        pool.close()
        pool.join()


def _encode(config: AgvConfig, params: Sequence[Param] = PARAMS) -> List[float]:
    """``config``'s own motor values in [0, 1] (the fit's start)."""
    robot = config.sim.robot
    out = []
    for p in params:
        motor = robot.left_motor if p.motor in ("left_motor", "both") else robot.right_motor
        v = float(getattr(robot if p.motor == "robot" else motor, p.field))
        if p.field == "coast_time_constant_s":
            v = motor.coast_lag_s  # (0: the driven lag)
        v = p.high if (v == 0 and p.zero_is_high) else min(max(v, p.low), p.high)
        if p.log:
            out.append(math.log(v / p.low) / math.log(p.high / p.low))
        else:
            out.append((v - p.low) / (p.high - p.low))
    return out


def folds_of(n: int, folds: int, seed: int) -> List[np.ndarray]:
    """Ride indices of each fold (a seeded permutation dealt round-robin)."""
    if not 2 <= folds <= n:
        raise DockingError(f"--folds {folds}: must be between 2 and the number of rides ({n})")
    order = np.random.default_rng(seed).permutation(n)
    return [np.sort(order[k::folds]) for k in range(folds)]


def cross_validate(
    config: AgvConfig,
    rides: Sequence[Ride],
    folds: int,
    options: FitOptions,
    score_repeats: int,
    say: Callable[[str], None] = lambda _: None,
    logs: Sequence[WheelLog] = (),
) -> Dict[str, Any]:
    """Each fold scored by the motors fitted on the others (module doc): with the nominal
    fitted motors, and again with each trial's motors drawn with the spread of the folds'
    fits (``with_spread``; that spread is seen on every fold, so a little optimistic). Each
    fit's ``wheel_trajectory_rms_rad_s``: its motors driven by the script's commands on its
    training rides' ``logs`` (pipeline.script_commands.open_loop_rms)."""
    held_out = folds_of(len(rides), folds, options.seed)
    fits = []
    for k, held in enumerate(held_out):
        train = _training(rides, held)
        say(f"calibrate: fold {k + 1}/{folds}: fit on {len(train)} rides, score {len(held)}")
        train_logs = _logs_of(logs, train)
        fitted = fit(config, train, options, say, fold_start(config, train_logs))
        fits.append({"fold": k + 1, "held_out": [rides[i].name for i in held], **fitted.values})
        robot = with_params(config, fitted.values).sim.robot
        fits[-1]["wheel_trajectory_rms_rad_s"] = _rms_or_none(robot, train_logs)
    spread = motor_spread_of(fits)
    summary = _score_folds(config, rides, held_out, fits, {}, score_repeats, options.seed)
    summary["with_spread"] = _score_folds(
        config, rides, held_out, fits, spread, score_repeats, options.seed
    )
    summary["with_spread"]["motor_spread"] = spread
    summary["fits"] = fits
    return summary


def fold_start(config: AgvConfig, logs: Sequence[WheelLog]) -> Optional[Dict[str, float]]:
    """Where a fold's fit starts: the motors its training rides' wheel logs identify
    (``identify``: the motors alone, from their commands), with the config's speed noise or
    SPEED_NOISE_START; None (``config``'s own motors) where none of them logs its wheels."""
    if not logs:
        return None
    found = identify(config, logs).values
    noise = config.sim.robot.speed_noise_rad_s or SPEED_NOISE_START
    return {**found, "speed_noise": noise}


def _rms_or_none(robot: Any, logs: Sequence[WheelLog]) -> Optional[float]:
    """open_loop_rms, None without logs (the report's JSON)."""
    rms = open_loop_rms(robot, logs)
    return round(rms, 4) if math.isfinite(rms) else None


def _training(rides: Sequence[Ride], held: np.ndarray) -> List[Ride]:
    """The rides outside the fold ``held`` (its training rides)."""
    out = set(held.tolist())
    return [r for i, r in enumerate(rides) if i not in out]


def _score_folds(
    config: AgvConfig,
    rides: Sequence[Ride],
    held_out: Sequence[np.ndarray],
    fits: Sequence[Dict[str, Any]],
    spread: Dict[str, Any],
    score_repeats: int,
    seed: int,
) -> Dict[str, Any]:
    """Each fold's rides scored by its fit (``spread``: drawn motors; empty: nominal)."""
    band = config.controller(CONTROLLER).stop.legacy_band_fraction
    per_ride: List[Dict[str, Any]] = []
    predictions = np.full(len(rides), np.nan)
    means = np.full(len(rides), np.nan)
    for held, fitted in zip(held_out, fits):
        test = [rides[i] for i in held]
        train = _training(rides, held)
        scoring = with_params(config, fitted)
        if spread:
            scoring = with_spread(scoring, spread)
        sim = simulate(scoring, test, score_repeats, seed)
        scored = score(test, sim.results, score_repeats, band)
        per_ride += scored["per_ride"]
        mean = float(np.mean([r.docking_distance_mm for r in train]))
        for i, row in zip(held, scored["per_ride"]):
            p50 = row["docking_distance_mm"]["p50"]
            predictions[i] = np.nan if p50 is None else p50
            means[i] = mean
    return _cv_summary(rides, per_ride, predictions, means)


def _cv_summary(
    rides: Sequence[Ride],
    per_ride: List[Dict[str, Any]],
    predictions: np.ndarray,
    means: np.ndarray,
) -> Dict[str, Any]:
    by_name = {row["ride"]: row for row in per_ride}
    rows = [by_name[r.name] for r in rides]
    real = np.array([r.docking_distance_mm for r in rides])

    times = np.array([_p50(row["docking_time_s"]) for row in rows])
    motion = np.array([r.motion_time_s for r in rides])
    finals = np.array([_p50(row["final_distance_mm"]) for row in rows])
    real_finals = np.array([r.final_distance_mm for r in rides])
    mae_sim, mae_mean = mae(predictions, real), mae(means, real)
    return {
        "docking_distance_mae_mm": mae_sim,
        "mean_predictor_mae_mm": mae_mean,
        "ratio": None if not (mae_sim and mae_mean) else mae_sim / mae_mean,
        "docking_time_mae_s": mae(times, motion),
        "final_distance_mae_mm": mae(finals, real_finals),
        "overshoot_share": {
            "real": float(np.mean([row["real_overshoot"] for row in rows])),
            "sim": float(np.mean([row["overshoot_share"] for row in rows])),
        },
        "coverage_90": float(np.mean([row["covered"] for row in rows])),
        "per_ride": rows,
    }


def _p50(q: Dict[str, Any]) -> float:
    return math.nan if q["p50"] is None else float(q["p50"])


def profile_text(
    config: AgvConfig,
    fitted: Fit,
    provenance: Dict[str, Any],
    spread: Dict[str, float],
    motor_spread: Dict[str, Any],
) -> str:
    """The robot profile: a --config override of sim.robot's motors (``fitted`` on
    ``config``) and their trial-to-trial spread, and of the default controller tuned for those
    motors (pipeline/tune.py), provenance on top."""
    from pipeline.tune import noted_controller

    robot = _profile_robot(config, _rounded(fitted.values), PARAMS, motor_spread)
    header = [
        "# Robot profile fitted by agv-sim calibrate (pipeline/calibrate.py); use it with",
        "# --config (agv-sim, the nodes' ~config). Provenance:",
        *[f"#   {k}: {json.dumps(v)}" for k, v in provenance.items()],
        "# Uncertainty of each value (CMA-ES's standard deviation at the end; spread of the",
        "# cross-validation folds' fits):",
        *[
            f"#   {p.name}: {fitted.values[p.name]:.4g} +- {fitted.stds[p.name]:.2g}"
            + (f" (folds: +- {spread[p.name]:.2g})" if p.name in spread else "")
            for p in PARAMS
        ],
        "# motor_spread: each trial (with noise on) draws its motors with the folds' spread",
        "# (nodes/sim/robot.py MotorSpread; modes: one per fold, its fit's deviation from the",
        "# folds' mean over sqrt(folds - 1) in [left log gain, right log gain, left dead zone",
        "# PWM, right dead zone PWM, log lag]): agv-sim run/compare --repeats then give each",
        "# start a range that holds that uncertainty too.",
        *noted_controller(robot, sensor=config.sim.pololu).note,
    ]
    return "\n".join(header) + "\n" + _profile_body(config, fitted.values, PARAMS, motor_spread)


def _profile_body(
    config: AgvConfig,
    values: Dict[str, float],
    params: Sequence[Param],
    motor_spread: Optional[Dict[str, Any]] = None,
) -> str:
    """A profile's YAML: sim.robot's motors set by ``values`` (of ``params``; on ``config``)
    and their spread, and the default controller tuned for them as written (pipeline/tune.py:
    tuning the profile again changes nothing)."""
    import yaml

    from pipeline.tune import tuned_controller

    values = _rounded(values)
    fields = robot_fields(values, params)
    robot: Dict[str, Any] = dict(fields.pop("robot"))
    for motor, motor_values in fields.items():
        robot[motor] = dict(motor_values)
    if motor_spread:
        robot["motor_spread"] = dict(motor_spread)
    sensor = config.sim.pololu
    tuned = tuned_controller(_profile_robot(config, values, params, motor_spread), sensor=sensor)
    sim: Dict[str, Any] = {"robot": robot}
    if sensor.misreads:
        sim["pololu"] = {"gain": list(sensor.gain), "offset_mm": list(sensor.offset_mm)}
    return yaml.safe_dump(merge({"sim": sim}, tuned), sort_keys=True)  # (tuned: sim too)


def tof_provenance(config: AgvConfig, tof: Optional[Dict[str, Any]]) -> str:
    """Where a profile's side ToF errors came from, in a line."""
    sensor = config.sim.pololu
    if tof is not None:
        return f"the scanner on {len(tof['rides'])} rides (gain {list(sensor.gain)})"
    if sensor.misreads:
        return f"the start config (gain {list(sensor.gain)}, offset_mm {list(sensor.offset_mm)})"
    return "none (exact ToF sensors)"


def _rounded(values: Dict[str, float]) -> Dict[str, float]:
    """The values as a profile writes them."""
    return {k: round(v, 6) for k, v in values.items()}


def _profile_robot(
    config: AgvConfig,
    values: Dict[str, float],
    params: Sequence[Param],
    motor_spread: Optional[Dict[str, Any]],
) -> RobotConfig:
    """The robot a profile of ``values`` (and ``motor_spread``) describes on ``config``: what
    its tune reads (the dead zones' and lags' spread too)."""
    fitted_config = with_params(config, values, params)
    if motor_spread:
        fitted_config = with_spread(fitted_config, motor_spread)
    return fitted_config.sim.robot


def identified_motors(
    config: AgvConfig,
    rides: Sequence[Ride],
    logs: Sequence[WheelLog],
    speed_noise: bool = True,
    say: Callable[[str], None] = lambda line: None,
) -> Tuple[Identified, Dict[str, float], Optional[Dict[str, Any]]]:
    """The motors ``logs`` (the wheel logs of ``rides``) identify, the values with their
    speed noise (``speed_noise``: matched open loop, then in closed loop on ``rides``; else
    0), and that measure (None without it)."""
    identified = identify(config, logs, say)
    found = identified.values
    robot = with_params(config, found, IDENTIFY_PARAMS).sim.robot
    scatter = None
    if speed_noise:
        say("identify: the speed noise that scatters the robot's turn as its wheels did")
        scatter = matching_speed_noise(replace(robot, speed_noise_rad_s=0.0), logs)
        if scatter is not None:
            say("identify: ... and in closed loop, replaying the rides as the script ran")
            motors = with_params(config, found, IDENTIFY_PARAMS)
            replayed = replayed_speed_noise(motors, rides, logs, scatter["speed_noise_rad_s"])
            scatter = replayed or scatter
    noise = 0.0 if scatter is None else scatter["speed_noise_rad_s"]  # (0: the motors alone)
    return identified, {**found, "speed_noise": noise}, scatter


def cross_validate_identify(
    config: AgvConfig,
    rides: Sequence[Ride],
    logs: Sequence[WheelLog],
    folds: int,
    score_repeats: int,
    seed: int,
    speed_noise: bool = True,
    say: Callable[[str], None] = lambda line: None,
) -> Dict[str, Any]:
    """``identify_profile``'s motors cross-validated by ride as ``cross_validate`` does it
    (the same folds): each fold's motors (and speed noise) identified from its training rides'
    wheel logs alone, its held-out rides replayed with them ``score_repeats`` times; again
    with each trial's motors drawn with the spread of the folds' fits (``with_spread``).
    ``rides`` in campaign order."""
    held_out = folds_of(len(rides), folds, seed)
    fits = []
    for k, held in enumerate(held_out):
        train = _training(rides, held)
        train_logs = _logs_of(logs, train)
        if not train_logs:
            raise DockingError(
                f"identify --folds {folds}: fold {k + 1}'s training rides log no wheel speeds"
            )
        say(
            f"identify: fold {k + 1}/{folds}: the motors of {len(train_logs)} wheel logs, "
            f"score {len(held)} rides"
        )
        _, found, _ = identified_motors(config, train, train_logs, speed_noise)
        fits.append({"fold": k + 1, "held_out": [rides[i].name for i in held], **found})
    values = [{p.name: f[p.name] for p in PARAMS} for f in fits]
    spread = motor_spread_of(values)
    summary = _score_folds(config, rides, held_out, values, {}, score_repeats, seed)
    summary["with_spread"] = _score_folds(
        config, rides, held_out, values, spread, score_repeats, seed
    )
    summary["fits"] = fits
    return summary


def identify_profile(
    config: AgvConfig,
    rides: Sequence[Ride],
    out: Path,
    force: bool = False,
    say: Callable[[str], None] = lambda line: print(line, file=sys.stderr, flush=True),
    speed_noise: bool = True,
    folds: int = 0,
    score_repeats: int = 20,
    seed: int = 0,
) -> Dict[str, Any]:
    """``agv-sim identify``: write ``out``, a robot profile of the motors that ``identify``
    finds in the rides' wheel logs (the motors alone, open loop, from ``config``'s), with
    the speed noise whose scatter turns them as far as the rides' wheels turn beyond them
    (pipeline.wheel_turns.matching_speed_noise open loop, then measured in closed loop as
    the script ran: pipeline.closed_loop_noise.replayed_speed_noise; ``speed_noise`` False:
    none, the motors alone) and the default controller tuned for them; returns what it
    wrote (values and misses). With ``folds`` (>= 2) it first cross-validates them by ride
    (``cross_validate_identify``, ``score_repeats`` replays per held-out ride, ``seed``)."""
    from pipeline.tune import noted_controller

    out = Path(out)
    refuse_existing(out, force)
    logs = wheel_logs(in_campaign_order(rides), config)
    if not logs:
        raise DockingError(
            "identify needs rides that log their wheel speeds and the angle the script used "
            "(rides_500_2-style logs); none of the given rides does"
        )
    started = time.time()
    rides = in_campaign_order(rides)
    cv = None
    if folds:
        cv = cross_validate_identify(
            config, rides, logs, folds, score_repeats, seed, speed_noise, say
        )
    say(f"identify: least squares on the wheel speeds of {len(logs)} rides")
    identified, found, scatter = identified_motors(config, rides, logs, speed_noise, say)
    robot = with_params(config, found, IDENTIFY_PARAMS).sim.robot
    params = IDENTIFY_PARAMS + (SPEED_NOISE,)
    sensor = config.sim.pololu
    result = {
        "values": found,
        "standard_errors": identified.standard_errors,
        "starts": identified.starts,
        "wheel_trajectory_rms_rad_s": _rms_or_none(robot, logs),
        "start_rms_rad_s": _rms_or_none(config.sim.robot, logs),
        "speed_noise": scatter,
        "cross_validation": cv,
        "wall_s": round(time.time() - started, 1),
    }
    provenance = {
        "commit": git_commit(),
        "made": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "rides": [log.name for log in logs],
        "evaluations": IDENTIFY_EVALUATIONS,
        "starts": [[t["actuation_delay_s"], t["time_constant_s"]] for t in identified.starts],
        "wheel_trajectory_rms_rad_s": result["wheel_trajectory_rms_rad_s"],
        "start_rms_rad_s": result["start_rms_rad_s"],
    }
    header = [
        "# Robot profile identified by agv-sim identify (pipeline/calibrate.py): the motors",
        "# that, driven open loop by the PWM the legacy script sent (rebuilt from each log,",
        "# pipeline/script_commands.py), follow the logged wheel speeds best (least squares);",
        "# the motors alone, not the closed loop (no motor_spread). Use it with --config.",
        "# Provenance:",
        *[f"#   {k}: {json.dumps(v)}" for k, v in provenance.items()],
        "# Each value's standard error (least squares, local, the residuals' correlation from",
        "# row to row allowed for; pipeline/calibrate.py standard_errors):",
        *[
            f"#   {p.name}: {found[p.name]:.4g} +- "
            + (
                "(at its bound, or not determined)"
                if identified.standard_errors[p.name] is None
                else f"{identified.standard_errors[p.name]:.2g}"
            )
            for p in IDENTIFY_PARAMS
        ],
        *_speed_noise_note(scatter),
        *_cross_validation_note(cv),
        *noted_controller(_profile_robot(config, found, params, None), sensor=sensor).note,
    ]
    body = _profile_body(config, found, params)
    write_text(out, "\n".join(header) + "\n" + body)
    return result


def _cross_validation_note(cv: Optional[Dict[str, Any]]) -> List[str]:
    """The identified profile's header lines on its cross-validation (none without one)."""
    if cv is None:
        return []

    def line(scores: Dict[str, Any], what: str) -> List[str]:
        ratio = scores["ratio"]
        text = (
            f"{what}: docking distance MAE {scores['docking_distance_mae_mm']:.0f} mm"
            f" ({ratio:.2f} x the training folds' mean predictor), time MAE"
            f" {scores['docking_time_mae_s']:.1f} s, final distance MAE"
            f" {scores['final_distance_mae_mm']:.1f} mm, overshoot"
            f" {100 * scores['overshoot_share']['sim']:.0f} % (real"
            f" {100 * scores['overshoot_share']['real']:.0f} %), 90 % interval covers"
            f" {100 * scores['coverage_90']:.0f} %"
        )
        return textwrap.wrap(text, 92, initial_indent="#   ", subsequent_indent="#     ")

    return [
        f"# Cross-validated by ride ({len(cv['fits'])} folds, each fold's motors identified"
        " from its training rides' wheel logs):",
        *line(cv, "its motors"),
        *line(cv["with_spread"], "drawn with the folds' spread"),
    ]


def _speed_noise_note(scatter: Optional[Dict[str, Any]]) -> List[str]:
    """The identified profile's header lines on its speed noise."""
    if scatter is None:
        return ["# speed_noise_rad_s: 0 (the motors alone, no scatter)"]
    lines = [
        f"# speed_noise_rad_s: measured (pipeline/wheel_turns.py): over {scatter['window_s']:g} s"
        " of motion the rides' wheels",
        f"# turn the robot {scatter['real_unexplained_rad']:.4f} rad (sd) beyond what these"
        " motors predict from the",
    ]
    if "replayed_unexplained_rad" not in scatter:
        return lines + [
            f"# commands; a speed noise of {scatter['speed_noise_rad_s']:g} rad/s scatters it as"
            f" far ({scatter['seeds']} seeds)."
        ]
    return lines + [
        f"# commands (turn gain {scatter['real_turn_gain']:g}); replayed as the script ran"
        " (pipeline/closed_loop_noise.py,",
        f"# {scatter['repeats']} replays per ride) with a speed noise of"
        f" {scatter['speed_noise_rad_s']:g} rad/s they leave",
        f"# {scatter['replayed_unexplained_rad']:.4f} rad unexplained (turn gain"
        f" {scatter['replayed_turn_gain']:g}; open loop the match was"
        f" {scatter['open_loop_rad_s']:g} rad/s).",
    ]


def calibrate(
    config: AgvConfig,
    rides: Sequence[Ride],
    out: Path,
    options: FitOptions,
    folds: int,
    score_repeats: int,
    force: bool = False,
    say: Callable[[str], None] = lambda line: print(line, file=sys.stderr, flush=True),
    tof_errors: str = "scanner",
) -> Dict[str, Any]:
    """Cross-validate, fit on every ride, write ``out`` and its report; the report.
    ``tof_errors``: "scanner", the side ToF pair's errors measured against the laser scans
    of the rides that have them (pipeline.rides scanner_tof_errors) are the profile's and
    the fit's (none there: the config's); "config": the config's."""
    out = Path(out)
    report_path = out.with_name(out.stem + ".report.json")
    figures_path = out.with_name(out.stem + ".report")
    if not force and any(p.exists() for p in (out, report_path, figures_path)):
        raise DockingError(
            f"-o {out}: exists (or its report or figures); pass --force to replace it"
        )
    if len(rides) < 2:
        raise DockingError("calibrate needs at least 2 usable rides")
    rides = in_campaign_order(rides)
    started = time.time()
    tof = scanner_tof_errors(rides) if tof_errors == "scanner" else None
    if tof is not None:
        config = with_tof_errors(config, tof)
        say(
            f"calibrate: the side ToF pair against the scanner ({len(tof['rides'])} rides): reads "
            f"{tof['gain'][0]:.4f} / {tof['gain'][1]:.4f} x the range (front / rear)"
        )
    logs = wheel_logs(rides, config)
    cv = cross_validate(config, rides, folds, options, score_repeats, say, logs)
    start, started_from = best_start(config, rides, cv["fits"], options)
    say(
        f"calibrate: final fit on all {len(rides)} rides, from fold {started_from['fold']}'s "
        f"fit, the folds' best on them (loss {started_from['loss']:.3f})"
    )
    fitted = fit(config, rides, options, say, start)
    spread = {
        p.name: float(np.std([f[p.name] for f in cv["fits"]], ddof=1))
        for p in PARAMS
        if len(cv["fits"]) > 1
    }
    motor_spread = cv["with_spread"]["motor_spread"]
    provenance = {
        "commit": git_commit(),
        "made": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "rides": [r.name for r in rides],
        "controller": CONTROLLER,
        "generations": options.generations,
        "popsize": options.popsize,
        "repeats": options.repeats,
        "seed": options.seed,
        "loss": round(fitted.loss, 4),
        "started_from": started_from,
        "tof_errors": tof_provenance(config, tof),
    }
    report = {
        "profile": str(out),
        "provenance": provenance,
        "values": fitted.values,
        "stds": fitted.stds,
        "fold_spread": spread,
        "motor_spread": motor_spread,
        "cross_validation": cv,
        "tof_errors": tof,
        "wall_s": round(time.time() - started, 1),
    }
    fitted_config = with_params(config, fitted.values)
    report["wheel_trajectory_rms_rad_s"] = _rms_or_none(fitted_config.sim.robot, logs)
    report["wheel_turns"] = wheel_turns(fitted_config.sim.robot, logs)
    if logs:
        say(f"calibrate: the motors the script's commands alone identify ({len(logs)} rides)")
        identified = identify(config, logs)
        robot = with_params(config, identified.values, IDENTIFY_PARAMS).sim.robot
        report["identified"] = {
            **identified.values,
            "standard_errors": identified.standard_errors,
            "starts": identified.starts,
            "wheel_trajectory_rms_rad_s": _rms_or_none(robot, logs),
        }
    say(f"calibrate: the profile's replays ({score_repeats} per ride) and the report's figures")
    report["in_sample"], report["figures"] = _replays(
        with_spread(fitted_config, motor_spread) if motor_spread else fitted_config,
        rides,
        cv,
        score_repeats,
        options.seed,
        figures_path,
        logs,
    )
    write_text(out, profile_text(config, fitted, provenance, spread, motor_spread))
    write_text(report_path, json.dumps(report, indent=2))
    return report


def _replays(
    profile: AgvConfig,
    rides: Sequence[Ride],
    cv: Dict[str, Any],
    repeats: int,
    seed: int,
    folder: Path,
    logs: Sequence[WheelLog] = (),
) -> Tuple[Dict[str, Any], List[str]]:
    """Every ride replayed ``repeats`` times under the profile as written: its in-sample
    scores (pipeline.rides.score, per-ride rows left out), and the report's figures in
    ``folder`` (their paths)."""
    band = profile.controller(CONTROLLER).stop.legacy_band_fraction
    parts: List[Traces] = []
    sim = simulate(profile, rides, repeats, seed, parts)
    scores = score(rides, sim.results, repeats, band)
    with staged_folder(folder) as tmp:
        names = write_figures(
            rides, sim.results, merge_traces(parts), repeats, cv, band, tmp, profile.sim.robot, logs
        )
    in_sample = {k: v for k, v in scores.items() if k != "per_ride"}
    return in_sample, [str(folder / name) for name in names]
