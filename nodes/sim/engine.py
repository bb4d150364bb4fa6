"""Headless engine: N docking trials in lockstep (simulator + filters + docking + wheels).

Per control step: sensors due at this time are sampled and median-filtered, encoders read,
the docking controller computes wheel speed setpoints, the wheel loops turn them into PWM,
the physics advances. A trial ends when its docking reaches a final phase (or the time limit)
and the robot has come to rest; final errors come from the true pose at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np

from nodes.common.config import require
from nodes.common.names import SENSOR_KINDS
from nodes.common.records import TrialResult
from nodes.common.topics import FORWARD_CHANNELS as FORWARD
from nodes.common.topics import SIDE_CHANNELS as SIDE
from nodes.control.docking import (
    DockingConfig,
    DockingController,
    DockingTargets,
    Phase,
    Telemetry,
    is_active,
)
from nodes.control.kinematics import at_rest
from nodes.control.laser import scan_beams
from nodes.control.monitor import MonitorInputs
from nodes.control.pid import BoolArray, FloatArray
from nodes.control.sources import range_kind
from nodes.control.wheels import WheelControlConfig, WheelPair
from nodes.sim.sensors import valid_or_nan
from nodes.sim.simulator import (
    SimConfig,
    Simulator,
    loop_steps_s,
    rest_limit_s,
    true_distance_mm,
    true_front_mm,
)
from nodes.sim.trials import TrialSet


@dataclass
class StepRecord:
    """Everything one control step produced, handed to a recorder (arrays over N trials)."""

    step: int
    time_s: float
    sim: Simulator
    controller: DockingController
    telemetry: Telemetry
    encoders: FloatArray
    setpoints: FloatArray
    pwm: FloatArray
    fresh: Dict[str, bool]
    readings: Dict[str, FloatArray]
    running: BoolArray
    pose: FloatArray  # (N, 3) true pose at the start of the step (``sim`` holds the end)
    wheel_rad_s: FloatArray  # (N, 2) true wheel speeds at the start of the step
    # injected faults: the (N, 4) channels of a range kind that published (absent: all), and
    # which robots' wheel loops published their PWM (None: all)
    published: Dict[str, BoolArray] = field(default_factory=dict)
    pwm_delivered: Optional[BoolArray] = None
    # each trial's time at the start of the step and the step's length, where the trials'
    # clocks differ (SimConfig.loop_step_quantiles_s; None: ``time_s`` and the config's
    # step for every trial), and the trials whose sample of each kind in ``fresh`` is new
    times_s: Optional[FloatArray] = None
    dt_s: Optional[FloatArray] = None
    fresh_rows: Dict[str, BoolArray] = field(default_factory=dict)

    def clocks_s(self) -> FloatArray:
        """Each trial's time at the start of the step (its own clock where steps differ)."""
        if self.times_s is not None:
            return self.times_s
        return np.full(len(self.running), self.time_s)


class TimeGrid:
    """For a recorder that samples each trial at the times ``grid_s`` (ascending): which
    trials' clocks have passed their next time, each trial on its own clock."""

    def __init__(self, n: int, grid_s: Union[Sequence[float], FloatArray]) -> None:
        self.grid_s = np.asarray(grid_s, dtype=float)
        self.next = np.zeros(n, dtype=np.int64)  # each trial's next time's index

    def due(self, clocks_s: FloatArray) -> Iterator[Tuple[np.ndarray, np.ndarray]]:
        """(trials, their grid indices) of each time passed, the earliest first; each trial
        moves on to its next time as it is yielded."""
        last = len(self.grid_s) - 1
        while True:
            ahead = self.next <= last
            passed = clocks_s >= self.grid_s[np.minimum(self.next, last)]
            rows = np.flatnonzero(ahead & passed)
            if not len(rows):
                return
            yield rows, self.next[rows].copy()
            self.next[rows] += 1

    def left(self) -> BoolArray:
        """(n, len(grid_s)): the times each trial's clock has not yet passed."""
        result: BoolArray = np.arange(len(self.grid_s))[None, :] >= self.next[:, None]
        return result


Recorder = Callable[[StepRecord], None]
Progress = Callable[[int, int], None]


@dataclass
class TrialResults:
    """Outcome of each trial (arrays of shape (N,)), in the order of the TrialSet."""

    trials: TrialSet
    outcome: List[str]
    docking_time_s: FloatArray
    docking_distance_mm: FloatArray
    distance_error_mm: FloatArray
    angle_error_rad: FloatArray
    front_error_mm: FloatArray
    collided: BoolArray
    retries: Optional[np.ndarray] = None  # approaches after a failed one, per trial
    # injected faults (NaN without): onset, the controller's first stop command at or after
    # it (wheels 0: a hold or a failure), and the path driven from the onset to the end
    fault_onset_s: Optional[FloatArray] = None
    detection_latency_s: Optional[FloatArray] = None
    travel_after_fault_mm: Optional[FloatArray] = None
    # how far the side distance went past its setpoint, on the far side from the start
    # (true axle distance; <= 0: it never crossed): beyond the stop band it is an overshoot
    overshoot_mm: Optional[FloatArray] = None

    @property
    def docked(self) -> BoolArray:
        return np.array([o == "docked" for o in self.outcome], dtype=bool)

    def result(self, i: int) -> TrialResult:
        """The record of trial ``i`` (what its bag's /trial/result holds)."""
        return TrialResult.of(
            self.outcome[i],
            bool(self.collided[i]),
            docking_time_s=self.docking_time_s[i],
            docking_distance_mm=self.docking_distance_mm[i],
            distance_error_mm=self.distance_error_mm[i],
            angle_error_rad=self.angle_error_rad[i],
            front_error_mm=self.front_error_mm[i],
        )

    @classmethod
    def from_records(cls, trials: TrialSet, records: Sequence[TrialResult]) -> TrialResults:
        """Results of a whole trial set from one record per trial (in order)."""

        def column(key: str) -> FloatArray:
            values = [getattr(r, key) for r in records]
            return np.array([np.nan if v is None else v for v in values], dtype=float)

        return cls(
            trials=trials,
            outcome=[r.outcome for r in records],
            docking_time_s=column("docking_time_s"),
            docking_distance_mm=column("docking_distance_mm"),
            distance_error_mm=column("distance_error_mm"),
            angle_error_rad=column("angle_error_rad"),
            front_error_mm=column("front_error_mm"),
            collided=np.array([r.collided for r in records], dtype=bool),
        )


class Engine:
    """Runs one TrialSet."""

    def __init__(
        self,
        sim_config: SimConfig,
        docking: DockingConfig,
        wheels: WheelControlConfig,
        sensor: str = "pololu",
        max_retries: int = 0,
    ) -> None:
        self.sim_config = sim_config
        self.docking = docking
        self.wheels = wheels
        self.sensor = sensor
        self.max_retries = max_retries  # of every trial (RetryConfig)
        self.kind = range_kind(sensor)  # the range sensor kind it reads (None: laser only)
        if self.kind is not None:
            sim_config.sensor(self.kind)
        if sim_config.jittered:
            # (the estimator's measurement lag, the monitor's windows and the retries' and
            # the dead-zone search's look-backs count whole steps: nodes.control.pid one_step)
            counts = docking.estimator.estimator_time_s > 0 or docking.monitor.enabled
            require(
                not counts and max_retries == 0,
                "sim.loop_step_quantiles_s",
                "steps of their own length run a controller that takes each step's length: "
                "the legacy preset without its fault monitor (controllers.legacy.monitor."
                "enabled: false, as a ride replay runs it) and without retries; ours counts "
                "whole steps",
            )

    def run(
        self,
        trials: TrialSet,
        recorder: Optional[Recorder] = None,
        progress: Optional[Progress] = None,
        record_sensors: bool = False,
        batch: Optional[int] = None,
        scan: bool = True,
    ) -> TrialResults:
        """Run every trial; at most ``batch`` at once (all by default).

        A slot freed by a finished trial takes the next waiting one, so the batch stays full;
        each trial runs on its own clock (step count), so its result does not depend on
        when it started or on its neighbours. Once none wait, finished trials are dropped.
        With a ``recorder`` every trial runs from the first step in one batch.
        ``record_sensors`` samples every range sensor (and the laser unless ``scan`` is off)
        for the recorder, not only the one the controller uses.
        """
        n = len(trials)
        slots = n if batch is None or recorder is not None else max(1, min(batch, n))
        run = _Run(self, trials, slots, record_sensors, scan)
        max_steps = run.max_steps()
        period = run.sensor_period_steps()
        step = 0
        # on while a trial runs or waits: when every slot is free between two refill steps
        # (a batch of 1, say), the empty steps carry on to the next refill
        while run.running.any() or run.next < n:
            if recorder is None and step % period == 0:
                run.refill_or_compact()
            record = run.step(max_steps, recorder is not None)
            if recorder is not None and record is not None:
                recorder(record)
            if progress is not None:
                progress(run.done, n)
            step += 1
        return self._results(trials, run.final, run.horizon_s(max_steps))

    def _results(self, trials: TrialSet, final: _Final, horizon_s: float) -> TrialResults:
        phase = final.phase.copy()
        phase[is_active(phase) | (phase == Phase.IDLE)] = Phase.TIMEOUT
        phase[final.collided] = Phase.COLLISION
        end_time = np.where(np.isnan(final.time_s), horizon_s, final.time_s)
        front = true_front_mm(final.pose, self.sim_config)
        return TrialResults(
            trials=trials,
            outcome=[Phase(int(p)).outcome for p in phase],
            docking_time_s=end_time,
            docking_distance_mm=final.path_mm,
            distance_error_mm=true_distance_mm(final.pose) - trials.distance_setpoint_mm,
            angle_error_rad=final.pose[:, 2].copy(),
            front_error_mm=np.where(trials.is_l, front - trials.front_setpoint_mm, np.nan),
            collided=final.collided,
            retries=final.retries,
            fault_onset_s=final.onset_s,
            detection_latency_s=final.stop_s - final.onset_s,
            travel_after_fault_mm=final.path_mm - final.onset_path_mm,
            overshoot_mm=final.overshoot_mm,
        )


class _Final:
    """Per-trial values captured when each trial finishes (indexed by original trial)."""

    def __init__(self, pose: FloatArray) -> None:
        n = len(pose)
        self.pose = pose.copy()
        self.path_mm = np.zeros(n)
        self.time_s = np.full(n, np.nan)
        self.phase = np.zeros(n, dtype=np.int64)
        self.collided = np.zeros(n, dtype=bool)
        self.retries = np.zeros(n, dtype=np.int64)
        self.onset_s = np.full(n, np.nan)  # the first injected fault's onset
        self.onset_path_mm = np.full(n, np.nan)  # path driven at the onset
        self.stop_s = np.full(n, np.nan)  # the first stop command at or after it
        self.overshoot_mm = np.full(n, -np.inf)  # TrialResults.overshoot_mm

    def record(
        self,
        mask: BoolArray,
        alive: np.ndarray,
        sim: Simulator,
        ctrl: DockingController,
        end_time: FloatArray,
    ) -> None:
        if not mask.any():
            return
        where = alive[mask]
        self.pose[where] = sim.drive.pose[mask]
        self.path_mm[where] = sim.drive.path_mm[mask]
        self.time_s[where] = end_time[mask]
        self.phase[where] = ctrl.phase[mask]
        self.collided[where] = sim.collided[mask]
        self.retries[where] = ctrl.retries[mask]

    def record_fault(
        self,
        alive: np.ndarray,
        onset_s: FloatArray,
        t: FloatArray,
        path_mm: FloatArray,
        stopped: BoolArray,
        running: BoolArray,
    ) -> None:
        """Per step: the path at each fault's onset, the first stop command after it."""
        began = running & (t >= onset_s)
        first = began & np.isnan(self.onset_path_mm[alive])
        if first.any():
            self.onset_s[alive[first]] = onset_s[first]
            self.onset_path_mm[alive[first]] = path_mm[first]
        stop = began & stopped & np.isnan(self.stop_s[alive])
        if stop.any():
            self.stop_s[alive[stop]] = t[stop]


class _Run:
    """The mutable state of one engine run: components for ``slots`` robots and the queue."""

    def __init__(
        self, engine: Engine, trials: TrialSet, slots: int, sensors: bool, scan: bool = True
    ) -> None:
        self.engine = engine
        self.trials = trials
        cfg = engine.sim_config
        first = np.arange(slots)
        part = trials.subset(first)
        self.sim = Simulator(cfg, trials.wall, part.pose(), part.seed)
        self.ctrl = DockingController(engine.docking, slots, engine.sensor)
        self.wheels = WheelPair(engine.wheels, slots)
        self.source = engine.docking.reading_source(engine.sensor, slots)
        kind = engine.kind
        self.kinds = SENSOR_KINDS if sensors else (() if kind is None else (kind,))
        self.sensors = sensors
        self.scan = sensors and scan  # the whole scan, for a recorder
        # the beams the controller's wall fits use (the rest need not be cast)
        self.beams = (
            scan_beams(engine.docking.laser, cfg.laser.beams, trials.wall == "L")
            if self.source.uses_laser
            else None
        )
        self.final = _Final(trials.pose())
        self.alive = first.copy()  # trial index of each slot
        self.next = slots
        self.done = 0
        self.local = np.zeros(slots, dtype=np.int64)  # each slot's own step count
        self.last = {k: np.full(slots, -1, dtype=np.int64) for k in (*self.kinds, "laser")}
        self.end_time = np.full(slots, np.nan)
        self.rest = np.zeros(slots)
        self.running = np.ones(slots, dtype=bool)
        self.pwm = np.zeros((slots, 2))  # the wheel loop's last published PWM
        self.pwm_arrived = np.ones(slots, dtype=bool)
        self.clock_s = np.zeros(slots)  # each slot's trial time (with steps of their own length)
        self._start(np.ones(slots, dtype=bool))

    def max_steps(self) -> int:
        """The most steps a trial runs: its time limit in steps (with steps of their own
        length, in the shortest step: the limit is then the trial's own time)."""
        cfg = self.engine.sim_config
        if cfg.jittered:
            return int(math.ceil(cfg.max_time_s / min(cfg.loop_step_quantiles_s) - 1e-9))
        return int(round(cfg.max_time_s / cfg.dt_s))

    def horizon_s(self, max_steps: int) -> float:
        """The time limit of a trial that ran out of it."""
        cfg = self.engine.sim_config
        return cfg.max_time_s if cfg.jittered else max_steps * cfg.dt_s

    def _clock(self) -> Tuple[FloatArray, Any]:
        """Each slot's time at this step's start and the step's length: its steps so far in
        the config's step, or its own clock and a length drawn for this step."""
        cfg = self.engine.sim_config
        if not cfg.jittered:
            dt = cfg.dt_s
            t: FloatArray = (self.local * dt).astype(np.float64)
            return t, dt
        steps = loop_steps_s(cfg.loop_step_quantiles_s, self.sim.noise, self.local)
        return self.clock_s.copy(), steps

    def sensor_period_steps(self, cap: int = 50) -> int:
        """Control steps after which every sensor's sampling pattern repeats (at most ``cap``).

        Trials that start on such a step share their sensors' sampling phase, so one ray cast
        serves every slot whose sample is due; the result is the same whenever a trial starts.
        """
        cfg = self.engine.sim_config
        rates = [cfg.sensor(k).rate_hz for k in self.kinds]
        if self.scan or self.source.uses_laser:
            rates.append(cfg.laser.rate_hz)
        period = 1
        for rate in rates:
            ratio = Fraction(rate / cfg.control_rate_hz).limit_denominator(1000)
            period = period * ratio.denominator // math.gcd(period, ratio.denominator)
        return min(period, cap)

    def _start(self, mask: BoolArray) -> None:
        t = self.trials
        idx = self.alive[mask]
        targets = DockingTargets(
            t.distance_setpoint_mm[self.alive],
            t.base_speed_rad_s[self.alive],
            t.is_l[self.alive],
            np.nan_to_num(t.front_setpoint_mm[self.alive]),
            np.full(len(self.alive), self.engine.max_retries, dtype=np.int64),
        )
        self.ctrl.start(targets, mask)
        self.wheels.arm(mask)
        self.source.reset(mask)
        self.ctrl.stop(Phase.COLLISION, mask & self.sim.collided)
        self.final.pose[idx] = self.sim.drive.pose[mask]
        self.local[mask] = 0
        for last in self.last.values():
            last[mask] = -1
        self.end_time[mask] = np.nan
        self.rest[mask] = 0.0
        self.running[mask] = True
        self.pwm[mask] = 0.0
        self.pwm_arrived[mask] = True
        self.clock_s[mask] = 0.0

    def refill_or_compact(self) -> None:
        free = ~self.running
        if not free.any():
            return
        waiting = len(self.trials) - self.next
        if waiting > 0:
            slots = np.nonzero(free)[0][:waiting]
            mask = np.zeros_like(free)
            mask[slots] = True
            new = np.arange(self.next, self.next + len(slots))
            self.next += len(slots)
            self.alive[mask] = new
            part = self.trials.subset(new)
            self.sim.place(mask, part.pose(), part.seed)
            self._start(mask)
        elif self.running.sum() < 0.75 * len(self.running):
            keep = np.nonzero(self.running)[0]
            for component in (self.sim, self.ctrl, self.wheels, self.source):
                component.take(keep)
            self.alive, self.local = self.alive[keep], self.local[keep]
            self.end_time, self.rest = self.end_time[keep], self.rest[keep]
            self.running = self.running[keep]
            self.pwm, self.pwm_arrived = self.pwm[keep], self.pwm_arrived[keep]
            self.clock_s = self.clock_s[keep]
            self.last = {k: v[keep] for k, v in self.last.items()}

    def _sample(self, kind: str, rate_hz: float, t: FloatArray) -> Tuple[np.ndarray, BoolArray]:
        idx = np.floor(t * rate_hz + 1e-9).astype(np.int64)
        fresh = (idx != self.last[kind]) & self.running
        self.last[kind] = np.where(fresh, idx, self.last[kind])
        return idx, fresh

    def _laser(
        self, t: FloatArray, fresh: Dict[str, BoolArray], readings: Dict[str, FloatArray]
    ) -> None:
        """The scans due now: the whole scan for a recorder, the fits' beams for the source
        (cast for the robots whose scan is due only: each trial keeps its own scan phase)."""
        idx, due = self._sample("laser", self.engine.sim_config.laser.rate_hz, t)
        if self.sim.faults.any:
            due &= self.sim.faults.scans_published(t)
        if not due.any():
            return
        rows = np.flatnonzero(due)
        if self.scan:
            fresh["laser"] = due
            readings["laser"] = self.sim.scan(idx)
            scans = readings["laser"][rows]
        else:
            scans = self.sim.scan(idx, beams=self.beams, rows=rows)
        if self.source.uses_laser:
            self.source.push_scan(scans, rows, self.trials.is_l[self.alive[rows]])

    def _track_overshoot(self) -> None:
        """The running maximum of the side distance past its setpoint, away from the start."""
        trials, alive = self.trials, self.alive
        setpoint = trials.distance_setpoint_mm[alive]
        side = np.sign(trials.distance_mm[alive] - setpoint)  # +1: started beyond the setpoint
        beyond = side * (setpoint - true_distance_mm(self.sim.drive.pose))
        peak = self.final.overshoot_mm
        peak[alive] = np.where(self.running, np.maximum(peak[alive], beyond), peak[alive])

    def step(self, max_steps: int, keep_record: bool) -> Optional[StepRecord]:
        cfg = self.engine.sim_config
        sim, ctrl, source = self.sim, self.ctrl, self.source
        t, dt = self._clock()
        fresh: Dict[str, BoolArray] = {}
        readings: Dict[str, FloatArray] = {}
        for name in self.kinds:
            idx, fresh[name] = self._sample(name, cfg.sensor(name).rate_hz, t)
            if fresh[name].any():
                readings[name] = sim.ranges(name, idx)
        source.begin_step(dt)
        kind = self.engine.kind
        own = fresh[kind] if kind is not None else np.zeros(sim.n, dtype=bool)
        arrived = np.zeros((sim.n, 4), dtype=bool)
        if kind is not None and own.any():
            src = cfg.sensor(kind)
            raw = readings[kind]
            if sim.faults.any:
                raw, arrived = sim.faults.ranges(raw, own, t, src.max_range_mm)
                readings[kind] = raw
            else:
                arrived[:] = own[:, None]
            valid = valid_or_nan(raw, src.min_range_mm, src.max_range_mm)
            source.push_ranges(valid, np.isfinite(valid) & arrived, arrived)
        if self.scan or source.uses_laser:
            self._laser(t, fresh, readings)
        enc = sim.faults.encoders(sim.encoders(self.local), t)
        filtered = source.value()
        was_active = ctrl.active
        inputs = MonitorInputs(source.arrived, source.misses, self.pwm, self.pwm_arrived)
        setpoints, telem = ctrl.step(
            filtered[:, SIDE], filtered[:, FORWARD], enc, dt, inputs, source.reading_age_s
        )
        self.end_time = np.where(was_active & ~ctrl.active, t + dt, self.end_time)
        loop_pwm = self.wheels.compute_pwm(setpoints, enc, dt)
        pwm, delivered = sim.faults.published_pwm(loop_pwm, t)
        self.pwm = np.where(delivered[:, None], pwm, self.pwm)
        self.pwm_arrived = delivered
        sim.motor_stop = ctrl.motor_stop
        if sim.faults.any:
            stopped = (setpoints == 0.0).all(axis=1)
            onset = sim.faults.first_onset_s()
            self.final.record_fault(self.alive, onset, t, sim.drive.path_mm, stopped, self.running)
        record = None
        if keep_record:
            record = StepRecord(
                int(self.local.max()),
                float(t.max()),
                sim,
                ctrl,
                telem,
                enc,
                setpoints,
                pwm,
                {k: bool(v.any()) for k, v in fresh.items()},
                readings,
                self.running.copy(),
                sim.drive.pose.copy(),
                sim.drive.wheel_rad_s.copy(),
                {kind: arrived} if kind is not None and sim.faults.any and own.any() else {},
                delivered if sim.faults.any else None,
                t if cfg.jittered else None,
                dt if cfg.jittered else None,
                fresh,
            )
        sim.step(pwm, dt, delivered, t, self.local)
        self._track_overshoot()
        ctrl.stop(Phase.COLLISION, sim.collided)
        self.end_time = np.where(sim.collided & np.isnan(self.end_time), t + dt, self.end_time)
        resting = ~ctrl.active & at_rest(sim.drive.wheel_rad_s)
        self.rest = np.where(~ctrl.active, self.rest + dt, 0.0)
        self.local += 1
        out_of_time = self.local >= max_steps
        if cfg.jittered:
            self.clock_s = t + dt
            out_of_time |= self.clock_s >= cfg.max_time_s - 1e-9
        finished = self.running & (
            resting | (self.rest >= rest_limit_s(cfg, sim.drive)) | sim.collided | out_of_time
        )
        self.final.record(finished, self.alive, sim, ctrl, self.end_time)
        self.running &= ~finished
        self.done += int(finished.sum())
        return record
