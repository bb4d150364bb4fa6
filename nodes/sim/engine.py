"""Headless engine: N docking trials in lockstep (simulator + filters + docking + wheels).

Per control step: sensors due at this time are sampled and median-filtered, encoders read,
the docking controller computes wheel speed setpoints, the wheel loops turn them into PWM,
the physics advances. A trial ends when its docking reaches a final phase (or the time limit)
and the robot has come to rest; final errors come from the true pose at rest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, List, Optional

import numpy as np

from nodes.control.docking import DockingConfig, DockingController, DockingTargets, Phase, Telemetry
from nodes.control.filters import MedianFilter
from nodes.control.pid import BoolArray, FloatArray
from nodes.control.wheels import WheelControlConfig, WheelPair
from nodes.sim.sensors import valid_or_nan
from nodes.sim.simulator import (
    SimConfig,
    Simulator,
    sample_index,
    true_distance_mm,
    true_front_mm,
)
from nodes.sim.trials import TrialSet

REST_SPEED_RAD_S = 0.05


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

    @property
    def docked(self) -> BoolArray:
        return np.array([o == "docked" for o in self.outcome], dtype=bool)


class Engine:
    """Runs one TrialSet."""

    def __init__(
        self,
        sim_config: SimConfig,
        docking: DockingConfig,
        wheels: WheelControlConfig,
        sensor: str = "pololu",
    ) -> None:
        self.sim_config = sim_config
        self.docking = docking
        self.wheels = wheels
        self.sensor = sensor
        sim_config.sensor(sensor)

    def run(
        self,
        trials: TrialSet,
        recorder: Optional[Recorder] = None,
        progress: Optional[Progress] = None,
        record_sensors: bool = False,
    ) -> TrialResults:
        cfg = self.sim_config
        n = len(trials)
        sim = Simulator(cfg, trials.wall, trials.pose(), trials.seed)
        ctrl = DockingController(self.docking, n)
        wheels = WheelPair(self.wheels, n)
        filt = MedianFilter(n, 4, self.docking.median_window)
        targets = DockingTargets(
            trials.distance_setpoint_mm,
            trials.base_speed_rad_s,
            trials.is_l,
            np.nan_to_num(trials.front_setpoint_mm),
        )
        ctrl.start(targets, np.ones(n, dtype=bool))
        ctrl.stop(Phase.COLLISION, sim.collided)

        dt = cfg.dt_s
        kinds = ("pololu", "tfmini") if record_sensors else (self.sensor,)
        last = {k: -1 for k in kinds}
        last["laser"] = -1
        src = cfg.sensor(self.sensor)
        final = _Final(n, sim)
        alive = np.arange(n)  # original index of each simulated robot
        end_time = np.full(n, np.nan)
        rest = np.zeros(n)
        running = np.ones(n, dtype=bool)
        max_steps = int(round(cfg.max_time_s / dt))
        for step in range(max_steps):
            t = step * dt
            if recorder is None and step % 25 == 0 and running.sum() < 0.75 * len(running):
                keep = np.nonzero(running)[0]
                for part in (sim, ctrl, wheels, filt):
                    part.take(keep)
                alive, end_time, rest, running = (
                    alive[keep],
                    end_time[keep],
                    rest[keep],
                    running[keep],
                )
            fresh: Dict[str, bool] = {}
            readings: Dict[str, FloatArray] = {}
            for kind in kinds:
                idx = sample_index(t, cfg.sensor(kind).rate_hz)
                fresh[kind] = idx != last[kind]
                if fresh[kind]:
                    last[kind] = idx
                    readings[kind] = sim.ranges(kind, idx)
            if fresh[self.sensor]:
                valid = valid_or_nan(readings[self.sensor], src.min_range_mm, src.max_range_mm)
                filt.push(valid, np.isfinite(valid))
            if record_sensors:
                idx = sample_index(t, cfg.laser.rate_hz)
                fresh["laser"] = idx != last["laser"]
                if fresh["laser"]:
                    last["laser"] = idx
                    readings["laser"] = sim.scan(idx)
            enc = sim.encoders(step)
            filtered = filt.value()
            was_active = ctrl.active
            setpoints, telem = ctrl.step(filtered[:, 2:4], filtered[:, 0:2], enc, dt)
            end_time = np.where(was_active & ~ctrl.active, t + dt, end_time)
            pwm = wheels.compute_pwm(setpoints, enc, dt)
            if recorder is not None:
                recorder(
                    StepRecord(
                        step,
                        t,
                        sim,
                        ctrl,
                        telem,
                        enc,
                        setpoints,
                        pwm,
                        fresh,
                        readings,
                        running.copy(),
                    )
                )
            sim.step(pwm, dt)
            ctrl.stop(Phase.COLLISION, sim.collided)
            end_time = np.where(sim.collided & np.isnan(end_time), t + dt, end_time)
            resting = ~ctrl.active & (np.abs(sim.drive.wheel_rad_s).max(axis=1) < REST_SPEED_RAD_S)
            rest = np.where(~ctrl.active, rest + dt, 0.0)
            finished = running & (resting | (rest >= cfg.rest_time_s) | sim.collided)
            final.record(finished, alive, sim, ctrl, end_time)
            running &= ~finished
            if progress is not None:
                progress(n - int(running.sum()), n)
            if not running.any():
                break
        final.record(running, alive, sim, ctrl, end_time)
        return self._results(trials, final, max_steps * dt)

    def _results(self, trials: TrialSet, final: _Final, horizon_s: float) -> TrialResults:
        phase = final.phase.copy()
        phase[phase < Phase.DOCKED] = Phase.TIMEOUT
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
        )


class _Final:
    """Per-trial values captured when each trial finishes (indexed by original trial)."""

    def __init__(self, n: int, sim: Simulator) -> None:
        self.pose = sim.drive.pose.copy()
        self.path_mm = np.zeros(n)
        self.time_s = np.full(n, np.nan)
        self.phase = np.zeros(n, dtype=np.int64)
        self.collided = np.zeros(n, dtype=bool)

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
