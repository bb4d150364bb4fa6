import dataclasses

import numpy as np
import pytest

from nodes.common.errors import ConfigError
from nodes.sim.engine import Engine
from nodes.sim.settings import AgvConfig, config_from_mapping
from nodes.simrun.sweep import run_sweep, sample_sweep

CONFIG = AgvConfig()


def _engine(controller: str = "default") -> Engine:
    return Engine(CONFIG.sim, CONFIG.controller(controller), CONFIG.wheel_loops(controller))


@pytest.mark.parametrize("wall", ["straight", "L"])
def test_batch_equals_single_runs(wall: str) -> None:
    trials = sample_sweep(CONFIG, [wall], 4, seed=3)[0]
    batch = _engine().run(trials)
    for i in range(len(trials)):
        single = _engine().run(trials.subset(np.array([i])))
        assert single.outcome[0] == batch.outcome[i]
        for name in (
            "docking_time_s",
            "docking_distance_mm",
            "distance_error_mm",
            "angle_error_rad",
        ):
            assert getattr(single, name)[0] == getattr(batch, name)[i], name


@pytest.mark.parametrize("batch", [1, 2, 3, 6])
def test_small_batch_refilled_from_the_queue_equals_one_batch(batch: int) -> None:
    # batch 1 once ended the run when its one slot finished between two refill steps: the
    # other trials were reported as timeouts without being simulated
    trials = sample_sweep(CONFIG, ["straight"], 7, seed=4)[0]
    whole = _engine().run(trials)
    slots = _engine().run(trials, batch=batch)
    assert slots.outcome == whole.outcome == ["docked"] * 7
    for name in ("docking_time_s", "docking_distance_mm", "distance_error_mm", "angle_error_rad"):
        assert np.array_equal(getattr(slots, name), getattr(whole, name)), name


def test_drawn_motors_follow_their_trial_through_a_refilled_batch() -> None:
    """With a motor spread (a calibrated profile's) each trial keeps the motors its seed
    drew when slots are refilled and compacted: batch 2 and one batch give each trial's
    result run alone, and the spread does change them."""
    spread = config_from_mapping(
        {"sim": {"robot": {"motor_spread": {"gain_sigma": 0.2, "dead_zone_sigma_pwm": 30}}}}
    )
    trials = sample_sweep(spread, ["straight"], 5, seed=4)[0]
    engine = Engine(spread.sim, spread.controller("default"), spread.wheel_loops("default"))
    whole, slots = engine.run(trials), engine.run(trials, batch=2)
    alone = [engine.run(trials.subset(np.array([i]))).docking_distance_mm[0] for i in range(5)]
    assert np.array_equal(whole.docking_distance_mm, alone)
    assert np.array_equal(slots.docking_distance_mm, alone)
    nominal = _engine().run(trials)
    assert not np.allclose(nominal.docking_time_s, whole.docking_time_s)


def test_same_seed_same_result_and_different_seed_differs() -> None:
    a = _engine().run(sample_sweep(CONFIG, ["straight"], 3, seed=5)[0])
    b = _engine().run(sample_sweep(CONFIG, ["straight"], 3, seed=5)[0])
    c = _engine().run(sample_sweep(CONFIG, ["straight"], 3, seed=6)[0])
    assert np.array_equal(a.docking_distance_mm, b.docking_distance_mm)
    assert not np.array_equal(a.docking_distance_mm, c.docking_distance_mm)


@pytest.mark.parametrize("wall", ["straight", "L"])
def test_default_controller_docks_precisely(wall: str) -> None:
    results, _ = run_sweep(CONFIG, sample_sweep(CONFIG, [wall], 30, seed=11))
    r = results[0]
    assert r.docked.all(), r.outcome
    assert np.abs(r.distance_error_mm).max() < 10.0
    assert not r.collided.any()
    if wall == "L":
        assert np.abs(r.front_error_mm).max() < 15.0


def test_a_lagging_robot_is_scored_at_rest() -> None:
    """Final errors come from the pose at rest: a robot whose motors lag 0.5 s (our controller
    tuned for them) coasts for seconds after its stop, longer than rest_time_s (1 s); its
    trial waits for the coast (Drive.coast_time_s), so a longer rest_time_s changes nothing,
    and at the L corner the coast the stop rule predicted is the one the robot drove (front
    error within 6 mm; scored 1 s after the stop it was 15 mm short)."""
    from nodes.common.config import merge
    from nodes.sim.simulator import Simulator, rest_limit_s, trial_rest_limit_s
    from pipeline.tune import tuned_controller

    motors = {"time_constant_s": 0.5}
    robot = {"left_motor": motors, "right_motor": motors, "actuation_delay_s": 0.04}
    untuned = config_from_mapping({"sim": {"robot": robot}})
    lagging = config_from_mapping(
        merge({"sim": {"robot": robot}}, tuned_controller(untuned.sim.robot))
    )
    longer = dataclasses.replace(lagging, sim=dataclasses.replace(lagging.sim, rest_time_s=8.0))
    trials = sample_sweep(lagging, ["L"], 3, seed=0)[0]
    runs = [
        Engine(c.sim, c.controller("default"), c.wheel_loops("default")).run(trials)
        for c in (lagging, longer)
    ]
    assert all(runs[0].docked), runs[0].outcome
    for name in ("distance_error_mm", "angle_error_rad", "front_error_mm", "docking_distance_mm"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name)), name
    assert np.abs(runs[0].front_error_mm).max() < 6.0
    coast = 0.04 + 0.5 * np.log(20.0 / 0.05)
    sim = Simulator(lagging.sim, "L", np.zeros((1, 3)), np.array([7]))
    assert rest_limit_s(lagging.sim, sim.drive)[0] == pytest.approx(coast)
    assert trial_rest_limit_s(lagging.sim, 7) == pytest.approx(coast)
    built_in = Simulator(CONFIG.sim, "L", np.zeros((1, 3)), np.array([7])).drive
    assert rest_limit_s(CONFIG.sim, built_in)[0] == CONFIG.sim.rest_time_s  # coasts in 0.48 s


def test_drawn_motors_set_each_trial_s_rest_limit() -> None:
    """A profile's motor spread draws each trial's lag: the ROS trial runner's wait
    (trial_rest_limit_s, from the trial's seed) is the engine's for that trial."""
    from nodes.sim.simulator import Simulator, rest_limit_s, trial_rest_limit_s

    spread = config_from_mapping(
        {
            "sim": {
                "robot": {
                    "left_motor": {"time_constant_s": 0.5},
                    "right_motor": {"time_constant_s": 0.5},
                    "motor_spread": {"time_constant_sigma": 0.3},
                }
            }
        }
    )
    seeds = np.array([3, 4, 5])
    drive = Simulator(spread.sim, "straight", np.zeros((3, 3)), seeds).drive
    limits = rest_limit_s(spread.sim, drive)
    assert len(set(limits.round(6))) == 3
    assert [trial_rest_limit_s(spread.sim, int(s)) for s in seeds] == pytest.approx(limits)


def test_legacy_preset_stops_inside_ten_percent() -> None:
    results, _ = run_sweep(CONFIG, sample_sweep(CONFIG, ["straight"], 20, seed=2), "legacy")
    r = results[0]
    assert r.docked.all()
    band = 0.1 * r.trials.distance_setpoint_mm
    # the legacy rule stops as soon as the (filtered) estimate is inside +-10 %
    assert (np.abs(r.distance_error_mm) < band + 10.0).all()


def test_trials_respect_sampling_ranges_and_clearance() -> None:
    sets = sample_sweep(CONFIG, ["straight", "L"], 500, seed=1)
    for s in sets:
        assert s.distance_mm.min() >= 250 and s.distance_mm.max() <= 850
        assert np.abs(s.angle_rad).max() <= 0.45
        assert (np.abs(s.angle_rad) > 0.3).any()
        assert s.base_speed_rad_s.min() >= 2.5 and s.base_speed_rad_s.max() <= 2.8
    assert np.isnan(sets[0].front_setpoint_mm).all()
    assert sets[1].front_setpoint_mm.min() >= 150 and sets[1].front_setpoint_mm.max() <= 400


def test_a_robot_that_loses_the_wall_stops() -> None:
    short = dataclasses.replace(CONFIG.sim.world, straight_wall_end_x_mm=300.0)
    sim = dataclasses.replace(CONFIG.sim, world=short)
    trials = sample_sweep(CONFIG, ["straight"], 3, seed=1)[0]
    trials.distance_mm[:] = 800.0  # far from every setpoint: it cannot dock in 300 mm
    trials.distance_setpoint_mm[:] = 300.0
    r = Engine(sim, CONFIG.default_controller, CONFIG.wheels).run(trials)
    assert set(r.outcome) == {"wall_lost"}


def test_l_starts_lie_a_sampled_distance_before_the_end_wall() -> None:
    config = AgvConfig()
    straight, corner = sample_sweep(config, ["straight", "L"], 200, 4)
    assert (straight.start_x_mm == 0).all() and np.isnan(
        straight.end_wall_ahead_mm(config.sim.world)
    ).all()
    ahead = corner.end_wall_ahead_mm(config.sim.world)
    low, high = config.trials.end_wall_ahead_mm
    assert ahead.min() >= low and ahead.max() <= high and np.ptp(ahead) > 0.8 * (high - low)
    assert np.allclose(corner.pose()[:, 0], config.sim.world.end_wall_x_mm - ahead)
    with pytest.raises(ConfigError, match="trials.end_wall_ahead_mm"):
        config_from_mapping({"trials": {"end_wall_ahead_mm": [3000, 8500]}})


# a legacy script's loop (rides_500_2's logged step lengths, coarsely): steps of 2-60 ms
STEPS_S = (0.002, 0.003, 0.008, 0.009, 0.0135, 0.014, 0.019, 0.024, 0.032, 0.04, 0.06)


def _jittered(steps=STEPS_S, **legacy: object) -> AgvConfig:
    """The legacy preset as a ride replay runs it (no monitor) with ``steps`` drawn."""
    controllers = {"legacy": {"monitor": {"enabled": False}, **legacy}}
    sim = {"control_rate_hz": 65.0, "loop_step_quantiles_s": list(steps)}
    return config_from_mapping({"sim": sim, "controllers": controllers})


def _legacy_engine(config: AgvConfig, max_retries: int = 0) -> Engine:
    return Engine(
        config.sim, config.controller("legacy"), config.wheel_loops("legacy"), "pololu", max_retries
    )


def test_jittered_steps_are_drawn_from_their_quantiles_per_trial_and_step() -> None:
    from nodes.sim.noise import CounterNoise
    from nodes.sim.simulator import loop_steps_s

    noise = CounterNoise(np.arange(4000))
    steps = loop_steps_s(STEPS_S, noise, np.zeros(4000, dtype=np.int64))
    assert steps.min() >= STEPS_S[0] and steps.max() <= STEPS_S[-1]
    # each tenth of the draws between two neighbouring quantiles (10 % apart)
    deciles = np.quantile(steps, np.linspace(0.0, 1.0, len(STEPS_S)))
    assert np.allclose(deciles[1:-1], STEPS_S[1:-1], atol=0.0015)
    # a pure function of the trial's seed and its step: the same alone, another at step 1
    alone = loop_steps_s(STEPS_S, noise.subset(np.array([7])), np.zeros(1, dtype=np.int64))
    assert alone[0] == steps[7]
    later = loop_steps_s(STEPS_S, noise, np.ones(4000, dtype=np.int64))
    assert not np.array_equal(later, steps)
    # two quantiles: uniform between them
    two = loop_steps_s((0.01, 0.03), noise, np.zeros(4000, dtype=np.int64))
    assert 0.0195 < two.mean() < 0.0205 and two.min() >= 0.01 and two.max() <= 0.03


@pytest.mark.parametrize(
    ("steps", "culprit"),
    [([0.01], "at least 2"), ([0.01, -0.02], "> 0"), ([0.02, 0.01], "not decrease")],
)
def test_bad_loop_steps_name_the_field(steps: list, culprit: str) -> None:
    with pytest.raises(ConfigError, match=f"loop_step_quantiles_s.*{culprit}"):
        config_from_mapping({"sim": {"loop_step_quantiles_s": steps}})


def test_a_jittered_loop_runs_each_trial_on_its_own_clock() -> None:
    """Each step of a trial draws its own length: batches of 1, 2 and 5 and a refilled
    batch give every trial the result it has alone (an (N,) step broadcast against a
    robot's (N, 2) wheels would mix them), its times are no multiples of one step, and the
    same trials at one step length end elsewhere; without noise there is no jitter."""
    config = _jittered()
    engine = _legacy_engine(config)
    trials = sample_sweep(config, ["straight"], 5, seed=2)[0]
    whole = engine.run(trials)
    alone = [engine.run(trials.subset(np.array([i]))) for i in range(5)]
    for name in ("docking_time_s", "docking_distance_mm", "distance_error_mm"):
        single = np.array([getattr(a, name)[0] for a in alone])
        assert np.array_equal(getattr(whole, name), single), name
        pairs = np.concatenate(
            [
                getattr(engine.run(trials.subset(np.arange(k, min(k + 2, 5)))), name)
                for k in (0, 2, 4)
            ]
        )
        assert np.array_equal(pairs, single), name
        assert np.array_equal(getattr(engine.run(trials, batch=2), name), single), name
    assert [a.outcome[0] for a in alone] == whole.outcome
    steps = whole.docking_time_s * config.sim.control_rate_hz
    assert not np.allclose(steps, np.round(steps))
    plain = dataclasses.replace(
        config, sim=dataclasses.replace(config.sim, loop_step_quantiles_s=())
    )
    fixed = _legacy_engine(plain).run(trials)
    assert not np.array_equal(fixed.docking_distance_mm, whole.docking_distance_mm)
    quiet = run_sweep(config, [trials], controller="legacy", noise=False)[0][0]
    assert np.array_equal(
        quiet.docking_distance_mm,
        run_sweep(plain, [trials], controller="legacy", noise=False)[0][0].docking_distance_mm,
    )


def test_a_jittered_loop_keeps_its_time_limit() -> None:
    """A trial that never docks ends at its time limit, whatever its step count."""
    config = _jittered(distance_pid={"kp": 0.0})  # (no angle setpoint: never closes in)
    config = dataclasses.replace(config, sim=dataclasses.replace(config.sim, max_time_s=3.0))
    result = _legacy_engine(config).run(sample_sweep(config, ["straight"], 2, seed=1)[0])
    assert result.outcome == ["timeout", "timeout"]
    assert np.array_equal(result.docking_time_s, [3.0, 3.0])


@pytest.mark.parametrize("case", ["default", "monitor", "retries"])
def test_a_jittered_loop_is_refused_where_a_controller_counts_whole_steps(case: str) -> None:
    config = _jittered()
    with pytest.raises(ConfigError, match="loop_step_quantiles_s.*legacy preset"):
        if case == "default":
            _engine_for(config, "default")
        elif case == "monitor":
            _legacy_engine(_jittered(monitor={"enabled": True}))
        else:
            _legacy_engine(config, max_retries=1)


def _engine_for(config: AgvConfig, controller: str) -> Engine:
    return Engine(config.sim, config.controller(controller), config.wheel_loops(controller))


def test_a_time_grid_samples_each_trial_on_its_own_clock() -> None:
    from nodes.sim.engine import TimeGrid

    grid = TimeGrid(3, [0.5, 1.0, 1.5])
    assert [(r.tolist(), k.tolist()) for r, k in grid.due(np.array([0.4, 0.5, 1.2]))] == [
        ([1, 2], [0, 0]),
        ([2], [1]),
    ]
    assert grid.left().tolist() == [[True] * 3, [False, True, True], [False, False, True]]
    assert [(r.tolist(), k.tolist()) for r, k in grid.due(np.array([2.0, 0.9, 1.3]))] == [
        ([0], [0]),
        ([0], [1]),
        ([0], [2]),
    ]
    assert not list(grid.due(np.array([3.0, 0.95, 1.4])))


def test_the_calibration_s_features_follow_each_trial_s_own_clock() -> None:
    """agv-sim calibrate's wheel features and tracks (pipeline.calibrate WheelFeatures) and
    its report's traces, recorded from a batch of jittered trials, are each trial's alone."""
    from pipeline.calibrate import WheelFeatures
    from pipeline.calibration_figures import Traces

    config = _jittered()
    engine = _legacy_engine(config)
    trials = sample_sweep(config, ["straight"], 3, seed=8)[0]

    def record(part):  # (features, traces) of a run of ``part``
        features, traces = WheelFeatures(len(part)), Traces(len(part), 12.0)

        def both(rec) -> None:
            features(rec)
            traces(rec)

        engine.run(part, recorder=both)
        return features, traces

    whole = record(trials)
    for i in range(3):
        alone = record(trials.subset(np.array([i])))
        for name in ("peak", "moving_s"):
            assert np.array_equal(getattr(whole[0], name)[i], getattr(alone[0], name)[0]), name
        for name in ("track", "cruise", "cruise_sd", "turn_sd"):
            got, want = getattr(whole[0], name)()[i], getattr(alone[0], name)()[0]
            assert np.array_equal(got, want, equal_nan=True), name
        assert np.array_equal(whole[1].values[i], alone[1].values[0], equal_nan=True)
