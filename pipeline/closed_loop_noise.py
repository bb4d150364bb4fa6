"""The wheels' speed noise measured in closed loop (``agv-sim identify``).

``pipeline.wheel_turns.matching_speed_noise`` matches the turn the rides' wheels make beyond
what a profile's motors predict from the script's commands (``real_unexplained_rad``) with
the turn the simulator's speed noise makes when those motors are driven open loop by the
same commands. But the commands were made in a closed loop: the legacy wheel PIDs answered
each wheel's scatter, so the logged commands carry part of it, and motors driven open loop by
them turn against it. The real turn then follows the predicted one by less than 1
(``turn_gain``), and less of the scatter stays unexplained than the wheels made. A robot
that is exactly these motors with their speed noise, replayed as the script ran and logged as
it logged, shows it: on ``vc200-identified.yaml`` (1.12 rad/s) the replays' turn gain is
0.61-0.62 (the real rides' 0.53-0.57: that gain is the feedback's, not a model whose turning
answers too hard), and its unexplained turn over 0.6 s 0.049 rad, where open loop the same
noise turns it 0.060.

``replayed_speed_noise`` measures the noise the way the real scatter was measured: it replays
the rides that log their wheels (the legacy preset as ``agv-sim compare`` runs it) on the
motors with a candidate noise, logs each replay as the script logged (per control step the
PWM its wheel loops sent and the wheel speeds; ``replayed_logs``), and takes the turn the same
motors leave unexplained in those logs; the noise whose replays leave as much unexplained as
the rides do is the measure (proportional, corrected twice from the open-loop match, the
mean over REPLAY_REPEATS replays per ride).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from nodes.common.errors import DockingError
from nodes.sim.engine import Engine, StepRecord
from nodes.sim.settings import AgvConfig, resolve_noise
from pipeline.rides import Ride, campaigns, in_campaign_order, ride_trials
from pipeline.script_commands import WheelLog
from pipeline.wheel_turns import MAX_NOISE_RAD_S, WINDOW_S, wheel_turns

CONTROLLER = "legacy"
REPLAY_REPEATS = 4  # replays per ride (own noise seeds)
REPLAY_SEED = 0
CORRECTIONS = 2  # proportional steps from the open-loop match


def replayed_logs(
    config: AgvConfig, rides: Sequence[Ride], repeats: int = REPLAY_REPEATS, seed: int = REPLAY_SEED
) -> List[WheelLog]:
    """Each ride's start replayed ``repeats`` times under ``config`` with the legacy preset as
    the script ran (each campaign as ``agv-sim compare`` replays it), logged as the script
    logged: per control step while the trial runs, its time from the first, the PWM its wheel
    loops sent and the wheel speeds then (the robots' true ones)."""
    rides = in_campaign_order(rides)
    trials = ride_trials(rides, repeats, seed, config)
    logs: List[WheelLog] = []
    for campaign in campaigns(rides, repeats):
        cfg = resolve_noise(campaign.config(config, CONTROLLER), True)
        engine = Engine(cfg.sim, cfg.controller(CONTROLLER), cfg.wheel_loops(CONTROLLER))
        rows: List[List[np.ndarray]] = [[] for _ in campaign.trials]

        def record(rec: StepRecord, rows: List[List[np.ndarray]] = rows) -> None:
            times = rec.clocks_s()
            for i in np.flatnonzero(rec.running):
                rows[i].append(np.concatenate([[times[i]], rec.pwm[i], rec.wheel_rad_s[i]]))

        engine.run(trials.subset(campaign.trials), recorder=record)
        for k, trial in zip(campaign.trials, rows):
            if len(trial) < 2:
                continue
            a = np.array(trial)
            name = f"{rides[int(k) // repeats].name}#{int(k) % repeats}"
            logs.append(WheelLog(name, a[:, 0] - a[0, 0], a[:, 1:3], a[:, 3:5]))
    return logs


def replayed_speed_noise(
    config: AgvConfig,
    rides: Sequence[Ride],
    logs: Sequence[WheelLog],
    start_rad_s: float,
    window_s: float = WINDOW_S,
) -> Optional[Dict[str, Any]]:
    """The ``speed_noise_rad_s`` whose replays of ``rides`` (those among them that ``logs``,
    their wheel logs, name) on ``config``'s motors leave as much of their turn over
    ``window_s`` unexplained by those motors as the real ``logs`` do (module docstring),
    corrected from ``start_rad_s`` (the open-loop match); with the replays' turn gain and
    unexplained turn at it. None without logs, an unexplained turn or a start."""
    if not logs or not start_rad_s > 0:
        return None
    quiet = replace(config.sim.robot, speed_noise_rad_s=0.0)
    real = wheel_turns(quiet, logs, window_s)
    if real is None or real["real_unexplained_rad"] <= 0:
        return None
    named = {log.name for log in logs}
    logged = [r for r in rides if r.name in named]

    def replayed(sigma: float) -> Dict[str, Any]:
        robot = replace(config.sim.robot, speed_noise_rad_s=sigma)
        noisy = replace(config, sim=replace(config.sim, robot=robot))
        turns = wheel_turns(quiet, replayed_logs(noisy, logged), window_s)
        if turns is None:
            raise DockingError("identify: the replays of the rides did not move their wheels")
        return turns

    sigma = start_rad_s
    for _ in range(CORRECTIONS):
        unexplained = replayed(sigma)["real_unexplained_rad"]
        sigma = min(sigma * real["real_unexplained_rad"] / max(unexplained, 1e-12), MAX_NOISE_RAD_S)
    last = replayed(sigma)
    return {
        "window_s": window_s,
        "speed_noise_rad_s": round(sigma, 4),
        "real_unexplained_rad": real["real_unexplained_rad"],
        "real_turn_gain": real["turn_gain"],
        "replayed_unexplained_rad": last["real_unexplained_rad"],
        "replayed_turn_gain": last["turn_gain"],
        "open_loop_rad_s": round(start_rad_s, 4),
        "repeats": REPLAY_REPEATS,
    }
