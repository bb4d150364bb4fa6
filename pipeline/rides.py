"""``agv-sim compare RIDES...``: the simulator against real rides.

Each ride's start (distance from the wall and angle from its first valid readings, base speed,
distance setpoint: the legacy log's, as ``agv-dataset import-legacy`` reads it) runs
``repeats`` times with its own noise seeds, under a config (``--config``, e.g. a robot
profile) and a controller preset (``legacy``: what drove the rides). The score is what a
calibrated simulator must show (issue 14): per ride the simulated docking distance's median
and 5-95 % range beside the real one; over the rides

- docking distance: MAE of the simulated median, MAE of the mean predictor (each ride
  predicted by the mean of the others: what the simulator must beat), their ratio, Pearson r;
- docking time: MAE against the ride's logged motion (first valid row to the last; the
  log's ``Full Time`` also counts the script's pause before the first row);
- final distance: MAE (simulated: the true axle distance at the end; real: the last logged
  distance);
- overshoot share: rides whose side distance went past the setpoint, on the far side from
  the start, by more than the legacy stop band (10 % of the setpoint); simulated: the share
  of all repeats;
- coverage: the share of rides whose real docking distance lies in the simulated 5-95 %.

The docking distance of a ride is the log's ``Full Distance``: typed in by the operator, a few
rides read 1.2-1.3 x the wheel odometry; it is what the dataset calls the docking distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from nodes.common.errors import DockingError
from nodes.control.geometry import distance_at_angle, get_angle, sensor_ranges
from nodes.sim.engine import Progress, TrialResults
from nodes.sim.settings import AgvConfig
from nodes.sim.trials import TrialSet, trial_seeds
from nodes.simrun.sweep import RecordOptions, concat_results, run_sweep

# the times (s after the first valid row) at which a ride's distance and angle are compared
TRACK_TIMES_S = tuple(0.5 * k for k in range(1, 11))
START_WINDOW_S = 1.5  # the start's peak wheel speed: within this much of the start
MOVING_RAD_S = 0.5  # the wheels "move" from this mean speed on
CRUISE_S = (2.0, 6.0)  # the mean wheel speed over the base speed: in this window


@dataclass(frozen=True)
class Ride:
    """What a real ride's log says about its start and its end."""

    name: str  # folder/file stem, unique across the rides given
    distance_mm: float  # from the wall at the start (first valid readings)
    angle_rad: float
    base_speed_rad_s: float
    setpoint_mm: float
    docking_distance_mm: float  # Full Distance
    motion_time_s: float  # first valid row to the last
    final_distance_mm: float  # the last valid logged distance
    overshoot_mm: float  # past the setpoint, on the far side from the start (see module doc)
    # the wheels (ride_features; NaN for a log without wheel speeds): the start's peak and the
    # cruise ratio of each wheel (left, right), the time the wheels' mean first moves
    start_peak_rad_s: Tuple[float, float] = (math.nan, math.nan)
    moving_s: float = math.nan
    cruise_ratio: Tuple[float, float] = (math.nan, math.nan)
    # the wheels' cycle over CRUISE_S (cruise_spread; NaN without wheel speeds): each wheel's
    # standard deviation and that of the right less the left (the turn the wheel loops make)
    cruise_sd_rad_s: Tuple[float, float] = (math.nan, math.nan)
    turn_sd_rad_s: float = math.nan
    # the script's pause before its first logged step (Full Time less the logged span)
    start_pause_s: float = 0.0
    # the script's loop rate: logged rows (one per loop iteration) over the logged span
    loop_rate_hz: float = math.nan
    # its loop's step lengths [s]: LOOP_STEP_QUANTILES quantiles of the times between its
    # logged rows (``loop_steps_s``; empty: too few rows)
    loop_steps_s: Tuple[float, ...] = ()
    # the script's distance gain (``distance_gain``: angle setpoint per mm of distance error;
    # NaN: the log does not show it)
    distance_gain: float = math.nan
    # the share of its rows (from the first valid one) whose side readings were not valid
    # (``dropout_share``; NaN: no rows)
    dropout_share: float = math.nan
    # the logged distance and angle at TRACK_TIMES_S (``track``; NaN past the log's end)
    track_distance_mm: Tuple[float, ...] = ()
    track_angle_rad: Tuple[float, ...] = ()
    source: str = ""  # the log it was read from

    @property
    def campaign(self) -> str:
        return self.name.rsplit("/", 1)[0]


def overshoot_mm(distance_mm: np.ndarray, setpoint_mm: float, start_mm: float) -> float:
    """How far ``distance_mm`` (a trace) went past ``setpoint_mm`` on the far side from
    ``start_mm``; <= 0 when it never crossed."""
    trace = distance_mm[np.isfinite(distance_mm)]
    if not len(trace):
        return math.nan
    side = np.sign(start_mm - setpoint_mm)
    return float(np.max(side * (setpoint_mm - trace)))


def ride_features(
    time_s: np.ndarray, left: np.ndarray, right: np.ndarray, base_speed: float
) -> Tuple[Tuple[float, float], float, Tuple[float, float]]:
    """A logged ride's wheels: each wheel's (left, right) peak speed in the first
    START_WINDOW_S, the time their mean first exceeds MOVING_RAD_S, each wheel's mean speed
    over CRUISE_S divided by the base speed; NaN without wheel speeds. Per wheel, because the
    wheels' mean cannot tell a robot with matched motors from one whose left motor runs at
    twice the right's (the legacy wheel PIDs' offsets floor each wheel's own speed)."""
    wheels = np.stack([np.asarray(left, dtype=float), np.asarray(right, dtype=float)], axis=1)
    time_s = np.asarray(time_s, dtype=float)
    ok = np.isfinite(wheels).all(axis=1) & np.isfinite(time_s) & (time_s >= 0)
    t, v = time_s[ok], wheels[ok]
    nan2 = (math.nan, math.nan)
    if not len(v):
        return nan2, math.nan, nan2
    start = v[t <= START_WINDOW_S]
    peak = _pair(start.max(axis=0)) if len(start) else nan2
    moving = t[v.mean(axis=1) > MOVING_RAD_S]
    cruise = v[(t >= CRUISE_S[0]) & (t <= CRUISE_S[1])]
    ratio = _pair(cruise.mean(axis=0) / base_speed) if len(cruise) else nan2
    return peak, float(moving[0]) if len(moving) else math.nan, ratio


def cruise_spread(
    time_s: np.ndarray, left: np.ndarray, right: np.ndarray
) -> Tuple[Tuple[float, float], float]:
    """How the wheels cycle in steady motion: over CRUISE_S each wheel's (left, right)
    standard deviation, and that of the right wheel's speed less the left's (what turns the
    robot whatever its controller asked; the legacy wheel loops saw-tooth, each on its own);
    NaN without wheel speeds there."""
    wheels = np.stack([np.asarray(left, dtype=float), np.asarray(right, dtype=float)], axis=1)
    t = np.asarray(time_s, dtype=float)
    ok = np.isfinite(wheels).all(axis=1) & (t >= CRUISE_S[0]) & (t <= CRUISE_S[1])
    if ok.sum() < 2:
        return (math.nan, math.nan), math.nan
    v = wheels[ok]
    return _pair(v.std(axis=0)), float(np.std(v[:, 1] - v[:, 0]))


def _pair(values: np.ndarray) -> Tuple[float, float]:
    return float(values[0]), float(values[1])


def ride_files(paths: Sequence[Path]) -> List[Path]:
    """The ride logs named: files as given, folders' ``*.csv`` (sorted)."""
    files: List[Path] = []
    for path in paths:
        path = Path(path)
        if path.is_dir():
            found = sorted(path.glob("*.csv"))
            if not found:
                raise DockingError(f"{path}: no ride logs (*.csv) in this folder")
            files += found
        elif path.is_file():
            files.append(path)
        else:
            raise DockingError(f"{path}: no such file or folder")
    return files


def load_rides(paths: Sequence[Path]) -> Tuple[List[Ride], List[str]]:
    """The rides in ``paths`` and, for each log that is no usable ride, its reason."""
    from dataset.errors import DatasetError
    from dataset.legacy import read_ride

    rides: List[Ride] = []
    skipped: List[str] = []
    for path in ride_files(paths):
        try:
            data = read_ride(path)
        except DatasetError as err:
            skipped.append(f"{path}: {err}")
            continue
        row, steps = data.trial, data.steps
        distance = np.asarray(steps.get("distance_mm", np.zeros(0)), dtype=float)
        valid = distance[np.isfinite(distance)]
        time_s = np.asarray(steps["time_s"], dtype=float)
        rides.append(
            Ride(
                name=f"{path.parent.name}/{path.stem}",
                distance_mm=float(row.distance_from_wall),
                angle_rad=float(row.rotation_angle),
                base_speed_rad_s=float(row.base_speed),
                setpoint_mm=float(row.distance_setpoint),
                docking_distance_mm=float(row.docking_distance),
                motion_time_s=float(np.nanmax(time_s)),
                final_distance_mm=float(valid[-1]) if len(valid) else math.nan,
                overshoot_mm=overshoot_mm(distance, row.distance_setpoint, row.distance_from_wall),
                **_wheel_features(steps, float(row.base_speed)),
                start_pause_s=max(0.0, float(row.docking_time) - float(np.nanmax(time_s))),
                loop_rate_hz=loop_rate_hz(time_s),
                loop_steps_s=loop_steps_s(time_s),
                distance_gain=distance_gain(steps),
                dropout_share=dropout_share(steps["front_mm"], steps["rear_mm"]),
                track_distance_mm=track(time_s, distance),
                track_angle_rad=track(time_s, steps.get("angle_rad", np.zeros(0))),
                source=str(path),
            )
        )
    names = [r.name for r in rides]
    if len(set(names)) != len(names):
        raise DockingError("two rides share a folder and file name; name each ride once")
    return rides, skipped


GAIN_MIN_ERROR_MM = 20.0  # distance_gain: rows this far from the setpoint and more
GAIN_MIN_ROWS = 10


def distance_gain(steps: Dict[str, np.ndarray]) -> float:
    """The script's distance gain as its log shows it: the median over rows of the logged
    angle setpoint over the distance error (distance less its setpoint), on rows at least
    GAIN_MIN_ERROR_MM from the setpoint whose angle setpoint is neither 0 (the script zeroes
    it in the stop band) nor at its limit (the largest magnitude logged); NaN with fewer than
    GAIN_MIN_ROWS such rows. The legacy distance PID is proportional (the two shared
    campaigns: 0.001 and 0.002 rad/mm), so the ratio is its kp."""
    names = ("angle_setpoint_rad", "distance_mm", "distance_setpoint_mm")
    if not all(name in steps for name in names):
        return math.nan
    sp, d, target = (np.asarray(steps[name], dtype=float) for name in names)
    error = d - target
    ok = np.isfinite(sp) & np.isfinite(error) & (np.abs(error) >= GAIN_MIN_ERROR_MM)
    if not ok.any():
        return math.nan
    limit = float(np.max(np.abs(sp[ok])))
    ok &= (sp != 0.0) & (np.abs(sp) < 0.99 * limit)
    if ok.sum() < GAIN_MIN_ROWS:
        return math.nan
    return float(np.median(sp[ok] / error[ok]))


def track(time_s: np.ndarray, values: np.ndarray) -> Tuple[float, ...]:
    """``values`` at TRACK_TIMES_S: at each time the last finite value logged at or before
    it; NaN before the first finite value, past the log's last row, or for a log without
    the column."""
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(values, dtype=float)
    if len(v) != len(t):
        return tuple(math.nan for _ in TRACK_TIMES_S)
    ok = np.isfinite(t) & np.isfinite(v)
    t, v = t[ok], v[ok]
    out = []
    for at in TRACK_TIMES_S:
        k = int(np.searchsorted(t, at, side="right")) - 1
        out.append(float(v[k]) if k >= 0 and len(t) and at <= t[-1] else math.nan)
    return tuple(out)


def dropout_share(front_mm: np.ndarray, rear_mm: np.ndarray) -> float:
    """The share of a log's rows, from its first with both side readings valid on, where
    either is not (blank, or outside the ToF sensors' range: nodes.sim.sensors
    RangeSensorConfig's limits, which a dropout's 0 or maximum reading is); NaN without a
    valid row. The script logged a row per loop iteration, several per sensor sample, so
    the share of rows is the share of the time a reading was lost: the dropout probability
    per sample."""
    from nodes.sim.sensors import RangeSensorConfig

    limits = RangeSensorConfig()
    side = np.stack([np.asarray(front_mm, dtype=float), np.asarray(rear_mm, dtype=float)])
    with np.errstate(invalid="ignore"):
        ok = (np.isfinite(side) & (side > limits.min_range_mm) & (side < limits.max_range_mm)).all(
            axis=0
        )
    hits = np.flatnonzero(ok)
    return float(1.0 - ok[hits[0] :].mean()) if len(hits) else math.nan


def loop_rate_hz(time_s: np.ndarray) -> float:
    """A log's loop rate: its rows (one per iteration of the script's loop) over their span;
    NaN for fewer than two timed rows."""
    t = np.asarray(time_s, dtype=float)
    t = t[np.isfinite(t)]
    span = float(t.max() - t.min()) if len(t) > 1 else 0.0
    return (len(t) - 1) / span if span > 0 else math.nan


LOOP_STEP_QUANTILES = 21  # a log's step lengths: at 0, 5, ..., 100 %
LOOP_MIN_STEPS = 50  # ... from this many steps on


def loop_steps_s(time_s: np.ndarray) -> Tuple[float, ...]:
    """A log's loop step lengths [s]: LOOP_STEP_QUANTILES evenly spaced quantiles of the
    times between its timed rows (one row per iteration of the script's loop; a repeated
    stamp, no time between two rows, is not a step), to 0.1 ms (SimConfig.
    loop_step_quantiles_s); empty for fewer than LOOP_MIN_STEPS steps."""
    t = np.asarray(time_s, dtype=float)
    steps = np.diff(t[np.isfinite(t)])
    steps = steps[steps > 0]
    if len(steps) < LOOP_MIN_STEPS:
        return ()
    q = np.quantile(steps, np.linspace(0.0, 1.0, LOOP_STEP_QUANTILES))
    return tuple(max(round(float(v), 4), 1e-4) for v in q)


def _wheel_features(steps: Dict[str, np.ndarray], base_speed: float) -> Dict[str, Any]:
    if "left_speed_rad_s" not in steps or "right_speed_rad_s" not in steps:
        return {}
    peak, moving, cruise = ride_features(
        steps["time_s"], steps["left_speed_rad_s"], steps["right_speed_rad_s"], base_speed
    )
    sd, turn = cruise_spread(steps["time_s"], steps["left_speed_rad_s"], steps["right_speed_rad_s"])
    return {
        "start_peak_rad_s": peak,
        "moving_s": moving,
        "cruise_ratio": cruise,
        "cruise_sd_rad_s": sd,
        "turn_sd_rad_s": turn,
    }


# the fastest loop a replay runs: a script's busy loop (1.5-2.2 kHz in rides_new_500) runs
# at this rate, which is already fast against every sensor (15-100 Hz) and the motors' lag
MAX_REPLAY_RATE_HZ = 200.0


def replay_config(
    config: AgvConfig,
    controller: str,
    pause_s: float = 0.0,
    rate_hz: float = math.nan,
    distance_gain: float = math.nan,
    dropout_share: float = math.nan,
    loop_steps_s: Tuple[float, ...] = (),
) -> AgvConfig:
    """``config`` as a ride replay runs it. The legacy script had no fault monitor, so the
    legacy preset replays a ride without ours (a motor slower than the built-in one would
    end in tracking_fault, which no ride did); and its PIDs (simple-pid) timed their first
    step from their creation, before the script's pause (``pause_s``: the rides'), so that
    step integrates over the pause (PIDConfig.first_dt_s of the docking and wheel PIDs). Its
    loop ran as fast as it could (``rate_hz``, the rides' loop rate, up to
    MAX_REPLAY_RATE_HZ; NaN: the config's control rate), and its 5-sample median ran over
    loop iterations: 5 iterations span at most 80 ms (1.2 ToF samples at 15 Hz), so the
    median was the latest reading or the one before; the replay takes the latest
    (median_window 1). Its distance gain (``distance_gain``, the rides' ``distance_gain``;
    NaN: the preset's) is the distance PID's kp. Its ToF readings dropped as often as the
    rides' logs show (``dropout_share``, the rides'; NaN: the config's dropout probability):
    the shared rides' ~5,000 samples hold none, where the default sensor model drops 1 %
    (and the legacy preset stops its wheels on a lost reading). Its loop's steps were not
    of one length (``loop_steps_s``, the rides' ``Ride.loop_steps_s``; empty: one length):
    each step of a replay draws its own from them (SimConfig.loop_step_quantiles_s), at
    rates up to MAX_REPLAY_RATE_HZ (a busy loop's steps, far shorter, are not drawn)."""
    if controller != "legacy":
        return config
    legacy = config.legacy_controller
    distance_pid = replace(legacy.distance_pid, first_dt_s=pause_s)
    if math.isfinite(distance_gain):
        distance_pid = replace(distance_pid, kp=distance_gain)
    legacy = replace(
        legacy,
        monitor=replace(legacy.monitor, enabled=False),
        distance_pid=distance_pid,
        align_pid=replace(legacy.align_pid, first_dt_s=pause_s),
        estimator=replace(legacy.estimator, median_window=1),
    )
    wheels = config.legacy_wheels
    wheels = replace(
        wheels,
        left=replace(wheels.left, pid=replace(wheels.left.pid, first_dt_s=pause_s)),
        right=replace(wheels.right, pid=replace(wheels.right.pid, first_dt_s=pause_s)),
    )
    sim = config.sim
    if math.isfinite(rate_hz):
        sim = replace(sim, control_rate_hz=min(rate_hz, MAX_REPLAY_RATE_HZ))
    if loop_steps_s and not rate_hz > MAX_REPLAY_RATE_HZ:
        sim = replace(sim, loop_step_quantiles_s=tuple(loop_steps_s))
    if math.isfinite(dropout_share):
        sim = replace(sim, pololu=replace(sim.pololu, dropout_probability=dropout_share))
    return replace(config, sim=sim, legacy_controller=legacy, legacy_wheels=wheels)


class Campaign(NamedTuple):
    """One campaign's rides as a replay runs them (``campaigns``)."""

    trials: np.ndarray  # its trials' indices (``ride_trials`` order)
    pause_s: float
    rate_hz: float
    distance_gain: float
    dropout_share: float = math.nan
    loop_steps_s: Tuple[float, ...] = ()

    def config(self, config: AgvConfig, controller: str) -> AgvConfig:
        """``config`` as this campaign's replay runs it (``replay_config``)."""
        return replay_config(
            config,
            controller,
            self.pause_s,
            self.rate_hz,
            self.distance_gain,
            self.dropout_share,
            self.loop_steps_s,
        )


def campaigns(rides: Sequence[Ride], repeats: int) -> List[Campaign]:
    """Each campaign's trials, its pause, loop rate and distance gain (the medians of its
    rides': one script, one machine; NaN where none of its rides shows one), its ToF
    dropout share (its rides' mean) and its loop's step lengths (each quantile the median
    of its rides' that show them), campaigns in the order they come."""
    groups: Dict[str, List[int]] = {}
    for i, ride in enumerate(rides):
        groups.setdefault(ride.campaign, []).append(i)

    def median(values: List[float]) -> float:
        finite = [v for v in values if math.isfinite(v)]
        return float(np.median(finite)) if finite else math.nan

    def mean(values: List[float]) -> float:
        finite = [v for v in values if math.isfinite(v)]
        return float(np.mean(finite)) if finite else math.nan

    out = []
    for members in groups.values():
        trials = np.concatenate([np.arange(i * repeats, (i + 1) * repeats) for i in members])
        out.append(
            Campaign(
                trials,
                float(np.median([rides[i].start_pause_s for i in members])),
                median([rides[i].loop_rate_hz for i in members]),
                median([rides[i].distance_gain for i in members]),
                mean([rides[i].dropout_share for i in members]),
                _median_steps([rides[i].loop_steps_s for i in members]),
            )
        )
    return out


def _median_steps(each: List[Tuple[float, ...]]) -> Tuple[float, ...]:
    """The quantile-wise median of the rides' loop step lengths (those that show them; a
    median of non-decreasing rows does not decrease); empty where none does."""
    shown = [steps for steps in each if steps]
    if not shown or len({len(steps) for steps in shown}) != 1:
        return ()
    return tuple(round(float(v), 4) for v in np.median(np.array(shown), axis=0))


def in_campaign_order(rides: Sequence[Ride]) -> List[Ride]:
    """``rides`` with each campaign's together (stable): each campaign's trials then run as
    one consecutive chunk."""
    order = {c: k for k, c in reversed(list(enumerate(r.campaign for r in rides)))}
    return sorted(rides, key=lambda r: order[r.campaign])


SIDE_SENSORS = (2, 3)  # the front and rear side ToF sensors' indices (legacy layout)


def true_start(ride: Ride, config: AgvConfig) -> Tuple[float, float]:
    """(distance [mm], angle [rad]) of the pose whose side ToF readings, through the
    config's ToF errors (``sim.pololu`` ``gain``, ``offset_mm``), are those the ride's start
    was computed from: the log's distance and angle are the script's, from what its sensors
    read (``controllers.legacy.layout``), so a replay on sensors that misread must start where
    they would read that. Exact sensors: the log's own values."""
    sensor = config.sim.pololu
    if not sensor.misreads:
        return ride.distance_mm, ride.angle_rad
    gain = [sensor.gain[k] for k in SIDE_SENSORS]
    offset = [sensor.offset_mm[k] for k in SIDE_SENSORS]
    read = sensor_ranges(ride.distance_mm, ride.angle_rad, config.legacy_controller.layout)
    true_front, true_rear = ((v - o) / g for v, o, g in zip(read, offset, gain))
    layout = config.sim.robot.side_sensors
    angle = float(get_angle(true_rear - true_front, layout.spacing_mm))
    distance = float(distance_at_angle(true_front, np.array(angle), layout))
    return distance, angle


def with_tof_errors(config: AgvConfig, errors: Dict[str, Any]) -> AgvConfig:
    """``config`` whose side ToF sensors read with ``errors`` (dataset.laser_rides
    tof_errors: ``gain`` and ``offset_mm`` of [front, rear])."""
    sensor = config.sim.pololu
    gain, offset = list(sensor.gain), list(sensor.offset_mm)
    for k, g, o in zip(SIDE_SENSORS, errors["gain"], errors["offset_mm"]):
        gain[k], offset[k] = round(float(g), 4), round(float(o), 2)
    sensor = replace(sensor, gain=tuple(gain), offset_mm=tuple(offset))
    return replace(config, sim=replace(config.sim, pololu=sensor))


def scanner_tof_errors(rides: Sequence[Ride]) -> Optional[Dict[str, Any]]:
    """The side ToF pair's errors against the scanner (dataset.laser_rides tof_errors) over
    the rides whose log has its ``ride_N.bag`` beside it, and their names; None without one."""
    from dataset.laser_rides import tof_errors

    with_scans = [r for r in rides if r.source and Path(r.source).with_suffix(".bag").is_file()]
    if not with_scans:
        return None
    try:
        errors = tof_errors([Path(r.source) for r in with_scans])
    except ValueError:
        return None
    return {**errors, "rides": [r.name for r in with_scans]}


def ride_trials(
    rides: Sequence[Ride], repeats: int, seed: int, config: Optional[AgvConfig] = None
) -> TrialSet:
    """Every ride's start ``repeats`` times (ride-major), straight wall, own noise seeds;
    with ``config``, from the pose its ToF errors make read the ride's start (true_start)."""
    n = len(rides) * repeats
    ids = np.arange(n)
    starts = [
        (r.distance_mm, r.angle_rad) if config is None else true_start(r, config) for r in rides
    ]

    def each(values: List[float]) -> np.ndarray:
        return np.repeat(np.array(values, dtype=float), repeats)

    return TrialSet(
        "straight",
        ids,
        trial_seeds(seed, "straight", ids),
        each([d for d, _ in starts]),
        each([a for _, a in starts]),
        each([r.base_speed_rad_s for r in rides]),
        each([r.setpoint_mm for r in rides]),
        np.full(n, np.nan),
        np.zeros(n),
    )


def _quantiles(values: np.ndarray) -> Dict[str, Optional[float]]:
    finite = values[np.isfinite(values)]
    if not len(finite):
        return {"p05": None, "p50": None, "p95": None}
    return {f"p{q:02d}": float(np.percentile(finite, q)) for q in (5, 50, 95)}


# starts this close (each scale one unit, a start within 1 of another) count as the same
PAIR_SCALES = (100.0, 0.1, 0.3)  # distance mm, angle rad, base speed rad/s


def ride_spread(rides: Sequence[Ride]) -> Dict[str, Any]:
    """How far apart rides from nearly the same start end up: over the pairs of rides whose
    starts lie within PAIR_SCALES of each other, the mean |difference| of their docking
    distances, and the spread one ride's docking distance has about its start's typical one
    (sigma = mean|d| * sqrt(pi) / 2 for two normal draws): what no start-based model, however
    good, can predict (its MAE >= sigma * sqrt(2 / pi); ``mae_floor_90``: that floor's 5-95 %
    over the pairs resampled with replacement, seeded). ``motion_time_s`` and
    ``final_distance_mm`` hold the same four figures for the motion time and the final
    distance (in s and mm)."""
    starts = np.array(
        [[r.distance_mm, r.angle_rad, r.base_speed_rad_s] for r in rides], dtype=float
    ) / np.array(PAIR_SCALES)
    pairs = [
        (i, j)
        for i in range(len(rides))
        for j in range(i + 1, len(rides))
        if np.linalg.norm(starts[i] - starts[j]) < 1.0
    ]
    distance = _pair_spread(pairs, [r.docking_distance_mm for r in rides], "mm")
    return {
        **distance,
        "motion_time_s": _pair_spread(pairs, [r.motion_time_s for r in rides], "s"),
        "final_distance_mm": _pair_spread(pairs, [r.final_distance_mm for r in rides], "mm"),
    }


FLOOR_RESAMPLES = 2000  # the bootstrap of ride_spread's floors


def _pair_spread(
    pairs: Sequence[Tuple[int, int]], values: Sequence[float], unit: str
) -> Dict[str, Any]:
    """ride_spread's four figures of one quantity (``unit``: the keys' suffix)."""
    v = np.asarray(values, dtype=float)
    gaps = np.array([abs(v[i] - v[j]) for i, j in pairs if np.isfinite(v[i]) and np.isfinite(v[j])])
    if not len(gaps):
        return {
            "pairs": 0,
            f"mean_abs_difference_{unit}": None,
            f"sigma_{unit}": None,
            f"mae_floor_{unit}": None,
            f"mae_floor_90_{unit}": None,
        }
    sigma = float(np.mean(gaps)) * math.sqrt(math.pi) / 2.0
    # (sigma * sqrt(2 / pi) = mean|d| / sqrt(2)); its 5-95 % over the pairs resampled
    resampled = np.random.default_rng(0).choice(gaps, (FLOOR_RESAMPLES, len(gaps))).mean(axis=1)
    low, high = np.percentile(resampled / math.sqrt(2.0), [5, 95])
    return {
        "pairs": len(gaps),
        f"mean_abs_difference_{unit}": float(np.mean(gaps)),
        f"sigma_{unit}": sigma,
        f"mae_floor_{unit}": sigma * math.sqrt(2.0 / math.pi),
        f"mae_floor_90_{unit}": [float(low), float(high)],
    }


def mae(a: np.ndarray, b: np.ndarray) -> Optional[float]:
    ok = np.isfinite(a) & np.isfinite(b)
    return float(np.mean(np.abs(a[ok] - b[ok]))) if ok.any() else None


def score(
    rides: Sequence[Ride], results: TrialResults, repeats: int, band_fraction: float
) -> Dict[str, Any]:
    """The comparison of ``results`` (``ride_trials`` order) with ``rides`` (module doc)."""
    n = len(rides)
    shape = (n, repeats)
    docked = np.asarray(results.docked).reshape(shape)
    distance = np.where(docked, results.docking_distance_mm.reshape(shape), np.nan)
    time_s = np.where(docked, results.docking_time_s.reshape(shape), np.nan)
    setpoints = np.array([r.setpoint_mm for r in rides])
    final = setpoints[:, None] + results.distance_error_mm.reshape(shape)
    assert results.overshoot_mm is not None
    sim_over = results.overshoot_mm.reshape(shape) > band_fraction * setpoints[:, None]
    real = np.array([r.docking_distance_mm for r in rides])
    real_over = np.array([r.overshoot_mm for r in rides]) > band_fraction * setpoints
    per_ride, medians, covered = [], np.full(n, np.nan), []
    for i, ride in enumerate(rides):
        q = _quantiles(distance[i])
        medians[i] = np.nan if q["p50"] is None else q["p50"]
        low, high = q["p05"], q["p95"]
        inside = low is not None and high is not None and low <= ride.docking_distance_mm <= high
        covered.append(inside)
        outcomes: Dict[str, int] = {}
        for outcome in results.outcome[i * repeats : (i + 1) * repeats]:
            outcomes[outcome] = outcomes.get(outcome, 0) + 1
        per_ride.append(
            {
                "ride": ride.name,
                "outcomes": outcomes,
                "real_docking_distance_mm": ride.docking_distance_mm,
                "docking_distance_mm": q,
                "real_motion_time_s": ride.motion_time_s,
                "docking_time_s": _quantiles(time_s[i]),
                "real_final_distance_mm": ride.final_distance_mm,
                "final_distance_mm": _quantiles(final[i]),
                "real_overshoot": bool(real_over[i]),
                "overshoot_share": float(sim_over[i].mean()),
                "covered": inside,
            }
        )
    mean_pred = np.array([np.delete(real, i).mean() for i in range(n)]) if n > 1 else real
    mae_sim, mae_mean = mae(medians, real), mae(mean_pred, real)
    ok = np.isfinite(medians)
    r = (
        float(np.corrcoef(medians[ok], real[ok])[0, 1])
        if ok.sum() > 2 and np.std(medians[ok]) > 0
        else None
    )
    motion = np.array([ride.motion_time_s for ride in rides])
    return {
        "rides": n,
        "repeats": repeats,
        "docked_share": float(docked.mean()),
        "docking_distance": {
            "mae_mm": mae_sim,
            "mean_predictor_mae_mm": mae_mean,
            "ratio": None if not (mae_sim and mae_mean) else mae_sim / mae_mean,
            "pearson_r": r,
        },
        "docking_time_mae_s": mae(np.nanmedian(time_s, axis=1), motion),
        "final_distance_mae_mm": mae(
            np.nanmedian(final, axis=1), np.array([ride.final_distance_mm for ride in rides])
        ),
        "overshoot_share": {"real": float(real_over.mean()), "sim": float(sim_over.mean())},
        "coverage_90": float(np.mean(covered)),
        "ride_spread": ride_spread(rides),
        "per_ride": per_ride,
    }


def compare(
    config: AgvConfig,
    rides: Sequence[Ride],
    repeats: int,
    seed: int,
    controller: str = "legacy",
    jobs: int = 1,
    progress: Optional[Progress] = None,
) -> Dict[str, Any]:
    """Run every ride's start ``repeats`` times and score the simulator against the rides."""
    if not rides:
        raise DockingError("no usable rides to compare with")
    rides = in_campaign_order(rides)
    trials = ride_trials(rides, repeats, seed, config)
    parts = []
    for campaign in campaigns(rides, repeats):
        (part,), _ = run_sweep(
            campaign.config(config, controller),
            [trials.subset(campaign.trials)],
            controller=controller,
            progress=progress,
            recording=RecordOptions(jobs=jobs),
        )
        parts.append(part)
    results = concat_results(trials, parts)
    band = config.controller(controller).stop.legacy_band_fraction
    summary = score(rides, results, repeats, band)
    summary.update(controller=controller, seed=seed)
    summary.update(wheel_scores(config, rides))
    return summary


def wheel_scores(config: AgvConfig, rides: Sequence[Ride]) -> Dict[str, Any]:
    """``config``'s motors, driven open loop by the commands the legacy script sent (rebuilt
    from each log: pipeline.script_commands), against the rides' logged wheel speeds:
    ``wheel_trajectory_rms_rad_s``, how far they miss them [rad/s RMS], and ``wheel_turns``,
    the turn the commands leave unexplained against the one the profile's speed noise makes
    (pipeline.wheel_turns), and ``script_commands``, how far those commands reached against
    the ±1000 our legacy loops send (pipeline.script_commands command_range); None each
    where no ride logs its wheels."""
    from pipeline.script_commands import command_range, open_loop_rms, wheel_logs
    from pipeline.wheel_turns import wheel_turns

    logs = wheel_logs(rides, config)
    rms = round(open_loop_rms(config.sim.robot, logs), 4) if logs else None
    return {
        "wheel_trajectory_rms_rad_s": rms,
        "wheel_turns": wheel_turns(config.sim.robot, logs),
        "script_commands": command_range(config, logs),
    }


def format_comparison(summary: Dict[str, Any]) -> str:
    """The comparison as a short table: one line per ride, then the scores."""

    def num(value: Optional[float], digits: int = 0) -> str:
        return "-" if value is None else f"{value:.{digits}f}"

    width = max([4] + [len(row["ride"]) for row in summary["per_ride"]])
    lines = [f"{'ride':{width}s} {'real mm':>8s} {'sim p05-p50-p95 mm':>20s}  overshoot real/sim"]
    for row in summary["per_ride"]:
        q = row["docking_distance_mm"]
        sim = f"{num(q['p05'])}-{num(q['p50'])}-{num(q['p95'])}"
        over = f"{'yes' if row['real_overshoot'] else 'no'} / {row['overshoot_share']:.0%}"
        mark = " " if row["covered"] else "*"
        lines.append(
            f"{row['ride']:{width}s} {row['real_docking_distance_mm']:8.0f} {sim:>20s}{mark} {over}"
        )
    d = summary["docking_distance"]
    over = summary["overshoot_share"]
    lines += [
        f"rides {summary['rides']} x {summary['repeats']} repeats, docked "
        f"{summary['docked_share']:.1%} (controller {summary['controller']})",
        f"docking distance MAE {num(d['mae_mm'])} mm; mean predictor "
        f"{num(d['mean_predictor_mae_mm'])} mm; ratio {num(d['ratio'], 2)}; "
        f"r {num(d['pearson_r'], 2)}",
        f"docking time MAE {num(summary['docking_time_mae_s'], 1)} s; final distance MAE "
        f"{num(summary['final_distance_mae_mm'], 1)} mm",
        f"overshoot share real {over['real']:.0%}, sim {over['sim']:.0%}; 90 % interval "
        f"covers {summary['coverage_90']:.0%} of rides (* outside)",
    ]
    for key, line in _WHEEL_LINES:
        value = summary.get(key)
        if value is not None:
            lines.append(line(value))
    spread = summary["ride_spread"]
    if spread["pairs"]:
        lines.append(
            f"rides from nearly the same start ({spread['pairs']} pairs) end "
            f"{spread['mean_abs_difference_mm']:.0f} mm apart on average: sigma "
            f"{spread['sigma_mm']:.0f} mm about a start's typical docking distance, so no "
            f"start-based model gets its MAE below {_floor(spread, 'mm', 0)} mm, its time "
            f"MAE below {_floor(spread['motion_time_s'], 's', 1)} s, its final distance MAE "
            f"below {_floor(spread['final_distance_mm'], 'mm', 1)} mm (90 % over the pairs)"
        )
    return "\n".join(lines)


def _miss_line(rms: float) -> str:
    return (
        f"the motors driven by the script's own commands miss the logged wheel speeds by "
        f"{rms:.2f} rad/s RMS"
    )


def _commands_line(sent: Dict[str, Any]) -> str:
    return (
        f"the script's commands, rebuilt from the logs, peak at {sent['peak_pwm']:.0f} PWM: "
        f"{sent['beyond_rows']} of {sent['rows']} iterations beyond the "
        f"±{sent['limit_pwm']:.0f} our legacy wheel loops send (and cut there)"
    )


def _turns_line(turns: Dict[str, Any]) -> str:
    return (
        f"over {turns['window_s']:g} s of motion the real wheels turn the robot "
        f"{turns['real_unexplained_rad']:.3f} rad (sd) beyond what the motors predict from "
        f"the commands (and {turns['turn_gain']:.2f} x the turn they predict: below 1 "
        "where the wheel loops answered a scatter); driven open loop by the same "
        f"commands, the profile's speed noise turns it {turns['simulated_rad']:.3f} rad"
    )


# the comparison's lines on the wheel logs (wheel_scores), each where its score is known
_WHEEL_LINES: Tuple[Tuple[str, Callable[[Any], str]], ...] = (
    ("wheel_trajectory_rms_rad_s", _miss_line),
    ("script_commands", _commands_line),
    ("wheel_turns", _turns_line),
)


def _floor(spread: Dict[str, Any], unit: str, digits: int) -> str:
    """A floor and its 90 % range as text ("198 (128-272)")."""
    low, high = spread[f"mae_floor_90_{unit}"]
    floor = spread[f"mae_floor_{unit}"]
    return f"{floor:.{digits}f} ({low:.{digits}f}-{high:.{digits}f})"
