"""The heading trimmed at rest after the stop (nodes/control/docking.py TrimConfig, Phase.TRIM)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from nodes.control.docking import (
    DockingConfig,
    DockingController,
    DockingTargets,
    Phase,
    TrimConfig,
    is_active,
)
from nodes.control.geometry import sensor_ranges
from nodes.control.kinematics import body_twist
from nodes.sim.settings import AgvConfig, load_config
from nodes.simrun.sweep import run_sweep, sample_sweep

IDENTIFIED = Path(__file__).resolve().parent.parent / "config" / "robots" / "vc200-identified.yaml"


def test_trim_is_an_active_phase_that_is_not_final() -> None:
    assert not Phase.TRIM.final and Phase.TRIM.outcome == "trim"
    assert is_active(np.array([Phase.TRIM, Phase.BACKOFF, Phase.DOCKED])).tolist() == [
        True,
        True,
        False,
    ]
    assert DockingConfig().trim.trim_enabled is False  # (off by default)


def _trimming(angle: float, **trim: object) -> DockingController:
    """A straight docking in TRIM (trim on), its estimate at ``angle``."""
    config = DockingConfig().with_values(trim_enabled=True, **trim)
    ctrl = DockingController(config, 1)
    targets = DockingTargets(np.full(1, 500.0), np.full(1, 2.6), np.zeros(1, bool), np.zeros(1))
    ctrl.start(targets, np.ones(1, bool))
    ctrl._enter(Phase.TRIM, np.ones(1, bool))
    return ctrl


def _at_rest(ctrl: DockingController, angle: float, steps: int) -> list:
    """Steps at rest beside a wall at ``angle``: the setpoints sent."""
    front, rear = sensor_ranges(500.0, angle, ctrl.config.layout)
    side = np.array([[float(front), float(rear)]])
    sent = []
    for _ in range(steps):
        speeds, _ = ctrl.step(side, np.full((1, 2), np.nan), np.zeros((1, 2)), 0.02)
        sent.append(speeds[0].copy())
        if ctrl.phase[0] != Phase.TRIM:
            break
    return sent


@pytest.mark.parametrize("angle", [0.03, -0.03])
def test_a_robot_off_parallel_at_rest_turns_toward_it_about_one_wheel(angle: float) -> None:
    """Once its angle holds for trim_rest_s, a pulse: the left wheel forward for a positive
    angle (the right one for a negative one), round(|angle| / turn per step) steps; then it
    waits again."""
    ctrl = _trimming(angle, trim_turn_per_step_rad=0.01)
    sent = _at_rest(ctrl, angle, 200)
    moving = [i for i, s in enumerate(sent) if np.any(s != 0.0)]
    assert moving, "no pulse"
    first = moving[0]
    assert 0.9 <= first * 0.02 <= 1.3  # (after trim_rest_s of a held angle)
    wheel = 0 if angle > 0 else 1
    pulse = [s for s in sent[first : first + 3]]
    assert all(s[wheel] == 2.5 and s[1 - wheel] == 0.0 for s in pulse)
    assert np.all(sent[first + 3] == 0.0)  # three steps (0.03 / 0.01)
    # (its pulses do not move this robot: each waits for the held angle again, 1 s apart)
    starts = [i for i in moving if i - 1 not in moving]
    assert len(starts) == ctrl.trim_pulses[0] >= 2
    assert all(b - a >= 50 for a, b in zip(starts, starts[1:]))
    assert ctrl.phase[0] == Phase.TRIM


def test_a_robot_within_the_tolerance_is_docked_without_a_pulse() -> None:
    ctrl = _trimming(0.004)
    sent = _at_rest(ctrl, 0.004, 200)
    assert ctrl.phase[0] == Phase.DOCKED and ctrl.trim_pulses[0] == 0
    assert all(np.all(s == 0.0) for s in sent)


def test_the_pulses_spent_end_the_docking_as_it_lies_and_a_long_trim_times_out() -> None:
    """After trim_max_pulses a trim is done as it lies, and so is one whose wheels rest
    between pulses at trim_timeout_s; one whose wheels still turn then times out. Done as it
    lies beyond the stop's docked_angle_band_rad (0.05) is unaligned."""
    ctrl = _trimming(0.04, trim_max_pulses=2)
    _at_rest(ctrl, 0.04, 400)  # (the angle never changes: its pulses do not move it)
    assert ctrl.phase[0] == Phase.DOCKED and ctrl.trim_pulses[0] == 2
    late = _trimming(0.04, trim_timeout_s=4.5, trim_rest_s=1.0)
    _at_rest(late, 0.04, 400)
    assert late.phase[0] == Phase.DOCKED and 3 <= late.trim_pulses[0] < 12
    for band, phase in ((0.05, Phase.UNALIGNED), (0.0, Phase.DOCKED)):  # (0: not judged)
        beyond = _trimming(0.07, trim_max_pulses=2, docked_angle_band_rad=band)
        _at_rest(beyond, 0.07, 400)
        assert beyond.phase[0] == phase and beyond.trim_pulses[0] == 2
    moving = _trimming(0.05, trim_timeout_s=1.5, trim_rest_s=1.0)
    front, rear = sensor_ranges(500.0, 0.05, moving.config.layout)
    side = np.array([[float(front), float(rear)]])
    for _ in range(200):  # (its wheels turn alike: the angle holds, the robot is not at rest)
        moving.step(side, np.full((1, 2), np.nan), np.full((1, 2), 1.0), 0.02)
    assert moving.phase[0] == Phase.TIMEOUT


def _aligning_until_late(distance_mm: float, **values: object) -> Phase:
    """A straight docking (setpoint 500 mm) in ALIGN that drives on parallel at
    ``distance_mm`` past a 2 s ALIGN timeout (never within the stop's 2 mm): its phase."""
    config = DockingConfig().with_values(align_timeout_s=2.0, **values)
    ctrl = DockingController(config, 1)
    targets = DockingTargets(np.full(1, 500.0), np.full(1, 2.6), np.zeros(1, bool), np.zeros(1))
    ctrl.start(targets, np.ones(1, bool))
    ctrl._enter(Phase.ALIGN, np.ones(1, bool))
    front, rear = sensor_ranges(distance_mm, 0.0, ctrl.config.layout)
    side = np.array([[float(front), float(rear)]])
    for _ in range(150):
        ctrl.step(side, np.full((1, 2), np.nan), np.full((1, 2), 2.6), 0.02)
        if ctrl.phase[0] != Phase.ALIGN:
            break
    return Phase(int(ctrl.phase[0]))


def test_a_docking_near_its_setpoint_at_align_s_timeout_is_trimmed_there() -> None:
    """ALIGN's timeout with the trim on: a robot within the stop's docked bands (10 mm, 0.05
    rad) ends its side docking there, trimmed at rest (a robot whose wheels settle slower
    than the stop band asks comes near its setpoint but never within 2 mm and the angle band
    at once); beyond them, or without the trim, it times out."""
    assert _aligning_until_late(506.0, trim_enabled=True) == Phase.TRIM
    assert _aligning_until_late(515.0, trim_enabled=True) == Phase.TIMEOUT
    assert _aligning_until_late(506.0) == Phase.TIMEOUT


def _identified(trim: bool) -> AgvConfig:
    config = load_config(IDENTIFIED)
    controller = config.default_controller
    controller = replace(controller, trim=replace(controller.trim, trim_enabled=trim))
    return replace(config, default_controller=controller)


def test_a_robot_whose_stops_scatter_docks_precisely_with_the_trim() -> None:
    """The identified motors with the rides' measured wheel scatter: stopping while moving
    docks few straight trials, far off parallel; trimmed at rest with the pulses its tune
    fitted all, within 0.01 rad; with TrimConfig's default pulse (no dead step: a one-step
    pulse does not get through the driver's ramp and the dead zone) far wider."""
    trials = sample_sweep(_identified(True), ["straight"], 60, 0)
    (moving,), _ = run_sweep(_identified(False), trials, noise=True)
    (trimmed,), _ = run_sweep(_identified(True), trials, noise=True)
    config = _identified(True)
    controller = config.default_controller
    default_pulse = replace(TrimConfig(), trim_enabled=True)
    config = replace(config, default_controller=replace(controller, trim=default_pulse))
    (unfitted,), _ = run_sweep(config, trials, noise=True)
    docked = np.array(trimmed.outcome) == "docked"
    assert np.mean(np.array(moving.outcome) == "docked") < 0.5
    assert docked.all()
    fitted_p95 = np.quantile(np.abs(trimmed.angle_error_rad[docked]), 0.95)
    assert fitted_p95 < 0.01
    assert np.quantile(np.abs(trimmed.distance_error_mm[docked]), 0.95) < 5.0
    assert controller.trim.trim_enabled and controller.trim.trim_dead_steps == 1
    settled = np.array(unfitted.outcome) == "docked"
    assert np.quantile(np.abs(unfitted.angle_error_rad[settled]), 0.95) > 1.5 * fitted_p95


def test_tune_trims_a_scattering_robot_loosely_and_a_calm_one_with_fitted_pulses() -> None:
    """A robot whose stops scatter: the trim on with its loose stop band (TrimConfig's) and
    pulses fitted to its motors (a dead step, then ~0.011 rad per step) that learn per robot.
    A calm one (vc200-nominal's motors): the precise stop kept, the trim catching what comes
    to rest outside its band, with pulses fitted to the motors (a dead step, then ~0.0085 rad
    per step, as a one-wheel pulse from rest turns that robot) that learn per robot."""
    from nodes.control.docking import SIDESTEP_MAX_MM
    from pipeline.tune import SIDESTEP_BAND_MM, TUNED_ANGLE_TOLERANCE_RAD, tuned_controller

    profiles = IDENTIFIED.parent
    robot = load_config(profiles / "vc200-identified.yaml").sim.robot
    scattering = tuned_controller(robot)["controllers"]["default"]["trim"]
    assert scattering["trim_enabled"] and scattering["trim_learn"]
    assert "trim_stop_angle_rad" not in scattering and scattering["trim_dead_steps"] == 1
    assert 0.008 < scattering["trim_turn_per_step_rad"] < 0.015
    # ... its sidestep at rest, the stop band held to the same, the simulator's horizon long
    # enough for the trim
    tuned = tuned_controller(robot)
    assert scattering["trim_distance_band_mm"] == SIDESTEP_BAND_MM
    assert tuned["controllers"]["default"]["stop"]["distance_tolerance_mm"] == SIDESTEP_BAND_MM
    assert tuned["controllers"]["default"]["corner"]["end_wall_band_mm"] == SIDESTEP_MAX_MM
    assert tuned["sim"]["max_time_s"] >= 150.0 + scattering["trim_timeout_s"]
    # motors drawn per trial: the nominal motors' pulses, more of them, a longer trim and
    # horizon, the end wall's band, a sidestep beyond the docked band only (its moving stop
    # keeps the stop's own band)
    from pipeline.tune import (
        SIDESTEP_TRIM_S,
        SPREAD_SIDESTEP_BAND_MM,
        SPREAD_TRIM_PULSES,
        STOP_TOLERANCE_MM,
    )

    spread = load_config(profiles / "vc200.yaml").sim.robot
    drawn = tuned_controller(spread)
    trim = drawn["controllers"]["default"]["trim"]
    assert trim["trim_enabled"] and trim["trim_learn"] and trim["trim_dead_steps"] == 1
    assert "trim_stop_angle_rad" not in trim and 0.007 < trim["trim_turn_per_step_rad"] < 0.010
    assert trim["trim_max_pulses"] == SPREAD_TRIM_PULSES
    assert trim["trim_distance_band_mm"] == SPREAD_SIDESTEP_BAND_MM == SIDESTEP_MAX_MM
    stop = drawn["controllers"]["default"]["stop"]
    assert stop["distance_tolerance_mm"] == STOP_TOLERANCE_MM < SIDESTEP_BAND_MM
    assert trim["trim_timeout_s"] == SIDESTEP_TRIM_S
    assert drawn["sim"]["max_time_s"] >= 150.0 + SIDESTEP_TRIM_S
    assert drawn["controllers"]["default"]["corner"]["end_wall_band_mm"] == SIDESTEP_MAX_MM
    robot = load_config(profiles / "vc200-nominal.yaml").sim.robot
    trim = tuned_controller(robot)["controllers"]["default"]["trim"]
    assert trim["trim_enabled"] and trim["trim_learn"] and trim["trim_dead_steps"] == 1
    assert trim["trim_stop_angle_rad"] == TUNED_ANGLE_TOLERANCE_RAD
    assert 0.007 < trim["trim_turn_per_step_rad"] < 0.010


def test_the_fitted_pulse_is_what_a_pulse_from_rest_turns_the_robot() -> None:
    """trim_pulse on vc200-nominal's motors: one dead step (a one-step pulse from rest does
    not turn it), then a turn per step well above the pulses' scatter; motors whose dead
    zones lie far above what the tuned loops drive give none (the trim left as it is)."""
    from pipeline.tune import _tuned, trim_pulse

    robot = load_config(profiles_nominal()).sim.robot
    tuned = _tuned(robot, 0.1, None)[0]

    def raised(pwm: float) -> object:
        motors = {
            side: replace(
                getattr(robot, side), dead_zone_pwm=getattr(robot, side).dead_zone_pwm + pwm
            )
            for side in ("left_motor", "right_motor")
        }
        return trim_pulse(replace(robot, **motors), tuned)

    fitted, beyond = trim_pulse(robot, tuned), raised(2000.0)
    assert fitted is not None and beyond is None
    assert fitted.dead_steps == 1 and 0.007 < fitted.turn_per_step_rad < 0.010
    assert fitted.scatter_rad < 0.5 * fitted.turn_per_step_rad


def profiles_nominal() -> Path:
    return IDENTIFIED.parent / "vc200-nominal.yaml"


def test_a_pulse_spends_its_dead_steps_first() -> None:
    ctrl = _trimming(0.03, trim_turn_per_step_rad=0.01, trim_dead_steps=2)
    sent = _at_rest(ctrl, 0.03, 120)
    moving = [i for i, s in enumerate(sent) if np.any(s != 0.0)]
    first = moving[0]
    assert moving[:5] == list(range(first, first + 5))  # 2 dead + 3 (0.03 / 0.01)
    assert np.all(sent[first + 5] == 0.0)


def test_a_learning_trim_lengthens_the_pulses_that_turn_too_little() -> None:
    """A robot its pulses do not turn (the angle holds): each pulse halves its turn per step
    (down to TRIM_SCALE_LIMITS), so the next pulse is twice as long; without trim_learn the
    pulses stay as long."""
    from nodes.control.docking import TRIM_SCALE_LIMITS

    def lengths(learn: bool) -> list:
        ctrl = _trimming(0.02, trim_turn_per_step_rad=0.01, trim_learn=learn, trim_max_steps=8)
        sent = _at_rest(ctrl, 0.02, 400)
        moving = [i for i, s in enumerate(sent) if np.any(s != 0.0)]
        runs, start = [], None
        for i in moving:
            if i - 1 not in moving:
                start = i
            if i + 1 not in moving:
                runs.append(i - start + 1)
        return runs

    learnt, fixed = lengths(True), lengths(False)
    assert fixed[:3] == [2, 2, 2]
    assert learnt[:3] == [2, 4, 8]
    assert TRIM_SCALE_LIMITS[0] <= 0.25


def test_an_l_docking_past_its_front_setpoint_trims_backward() -> None:
    """An L docking nearer the end wall than its front setpoint drives the other wheel
    backward (the same turn), so its trim does not creep into the end wall."""
    config = DockingConfig().with_values(trim_enabled=True, trim_turn_per_step_rad=0.01)
    ctrl = DockingController(config, 1)
    targets = DockingTargets(np.full(1, 500.0), np.full(1, 2.6), np.ones(1, bool), np.full(1, 300))
    ctrl.start(targets, np.ones(1, bool))
    ctrl._enter(Phase.TRIM, np.ones(1, bool))
    front, rear = sensor_ranges(500.0, 0.03, ctrl.config.layout)
    side = np.array([[float(front), float(rear)]])
    sent = []
    for _ in range(100):
        speeds, _ = ctrl.step(side, np.full((1, 2), 280.0), np.zeros((1, 2)), 0.02)
        sent.append(speeds[0].copy())
    pulse = [s for s in sent if np.any(s != 0.0)]
    assert pulse and all(s[0] == 0.0 and s[1] == -2.5 for s in pulse)  # right wheel back


def test_the_calm_robots_tune_docks_the_corner_within_its_angle_band() -> None:
    """vc200-nominal.yaml's tune (its trim catching what the stop leaves outside the band):
    every L trial docked, p95 angle under 0.01 rad (stopping while moving: ~0.011)."""
    config = load_config(profiles_nominal())
    assert config.default_controller.trim.trim_learn
    trials = sample_sweep(config, ["L"], 100, 0)
    (result,), _ = run_sweep(config, trials, noise=True)
    assert np.all(np.array(result.outcome) == "docked")
    assert np.quantile(np.abs(result.angle_error_rad), 0.95) < 0.01


def test_a_profile_tuned_again_keeps_no_trim_of_an_earlier_tune(tmp_path: Path) -> None:
    """vc200.yaml with the trim an earlier tune of other motors had written (the sidestep's
    band, the stop's own angle band): tuned again, its trim is the one tune makes of its
    motors, none of the earlier keys left."""
    import yaml

    from pipeline.tune import tune_profile

    source = IDENTIFIED.parent / "vc200.yaml"
    data = yaml.safe_load(source.read_text())
    stale = {"trim_enabled": True, "trim_distance_band_mm": 3.0, "trim_stop_angle_rad": 0.006}
    data["controllers"]["default"]["trim"] = stale
    old = tmp_path / "old.yaml"
    old.write_text(yaml.safe_dump(data))
    assert load_config(old).default_controller.trim.trim_distance_band_mm == 3.0
    tuned = tmp_path / "tuned.yaml"
    noted = tune_profile(old, tuned)
    trim = load_config(tuned).default_controller.trim
    assert trim == load_config(source).default_controller.trim
    # (its own sidestep band, not the earlier 3 mm; the loose stop band, not the earlier one)
    assert trim.trim_distance_band_mm == 10.0 and trim.trim_stop_angle_rad == 0.03
    assert "trim_stop_angle_rad" not in noted.tuned["controllers"]["default"]["trim"]


def _sidestep_run(offset_mm: float, steps: int = 6000, **trim: object) -> tuple:
    """A straight docking in TRIM, parallel and ``offset_mm`` beyond its 500 mm setpoint, on
    ideal wheels (each turns at its setpoint: a one-wheel step turns the robot r 2.5 dt /
    track), driven by the controller's setpoints: its phase, true pose change (along,
    distance error, yaw), the robot's sidesteps and the first wheel a pulse drove."""
    config = DockingConfig().with_values(
        trim_enabled=True, trim_turn_per_step_rad=47.3 * 2.5 * 0.02 / 300.0, **trim
    )
    ctrl = DockingController(config, 1)
    targets = DockingTargets(np.full(1, 500.0), np.full(1, 2.6), np.zeros(1, bool), np.zeros(1))
    ctrl.start(targets, np.ones(1, bool))
    ctrl._enter(Phase.TRIM, np.ones(1, bool))
    r, track, dt = config.wheel_radius_mm, config.track_width_mm, 0.02
    x, distance, yaw = 0.0, 500.0 + offset_mm, 0.0
    wheels, first = np.zeros((1, 2)), None
    for _ in range(steps):
        front, rear = sensor_ranges(distance, yaw, config.layout)
        side = np.array([[float(front), float(rear)]])
        wheels, _ = ctrl.step(side, np.full((1, 2), np.nan), wheels, dt)
        if first is None and np.any(wheels != 0.0):
            first = wheels[0].copy()
        speed, yaw_rate = body_twist(wheels[0], r, track)
        turn = yaw_rate * dt
        heading = yaw + 0.5 * turn
        x, distance, yaw = (
            x + speed * np.cos(heading) * dt,
            distance - speed * np.sin(heading) * dt,
            yaw + turn,
        )
        if ctrl.phase[0] != Phase.TRIM:
            break
    return Phase(ctrl.phase[0]), (x, distance - 500.0, yaw), int(ctrl.trim_sidesteps[0]), first


@pytest.mark.parametrize("offset", [7.0, -7.0])
def test_a_trimmed_docking_off_its_distance_sidesteps_at_rest(offset: float) -> None:
    """trim_distance_band_mm: a docking trimmed parallel but 7 mm off its setpoint pivots
    about its wheels (backward to -phi, back, forward to +phi, back: toward the wall the
    right wheel backward first, away from it the left one) and ends docked within the band,
    parallel, where it was along the wall; without the band it is docked as it lies."""
    phase, (along, error, yaw), sidesteps, first = _sidestep_run(offset, trim_distance_band_mm=3.0)
    assert phase is Phase.DOCKED and sidesteps >= 1
    assert abs(error) <= 3.0 and abs(yaw) <= 0.006 and abs(along) < 5.0
    wheel = 1 if offset > 0 else 0  # (too far: toward the wall)
    assert first[wheel] == -2.5 and first[1 - wheel] == 0.0
    phase, (along, error, yaw), sidesteps, first = _sidestep_run(offset)
    assert phase is Phase.DOCKED and sidesteps == 0 and first is None
    assert error == pytest.approx(offset)


def test_a_docking_within_the_band_or_late_does_not_sidestep() -> None:
    """Within the band no sidestep; none starts after half of trim_timeout_s, and a robot
    takes at most trim_max_sidesteps."""
    phase, (_, error, _), sidesteps, first = _sidestep_run(2.0, trim_distance_band_mm=3.0)
    assert phase is Phase.DOCKED and sidesteps == 0 and first is None
    late = _sidestep_run(7.0, trim_distance_band_mm=3.0, trim_timeout_s=1.5)
    assert late[0] is Phase.DOCKED and late[2] == 0
    # (a band one sidestep does not reach: a second one, unless capped at one)
    assert _sidestep_run(7.0, trim_distance_band_mm=0.05)[2] == 2
    capped = _sidestep_run(7.0, trim_distance_band_mm=0.05, trim_max_sidesteps=1)
    assert capped[0] is Phase.DOCKED and capped[2] == 1


def test_the_scattering_robot_s_sidestep_brings_its_corner_dockings_within_the_band() -> None:
    """vc200-identified.yaml, 200 L trials: driving along the side wall its wheels' scatter
    leaves the dockings several mm off the setpoint at the end wall; with its tune's sidestep
    at rest every trial docks within a few mm (p95 ~2.9 mm on 1000; without ~6.4 mm)."""
    config = load_config(IDENTIFIED)
    controller = config.default_controller
    assert controller.trim.trim_distance_band_mm > 0
    trials = sample_sweep(config, ["L"], 200, 0)
    (stepped,), _ = run_sweep(config, trials, noise=True)
    no_step = replace(controller.trim, trim_distance_band_mm=0.0)
    config = replace(config, default_controller=replace(controller, trim=no_step))
    (lying,), _ = run_sweep(config, trials, noise=True)
    assert np.all(np.array(stepped.outcome) == "docked")
    p95 = np.quantile(np.abs(stepped.distance_error_mm), 0.95)
    assert p95 < 4.0
    docked = np.array(lying.outcome) == "docked"
    assert np.quantile(np.abs(lying.distance_error_mm[docked]), 0.95) > 1.5 * p95
    assert np.quantile(np.abs(stepped.angle_error_rad), 0.95) < 0.01


def test_a_trim_that_turns_the_robot_far_off_ends_in_a_tracking_fault() -> None:
    """A trimming robot more than trim_abort_rad (0.3) off the heading its stage aims at (its
    pulses spun it: drawn motors whose loops wound up through the pulses turned 1.5 rad)
    ends in TRACKING_FAULT with its wheels at 0; within it, it trims on."""
    ctrl = _trimming(0.35)
    sent = _at_rest(ctrl, 0.35, 5)
    assert ctrl.phase[0] == Phase.TRACKING_FAULT and np.all(sent[-1] == 0.0)
    near = _trimming(0.25)
    _at_rest(near, 0.25, 5)
    assert near.phase[0] == Phase.TRIM
