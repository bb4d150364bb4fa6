import math

import numpy as np
import pytest

from nodes.common.errors import ConfigError
from nodes.sim.noise import CounterNoise, LookaheadNoise
from nodes.sim.robot import Drive, MotorConfig, RobotConfig, arc_step, motor_steady_speed
from nodes.sim.sensors import RangeSensorConfig, range_readings, valid_or_nan
from nodes.sim.world import WorldConfig, build_segments, polygon_hits_walls, raycast


def test_arc_step_follows_the_circle() -> None:
    # v = 100 mm/s, w = 0.5 rad/s: radius 200 mm around (0, 200) starting at the origin
    pose = arc_step(np.zeros((1, 3)), np.array([100.0]), np.array([0.5]), 2.0)[0]
    assert pose[0] == pytest.approx(200 * math.sin(1.0))
    assert pose[1] == pytest.approx(200 * (1 - math.cos(1.0)))
    assert pose[2] == pytest.approx(1.0)
    # many small steps land on the same point as one exact step
    p = np.zeros((1, 3))
    for _ in range(100):
        p = arc_step(p, np.array([100.0]), np.array([0.5]), 0.02)
    assert np.allclose(p[0], pose, atol=1e-9)


def test_arc_step_straight_line() -> None:
    pose = arc_step(np.array([[0.0, 0.0, 0.3]]), np.array([100.0]), np.array([0.0]), 1.0)[0]
    assert pose[:2] == pytest.approx([100 * math.cos(0.3), 100 * math.sin(0.3)])


def test_motor_dead_zone_and_gain() -> None:
    cfg = MotorConfig(dead_zone_pwm=450.0, gain_rad_s_per_pwm=0.5, max_speed_rad_s=20.0)
    out = motor_steady_speed(np.array([0.0, 440.0, 455.0, -455.0, 1000.0]), cfg)
    assert out.tolist() == [0.0, 0.0, 2.5, -2.5, 20.0]


def test_drive_first_order_lag_and_path() -> None:
    drive = Drive(RobotConfig(), np.zeros((1, 3)))
    pwm = np.array([[480.0 + 5.0, 450.0 + 5.0]])  # both wheels 2.5 rad/s steady
    for _ in range(200):
        drive.step(pwm, 0.01)
    assert drive.wheel_rad_s[0] == pytest.approx([2.5, 2.5], abs=1e-6)
    assert drive.pose[0, 1] == pytest.approx(0.0, abs=1e-9)
    # path: 2 s at 2.5 rad/s * 47.3 mm minus the lag's 0.08 s of start-up
    assert drive.path_mm[0] == pytest.approx(47.3 * 2.5 * (2.0 - 0.08), rel=1e-3)


def test_raycast_hits_nearest_segment() -> None:
    segments = build_segments(WorldConfig(end_wall_x_mm=1000.0), "L")
    origins = np.array([[0.0, -300.0], [0.0, -300.0], [0.0, -300.0]])
    dirs = np.array([[0.0, 1.0], [1.0, 0.0], [-1.0, 0.0]])
    assert raycast(origins, dirs, segments).tolist() == [300.0, 1000.0, math.inf]


def test_collision_detection() -> None:
    segments = build_segments(WorldConfig(), "straight")
    square = np.array(
        [
            [[0, -100], [100, -100], [100, 10], [0, 10]],
            [[0, -300], [100, -300], [100, -10], [0, -10]],
        ],
        dtype=float,
    )
    assert polygon_hits_walls(square, segments).tolist() == [True, False]


def test_polygon_contact_screen_gives_the_edge_test_s_answer() -> None:
    """polygon_hits_walls answers polygons clearly off every wall's line without the
    edge-by-edge test; on footprints all around both worlds (many touching, some with a
    corner exactly on a wall's line) it must give exactly that test's answer."""
    from nodes.sim.robot import to_world
    from nodes.sim.world import segments_intersect

    footprint = RobotConfig().footprint()
    rng = np.random.default_rng(5)
    n = 4000
    pose = np.column_stack(
        [rng.uniform(-1600, 4200, n), rng.uniform(-600, 100, n), rng.uniform(-np.pi, np.pi, n)]
    )
    pose[:50, 1], pose[:50, 2] = -150.0, 0.0  # long sides exactly on the side wall's line
    corners = to_world(pose, footprint)
    following = np.concatenate([corners[:, 1:], corners[:, :1]], axis=1)
    for wall in ("straight", "L"):
        segments = build_segments(WorldConfig(), wall)
        exact = segments_intersect(corners, following, segments).any(axis=-1)
        assert 500 < exact.sum() < n - 500
        assert polygon_hits_walls(corners, segments).tolist() == exact.tolist()


def test_range_noise_quantisation_and_dropouts() -> None:
    cfg = RangeSensorConfig(noise_sigma_mm=3.0, dropout_probability=0.1, spike_probability=0.0)
    noise = CounterNoise(np.arange(2000))
    true = np.full((2000, 4), 400.0)
    r = range_readings(true, cfg, noise, 10, 3)
    valid = valid_or_nan(r, cfg.min_range_mm, cfg.max_range_mm)
    ok = np.isfinite(valid)
    assert 0.85 < ok.mean() < 0.95
    assert np.all(r[ok] == np.round(r[ok]))
    assert np.std(r[ok]) == pytest.approx(3.0, rel=0.1)
    assert set(np.unique(r[~ok])) <= {0.0, cfg.max_range_mm}


def test_each_range_sensor_reads_its_gain_and_offset_of_the_true_range() -> None:
    exact = dict(noise_sigma_mm=0.0, dropout_probability=0.0, spike_probability=0.0)
    cfg = RangeSensorConfig(gain=(1.0, 1.0, 0.94, 0.97), offset_mm=(0.0, 5.0, 25.0, 15.0), **exact)
    true = np.array([[300.0, 300.0, 700.0, 100.0]])
    r = range_readings(true, cfg, CounterNoise(np.arange(1)), 10, 0)
    assert r[0].tolist() == [300.0, 305.0, 683.0, 112.0]  # 0.94 x 700 + 25, 0.97 x 100 + 15
    plain = range_readings(true, RangeSensorConfig(**exact), CounterNoise(np.arange(1)), 10, 0)
    assert plain[0].tolist() == true[0].tolist()


@pytest.mark.parametrize(
    "fields, culprit",
    [
        ({"gain": (1.0, 1.0, 0.0, 1.0)}, "gain"),
        ({"gain": (1.0, 1.0)}, "gain"),
        ({"offset_mm": (0.0, 0.0, float("nan"), 0.0)}, "offset_mm"),
    ],
)
def test_a_range_sensor_s_gain_and_offset_are_checked(fields: dict, culprit: str) -> None:
    with pytest.raises(ConfigError, match=culprit):
        RangeSensorConfig(**fields)


def test_counter_noise_does_not_depend_on_the_batch() -> None:
    alone = CounterNoise([42]).normal(3, 17, 4)
    batch = CounterNoise([7, 42, 9]).normal(3, 17, 4)
    assert np.array_equal(alone[0], batch[1])


def test_lookahead_noise_draws_exactly_the_counter_noise() -> None:
    """The ROS simulator's block-wise draws equal CounterNoise's, bit for bit, for every
    stream shape it uses, including a counter that repeats (the held first sample) and one
    that jumps past the block."""
    for seed in (0, 7, 2**63 + 5):
        plain, ahead = CounterNoise([seed]), LookaheadNoise([seed], block=16)
        for counter in [*range(40), 39, 39, 200, 201]:
            for stream, channels in ((10, 4), (110, 12), (210, 4), (30, 360), (40, 2)):
                assert np.array_equal(
                    plain.normal(stream, counter, channels),
                    ahead.normal(stream, counter, channels),
                )
                assert np.array_equal(
                    plain.uniform(stream, counter, channels),
                    ahead.uniform(stream, counter, channels),
                )
    with pytest.raises(ValueError, match="one trial"):
        LookaheadNoise([1, 2])


def test_default_tof_noise_is_as_harsh_as_the_legacy_logs() -> None:
    """DESIGN: after the 5-sample median the legacy side readings keep sigma ~2 mm."""
    from nodes.control.filters import MedianFilter

    cfg = RangeSensorConfig()
    noise = CounterNoise(np.arange(300))
    median = MedianFilter(300, 1, 5)
    out = []
    for k in range(200):
        r = valid_or_nan(
            range_readings(np.full((300, 1), 400.0), cfg, noise, 10, k),
            cfg.min_range_mm,
            cfg.max_range_mm,
        )
        median.push(r, np.isfinite(r))
        out.append(median.value()[:, 0].copy())
    assert 1.9 <= np.std(np.array(out)[10:]) <= 2.2


def test_the_pwm_reaches_the_motors_after_the_actuation_delay() -> None:
    """robot.actuation_delay_s: whole control steps of dead time between the motor driver
    and the motors, per trial (a new trial's line is empty); 0 (the built-in robot): at once."""
    from dataclasses import replace

    from nodes.sim.simulator import SimConfig, Simulator

    base = SimConfig(noise=False)
    delayed = replace(base, robot=replace(base.robot, actuation_delay_s=3.4 / 50.0))
    assert base.robot.actuation_delay_s == 0.0 and base.control_rate_hz == 50.0
    pose = np.array([[0.0, -1500.0, 0.0]])

    def speeds(config: SimConfig, steps: int) -> list:
        sim = Simulator(config, "straight", pose, np.array([0]))
        out = []
        for _ in range(steps):
            sim.step(np.array([[800.0, 800.0]]), config.dt_s)
            out.append(float(sim.drive.wheel_rad_s[0, 0]))
        return out

    now, later = speeds(base, 6), speeds(delayed, 6)
    assert now[0] > 0.0
    assert later[:3] == [0.0, 0.0, 0.0]  # 3.4 steps: 3 steps late
    assert later[3:] == pytest.approx(now[:3])
    # a new trial placed in a slot starts with nothing on its way
    sim = Simulator(delayed, "straight", pose, np.array([0]))
    sim.step(np.array([[800.0, 800.0]]), delayed.dt_s)
    sim.place(np.array([True]), pose, np.array([1]))
    for _ in range(3):
        sim.step(np.array([[0.0, 0.0]]), delayed.dt_s)
        assert sim.drive.wheel_rad_s[0, 0] == 0.0


def test_the_motor_drivers_ramp_limits_how_fast_the_pwm_grows() -> None:
    """robot.pwm_slew_per_s: the PWM at the motors grows by at most the rate per second in
    the direction it had; a fall, a stop and a reversal pass at once; a new trial starts
    from 0; 0 (the built-in robot): no ramp."""
    from dataclasses import replace

    from nodes.sim.simulator import SimConfig, Simulator

    base = SimConfig(noise=False)
    assert base.robot.pwm_slew_per_s == 0.0
    ramped = replace(base, robot=replace(base.robot, pwm_slew_per_s=10000.0))
    step = 10000.0 * base.dt_s  # 200 PWM per 50 Hz step
    pose = np.array([[0.0, -1500.0, 0.0]])
    sim = Simulator(ramped, "straight", pose, np.array([0]))
    seen = []
    for left in (800.0, 800.0, 800.0, 800.0, 800.0, 300.0, -800.0, -800.0, 0.0, 600.0):
        sim.step(np.array([[left, 0.0]]), base.dt_s)
        seen.append(float(sim._at_motors[0, 0]))
    assert seen == pytest.approx(
        [step, 2 * step, 3 * step, 4 * step, 800.0, 300.0, -step, -2 * step, 0.0, step]
    )
    sim.place(np.array([True]), pose, np.array([1]))
    sim.step(np.array([[800.0, 800.0]]), base.dt_s)
    assert sim._at_motors[0].tolist() == pytest.approx([step, step])
    # without a ramp the motors get the command as it is
    plain = Simulator(base, "straight", pose, np.array([0]))
    plain.step(np.array([[800.0, -800.0]]), base.dt_s)
    fast = plain.drive.wheel_rad_s[0].copy()
    sim = Simulator(ramped, "straight", pose, np.array([0]))
    sim.step(np.array([[800.0, -800.0]]), base.dt_s)
    assert (np.abs(sim.drive.wheel_rad_s[0]) < np.abs(fast)).all()


def test_the_wheels_speed_noise_is_a_trials_own_stationary_process() -> None:
    """robot.speed_noise_rad_s: each driven wheel's steady speed disturbed by an
    Ornstein-Uhlenbeck process of that standard deviation and speed_noise_time_s's
    correlation, from the trial's seed and its own steps (the same in any batch, after a
    place), none on an undriven wheel, none without noise or at 0."""
    from dataclasses import replace

    from nodes.sim.simulator import SimConfig, Simulator, SpeedNoise

    base = SimConfig()
    noisy = replace(base, robot=replace(base.robot, speed_noise_rad_s=0.8, speed_noise_time_s=0.2))
    n, steps = 400, 300
    process = SpeedNoise(noisy.robot, n, noisy.dt_s)
    noise = CounterNoise(np.arange(n))
    draws = np.array([process.step(noise) for _ in range(steps)])  # (steps, n, 2)
    assert draws.std() == pytest.approx(0.8, rel=0.05)
    keep = math.exp(-noisy.dt_s / 0.2)
    lag1 = np.mean(draws[1:] * draws[:-1]) / np.mean(draws**2)
    assert lag1 == pytest.approx(keep, abs=0.02)
    assert abs(np.corrcoef(draws[:, :, 0].ravel(), draws[:, :, 1].ravel())[0, 1]) < 0.05
    assert SpeedNoise(base.robot, n, base.dt_s).step(noise) is None

    pose = np.zeros((3, 3))
    pose[:, 1] = -1500.0
    pwm = np.array([[700.0, 700.0], [700.0, 0.0], [700.0, 700.0]])

    def run(config: SimConfig, seeds: np.ndarray, rows: slice) -> np.ndarray:
        sim = Simulator(config, "straight", pose[rows], seeds)
        out = []
        for _ in range(50):
            sim.step(pwm[rows], config.dt_s)
            out.append(sim.drive.wheel_rad_s.copy())
        return np.array(out)

    together = run(noisy, np.array([5, 6, 7]), slice(0, 3))
    alone = run(noisy, np.array([7]), slice(2, 3))
    assert np.array_equal(together[:, 2], alone[:, 0])
    quiet = run(base, np.array([5, 6, 7]), slice(0, 3))
    assert not np.allclose(together[:, 0], quiet[:, 0])
    assert np.array_equal(together[:, 1, 1], quiet[:, 1, 1])  # the undriven wheel
    assert np.array_equal(run(noisy.without_noise(), np.array([5, 6, 7]), slice(0, 3)), quiet)
    # a trial placed in a used slot starts its process afresh, as a trial alone does
    sim = Simulator(noisy, "straight", pose[2:3], np.array([3]))
    for _ in range(20):
        sim.step(pwm[2:3], noisy.dt_s)
    sim.place(np.array([True]), pose[2:3], np.array([7]))
    replaced = []
    for _ in range(50):
        sim.step(pwm[2:3], noisy.dt_s)
        replaced.append(sim.drive.wheel_rad_s.copy())
    assert np.array_equal(np.array(replaced)[:, 0], alone[:, 0])


def test_the_speed_noise_moves_a_wheel_by_at_most_its_own_speed_and_on_average_not_at_all() -> None:
    """Drive.wheel_response: a driven wheel's steady speed disturbed by at most that speed
    either way (between 0 and twice it), so that the disturbance has zero mean at any speed; a
    wheel barely above its dead zone is not pushed on (cut at 0 on one side only, a disturbance
    of 1 rad/s sd would have driven it at about 0.4 rad/s on average)."""
    robot = RobotConfig(
        left_motor=MotorConfig(450.0, 0.1, 0.08), right_motor=MotorConfig(450.0, 0.1, 0.08)
    )
    n = 20000
    rng = np.random.default_rng(3)
    disturbance = rng.standard_normal((n, 2))  # (sd 1 rad/s)
    pwm = np.tile([[452.0, 480.0]], (n, 1))  # steady 0.2 and 3.0 rad/s
    drive = Drive(robot, np.zeros((n, 3)))
    steady, _ = drive.wheel_response(pwm, 100.0, disturbance)  # (long enough to reach it)
    assert steady[:, 0].min() >= 0.0 and steady[:, 0].max() <= 0.4 + 1e-9
    assert steady[:, 0].mean() == pytest.approx(0.2, abs=0.005)
    assert steady[:, 1].mean() == pytest.approx(3.0, abs=0.03)
    assert steady[:, 1].std() == pytest.approx(1.0, abs=0.03)  # (3 sd from 0: barely cut)
    undriven, _ = drive.wheel_response(np.zeros((n, 2)), 100.0, disturbance)
    assert np.array_equal(undriven, np.zeros((n, 2)))
