"""Record headless trials as ROS 1 bags: one bag per trial, the same layout as the ROS nodes.

``BagRecorder`` is an engine recorder: it turns each control step of every running trial into
the messages the ROS nodes would publish (nodes.common.topics) and writes them with rosbags;
when the engine is done, ``finish`` adds each trial's result and gives every bag its final name.

By default every control step is recorded. ``record_every=K`` keeps every K-th step of the
per-step topics and at most one sample per K steps of each sensor (a lighter bag for large
sweeps); the last ground-truth pose of every trial is always written, so the path length read
back from a bag is the trial's. ``scan=False`` leaves out ``/scan``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Dict, List

import numpy as np

from nodes.bags import messages as m
from nodes.bags.bagfile import TrialBagWriter, typestore
from nodes.common import topics
from nodes.common.config import config_hash
from nodes.common.names import SENSOR_KINDS
from nodes.control.docking import Phase
from nodes.control.kinematics import body_twist
from nodes.control.pid import per_robot
from nodes.sim.engine import StepRecord, TrialResults
from nodes.sim.settings import AgvConfig, config_as_yaml_mapping
from nodes.sim.simulator import SimConfig
from nodes.sim.trials import TrialSet
from nodes.sim.world import WorldConfig


def bag_name(wall: str, trial_id: int) -> str:
    return f"{wall}_{int(trial_id):05d}.bag"


def run_metadata(config: AgvConfig, controller: str, sensor: str, driver: str) -> Dict[str, Any]:
    """What every trial of a run records about how it was made: the resolved config it ran
    with (the whole thing, in config/agv.yaml's layout) beside its hash, the controller preset,
    the sensor kind and the driver. Readers use this config, never today's defaults."""
    return {
        "controller": controller,
        "sensor": sensor,
        "driver": driver,
        "config_hash": config_hash(config),
        "config": config_as_yaml_mapping(config),
        "noise": config.sim.noise,
    }


def trial_metadata(
    trials: TrialSet, i: int, extra: Dict[str, Any], world: WorldConfig
) -> Dict[str, Any]:
    """The /trial/metadata object of trial ``i`` (``world``: the simulated station)."""
    ahead = trials.end_wall_ahead_mm(world)[i]
    return {
        "schema_version": topics.SCHEMA_VERSION,
        "trial_id": int(trials.trial_id[i]),
        "noise_seed": int(trials.seed[i]),
        "wall": trials.wall,
        "initial_pose": {
            "x_mm": float(trials.start_x_mm[i]),
            "y_mm": -float(trials.distance_mm[i]),
            "yaw_rad": float(trials.angle_rad[i]),
        },
        "distance_mm": float(trials.distance_mm[i]),
        "angle_rad": float(trials.angle_rad[i]),
        "distance_setpoint_mm": float(trials.distance_setpoint_mm[i]),
        "front_setpoint_mm": None if trials.wall != "L" else float(trials.front_setpoint_mm[i]),
        "end_wall_ahead_mm": None if trials.wall != "L" else float(ahead),
        "base_speed_rad_s": float(trials.base_speed_rad_s[i]),
        **extra,
    }


class BagRecorder:
    """Engine recorder writing one bag per trial of a TrialSet into ``out_dir``."""

    def __init__(
        self,
        out_dir: Path,
        trials: TrialSet,
        sim_config: SimConfig,
        metadata: Dict[str, Any],
        unit_scale: float = 1.0,
        record_every: int = 1,
        scan: bool = True,
    ) -> None:
        if record_every < 1:
            raise ValueError(f"record_every must be >= 1, got {record_every}")
        self.out_dir = Path(out_dir)
        self.trials = trials
        self.cfg = sim_config
        self.metadata = metadata
        self.unit_scale = unit_scale
        store = typestore()
        self.writers: List[TrialBagWriter] = [
            TrialBagWriter(self.out_dir / bag_name(trials.wall, tid), store)
            for tid in trials.trial_id
        ]
        n = len(trials)
        self.position = np.zeros((n, 2))
        self.phase = np.full(n, -1)
        self.last_stamp = np.zeros(n, dtype=np.int64)
        self.every = record_every
        self.scan = scan
        # each trial's last recorded sample of each kind (its own clock)
        self.sensor_time = {k: np.full(n, -np.inf) for k in ("pololu", "tfmini", "laser")}
        self.last_motion = np.zeros((n, 5))  # x, y, yaw, v, w of each trial's latest step
        self.odom_stamp = np.zeros(n, dtype=np.int64)
        self.started = False

    def __call__(self, rec: StepRecord) -> None:
        n = len(self.writers)
        # each trial's own time (they differ with steps of their own length) and step
        times = rec.clocks_s()
        stamps = m.stamps_ns(times)
        if not self.started:
            for i in range(n):
                meta = trial_metadata(self.trials, i, self.metadata, self.cfg.world)
                text = m.text_message(topics.METADATA, int(stamps[i]), json.dumps(meta))
                self.writers[i].write(text)
            self.started = True
        step = self.cfg.dt_s if rec.dt_s is None else per_robot(rec.dt_s)
        self.position += rec.encoders * step
        robot = self.cfg.robot
        v, w = body_twist(rec.wheel_rad_s, robot.wheel_radius_mm, robot.track_width_mm)
        self.last_stamp[rec.running] = stamps[rec.running]
        tick = rec.step % self.every == 0
        due = self._sensors_due(rec, times)
        motion = np.column_stack([rec.pose, v, w])
        self.last_motion[rec.running] = motion[rec.running]
        if not tick and not due:
            return
        running = [int(k) for k in np.nonzero(rec.running)[0]]
        telem = self._telemetry(rec) if tick else None
        for i in running:
            stamp = int(stamps[i])
            mine = [kind for kind, rows in due.items() if rows[i]]
            for msg in self._sensor_messages(rec, i, stamp, mine):
                self.writers[i].write(msg)
            if telem is not None:
                for msg in self._step_messages(rec, i, stamp, v[i], w[i], telem[i]):
                    self.writers[i].write(msg)
                self.odom_stamp[i] = stamp

    def _sensors_due(self, rec: StepRecord, times: np.ndarray) -> Dict[str, np.ndarray]:
        """The sensor kinds with a fresh sample to record at this step, each with the trials
        whose sample it is (``times``: each trial's time now)."""
        kinds = [*SENSOR_KINDS, *(["laser"] if self.scan else [])]
        due = {}
        for kind in kinds:
            if not (rec.fresh.get(kind) and kind in rec.readings):
                continue
            fresh = rec.fresh_rows.get(kind)
            rows = np.ones(len(times), dtype=bool) if fresh is None else fresh.copy()
            rows &= times - self.sensor_time[kind] >= (self.every - 0.5) * self.cfg.dt_s
            if rows.any():
                self.sensor_time[kind] = np.where(rows, times, self.sensor_time[kind])
                due[kind] = rows
        return due

    def _sensor_messages(
        self, rec: StepRecord, i: int, stamp: int, due: List[str]
    ) -> List[topics.Message]:
        out: List[topics.Message] = []
        for kind in due:
            if kind == "laser":
                out.append(m.laser_message(stamp, rec.readings["laser"][i], self.cfg.laser))
            else:
                messages = m.range_messages(
                    kind, stamp, rec.readings[kind][i], self.cfg.sensor(kind), self.unit_scale
                )
                sent = rec.published.get(kind)  # a silenced channel published nothing
                out += [msg for c, msg in enumerate(messages) if sent is None or sent[i, c]]
        return out

    def _telemetry(self, rec: StepRecord) -> np.ndarray:
        return rec.telemetry.rows(rec.controller.targets, rec.controller.phase)

    def _step_messages(
        self, rec: StepRecord, i: int, stamp: int, v: float, w: float, telem: np.ndarray
    ) -> List[topics.Message]:
        out: List[topics.Message] = [m.clock_message(stamp)]
        out.append(m.joint_state_message(stamp, self.position[i], rec.encoders[i]))
        out.append(m.odometry_message(stamp, rec.pose[i], v, w))
        out.append(m.scalar_message(topics.LEFT_SETPOINT, stamp, rec.setpoints[i, 0]))
        out.append(m.scalar_message(topics.RIGHT_SETPOINT, stamp, rec.setpoints[i, 1]))
        if rec.pwm_delivered is None or rec.pwm_delivered[i]:  # a dead wheel loop sends none
            out.append(m.scalar_message(topics.LEFT_PWM, stamp, rec.pwm[i, 0]))
            out.append(m.scalar_message(topics.RIGHT_PWM, stamp, rec.pwm[i, 1]))
        out.append(m.telemetry_message(stamp, telem.tolist()))
        phase = int(rec.controller.phase[i])
        if phase != self.phase[i]:
            self.phase[i] = phase
            out.append(m.text_message(topics.PHASE, stamp, Phase(phase).outcome))
        return out

    def finish(self, results: TrialResults) -> List[Path]:
        """Write every trial's result and close its bag under its final name."""
        paths = []
        for i, writer in enumerate(self.writers):
            end = int(self.last_stamp[i])
            if self.started and end > self.odom_stamp[i]:
                x, y, yaw, v, w = self.last_motion[i]
                writer.write(m.odometry_message(end, (x, y, yaw), v, w))
            text = json.dumps(results.result(i).to_json())
            writer.write(m.text_message(topics.RESULT, end, text))
            paths.append(writer.close())
        return paths

    def abort(self) -> None:
        """Drop every unfinished bag (an interrupted run leaves no complete-looking bag)."""
        for writer in self.writers:
            writer.abort()
