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
from nodes.sim.simulator import SimConfig, Simulator, sample_index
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
        end_time = np.full(n, np.nan)
        end_path = np.full(n, np.nan)
        end_pose = sim.drive.pose.copy()
        rest = np.zeros(n)
        running = np.ones(n, dtype=bool)
        max_steps = int(round(cfg.max_time_s / dt))
        for step in range(max_steps):
            t = step * dt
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
            just_ended = was_active & ~ctrl.active
            end_time = np.where(just_ended, t + dt, end_time)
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
            end_path = np.where(finished, sim.drive.path_mm, end_path)
            end_pose[finished] = sim.drive.pose[finished]
            running &= ~finished
            if progress is not None:
                progress(n - int(running.sum()), n)
            if not running.any():
                break
        end_pose[running] = sim.drive.pose[running]
        sim.drive.pose = end_pose
        return self._results(trials, sim, ctrl, end_time, end_path, max_steps * dt)

    def _results(
        self,
        trials: TrialSet,
        sim: Simulator,
        ctrl: DockingController,
        end_time: FloatArray,
        end_path: FloatArray,
        horizon_s: float,
    ) -> TrialResults:
        phase = ctrl.phase.copy()
        unfinished = phase < Phase.DOCKED
        phase[unfinished] = Phase.TIMEOUT
        phase[sim.collided] = Phase.COLLISION
        end_time = np.where(np.isnan(end_time), horizon_s, end_time)
        end_path = np.where(np.isnan(end_path), sim.drive.path_mm, end_path)
        front_err = sim.true_front_mm() - trials.front_setpoint_mm
        return TrialResults(
            trials=trials,
            outcome=[Phase(int(p)).outcome for p in phase],
            docking_time_s=end_time,
            docking_distance_mm=end_path,
            distance_error_mm=sim.true_distance_mm() - trials.distance_setpoint_mm,
            angle_error_rad=sim.drive.pose[:, 2].copy(),
            front_error_mm=np.where(trials.is_l, front_err, np.nan),
            collided=sim.collided.copy(),
        )
