"""``agv-sim tune PROFILE -o OUT``: our default controller's robot-dependent settings, derived
from a robot profile's motors (``sim.robot.{left,right}_motor``: dead zone, gain, lag).

The fixed defaults suit the built-in robot (gain 0.5 rad/s per PWM, 0.08 s lag, dead zones at
the wheel loops' offsets). On other motors they fail: a calibrated VC200 profile (0.06-0.14
rad/s per PWM, 0.25 s lag) docks 65 % of its trials with them. For each motor (gain ``K``, lag
``tau``, dead zone ``dz``) and a wanted wheel-loop response ``lam`` (lambda tuning of a PI loop
on a first-order plant: the PI zero cancels the motor's pole, the closed loop is a first-order
lag of ``lam``):

- ``wheels.<side>.dead_zone_offset_pwm = dz`` (the PID trims it both ways: ``offset_trim``),
  ``pid.kp = tau / (K (lam + theta))``, ``pid.ki = 1 / (K (lam + theta))``, ``pid.kd = 0``,
  where ``theta`` is the robot's ``actuation_delay_s`` (lambda tuning with a dead time);
- ``controllers.default.stop.stop_time_s = tau + theta`` (after a stop the wheels run on for
  the delay, then coast to rest with the motors' lag: the stop rule's coasting distance and
  turn);
- ``controllers.default.monitor.tracking_response_s = lam + tau + theta`` (the reference of a
  healthy wheel: the loop's response behind the motor's lag and delay) and
  ``tracking_time_s = max(0.1, tau + theta)`` (a wheel must stay short for one motor lag
  before it counts as stalled).

Built-in motors give nearly the fixed defaults' monitor (0.18 s / 0.1 s against 0.15 / 0.1).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Dict, List, Tuple

from nodes.common.config import merge, read_yaml, require
from nodes.common.errors import DockingError
from nodes.common.outputs import refuse_existing, write_text
from nodes.sim.robot import MotorConfig, RobotConfig

DEFAULT_RESPONSE_S = 0.1
NOTE = "# tune: "  # how the lines agv-sim tune adds to a profile's header begin
TUNED_NOTE = [
    NOTE + "the default controller fitted to these motors by agv-sim tune (pipeline/tune.py):",
    NOTE + "wheel loop offsets at the dead zones, PI gains for a {response:g} s response (lambda",
    NOTE + "tuning), the stop rule's coast and the monitor's tracking reference from the lag.",
]


def _wheel(motor: MotorConfig, response_s: float, delay_s: float) -> Dict[str, Any]:
    k, tau = motor.gain_rad_s_per_pwm, motor.time_constant_s
    # (lambda tuning with a dead time: the loop answers in lam + theta)
    k_lam = k * (response_s + delay_s)
    return {
        "dead_zone_offset_pwm": round(motor.dead_zone_pwm, 3),
        "pid": {
            "kp": round(tau / k_lam, 4),
            "ki": round(1.0 / k_lam, 4),
            "kd": 0.0,
        },
        "offset_trim": True,
        "anti_windup": True,
        "hold_integral": True,
    }


def tuned_controller(robot: RobotConfig, response_s: float = DEFAULT_RESPONSE_S) -> Dict[str, Any]:
    """The YAML overrides (``wheels``, ``controllers.default``) that fit the default controller
    to ``robot``'s motors (module docstring)."""
    require(
        math.isfinite(response_s) and response_s > 0,
        "wheel_response_s",
        f"must be a positive number of seconds, got {response_s!r}",
    )
    left, right = robot.left_motor, robot.right_motor
    delay = robot.actuation_delay_s
    # the wheels' lag behind a command: the motors' own, after the command path's delay
    lag = 0.5 * (left.time_constant_s + right.time_constant_s) + delay
    return {
        "wheels": {
            "left": _wheel(left, response_s, delay),
            "right": _wheel(right, response_s, delay),
        },
        "controllers": {
            "default": {
                "stop": {"stop_time_s": round(lag, 4)},
                "monitor": {
                    "tracking_response_s": round(response_s + lag, 4),
                    "tracking_time_s": round(max(0.1, lag), 4),
                },
            }
        },
    }


def tune_profile(
    profile: Path,
    out: Path,
    response_s: float = DEFAULT_RESPONSE_S,
    force: bool = False,
) -> Dict[str, Any]:
    """Write ``out``: ``profile`` (its header comments and settings) with the default
    controller tuned for its motors (the robot as ``--config profile`` resolves it, ``base:``
    included). Returns the tuned overrides."""
    import yaml

    from nodes.sim.settings import load_config

    profile, out = Path(profile), Path(out)
    if not profile.is_file():
        raise DockingError(f"PROFILE {profile}: no such file")
    if out.resolve() == profile.resolve() and not force:
        raise DockingError(f"-o {out}: is PROFILE itself; pass --force to rewrite it in place")
    refuse_existing(out, force)
    data = read_yaml(profile)
    robot = load_config(profile).sim.robot
    if _drive(robot) == _drive(RobotConfig()):
        raise DockingError(
            f"PROFILE {profile}: its motors (sim.robot.left_motor/right_motor and "
            "actuation_delay_s, base: included) are the built-in robot's, for which the fixed "
            "defaults are made; give a robot profile with its own motors (agv-sim calibrate "
            "writes one)"
        )
    tuned = tuned_controller(robot, response_s)
    header = [line for line in _leading_comments(profile.read_text()) if not line.startswith(NOTE)]
    if isinstance(data.get("base"), str):  # still the same file, seen from out's folder
        base = (profile.parent / data["base"]).resolve()
        data["base"] = os.path.relpath(base, out.resolve().parent)
    body = yaml.safe_dump(merge(data, tuned), sort_keys=True)
    write_text(out, "\n".join(header + tuned_note(response_s)) + "\n" + body)
    return tuned


def _drive(robot: RobotConfig) -> Tuple[MotorConfig, MotorConfig, float]:
    """What of a robot the tuning reads."""
    return robot.left_motor, robot.right_motor, robot.actuation_delay_s


def tuned_note(response_s: float) -> List[str]:
    """The header lines that say a profile's default controller was tuned (TUNED_NOTE)."""
    return [line.format(response=response_s) for line in TUNED_NOTE]


def _leading_comments(text: str) -> List[str]:
    lines: List[str] = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line)
    return lines
