import numpy as np
import pytest
from simple_pid import PID as OraclePID

from nodes.common.config import from_mapping
from nodes.common.errors import ConfigError
from nodes.control.pid import PID, PIDConfig


@pytest.mark.parametrize("seed", range(5))
def test_matches_simple_pid_on_random_sequences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    kp, ki, kd = rng.uniform(0, 5, 3)
    lo, hi = -rng.uniform(0.5, 20), rng.uniform(0.5, 20)
    oracle = OraclePID(kp, ki, kd, setpoint=0.0, sample_time=None, output_limits=(lo, hi))
    ours = PID(PIDConfig(kp, ki, kd, lo, hi), 1)
    for _ in range(300):
        setpoint = rng.uniform(-3, 3)
        measurement = rng.uniform(-3, 3)
        dt = rng.uniform(0.001, 0.1)
        oracle.setpoint = setpoint
        expected = oracle(measurement, dt=dt)
        got = ours(np.array([setpoint]), np.array([measurement]), dt)[0]
        assert got == pytest.approx(expected, abs=1e-9)


def test_hand_computed_steps() -> None:
    pid = PID(PIDConfig(2.0, 1.0, 0.5, -10.0, 10.0), 1)
    # error 1 -> P 2, I 1*1*0.1 = 0.1, D 0 on the first call
    assert pid(np.array([1.0]), np.array([0.0]), 0.1)[0] == pytest.approx(2.1)
    # measurement 0 -> 0.5: error 0.5 -> P 1, I 0.1 + 0.05, D -0.5 * 0.5 / 0.1 = -2.5
    assert pid(np.array([1.0]), np.array([0.5]), 0.1)[0] == pytest.approx(1.0 + 0.15 - 2.5)


def test_the_first_step_after_arm_integrates_over_first_dt() -> None:
    """simple-pid times its first step from its creation: with the legacy script's pause
    before that step (first_dt_s), the first integral covers the whole pause."""
    pid = PID(PIDConfig(2.0, 1.0, 0.5, -10.0, 10.0, first_dt_s=2.0), 2)
    one, zero = np.array([1.0, 1.0]), np.zeros(2)
    active = np.array([True, False])
    # P 2 + I 1 * 1 * 2.0 on the first step (robot 1 inactive: it stays armed)
    np.testing.assert_allclose(pid(one, zero, 0.1, active=active), [4.0, 0.0])
    np.testing.assert_allclose(pid(one, zero, 0.1), [2.0 + 2.1, 2.0 + 2.0])
    pid.reset(np.array([True, True]))  # a reset (a wheel told to stand) is no first step
    np.testing.assert_allclose(pid(one, zero, 0.1), [2.1, 2.1])
    pid.arm(np.array([False, True]))  # a trial starts for robot 1
    np.testing.assert_allclose(pid(one, zero, 0.1), [2.2, 4.0])
    with pytest.raises(ConfigError, match="first_dt_s"):
        from_mapping(PIDConfig, {"first_dt_s": -1.0}, "pid")


def test_integral_is_clamped_to_output_limits() -> None:
    pid = PID(PIDConfig(0.0, 10.0, 0.0, -1.0, 1.0), 1)
    for _ in range(100):
        pid(np.array([5.0]), np.array([0.0]), 0.1)
    assert pid.integral[0] == 1.0
    # anti-windup: one step of opposite error leaves the limit at once
    assert pid(np.array([-5.0]), np.array([0.0]), 0.1)[0] < 1.0


def test_integral_limit_holds_the_integral_within_it_and_the_output_limits() -> None:
    """integral_limit: the integral stays within ±limit (inside the output limits), so a
    long error winds it up no further and it unwinds at once when the error turns; P still
    reaches the output limits. 0 is the output limits alone; a limit beyond them changes
    nothing."""
    limited = PID(PIDConfig(1.0, 10.0, 0.0, -20.0, 20.0, integral_limit=0.5), 2)
    plain = PID(PIDConfig(1.0, 10.0, 0.0, -20.0, 20.0), 2)
    for _ in range(100):
        out = limited(np.array([2.0, -3.0]), np.zeros(2), 0.1)
        plain(np.array([2.0, -3.0]), np.zeros(2), 0.1)
    assert limited.integral.tolist() == [0.5, -0.5]
    assert out.tolist() == [2.5, -3.5]
    assert plain.integral.tolist() == [20.0, -20.0]
    out = limited(np.array([-0.1, 0.1]), np.zeros(2), 0.1)
    assert out.tolist() == pytest.approx([-0.1 + 0.4, 0.1 - 0.4])
    wide = PID(PIDConfig(1.0, 10.0, 0.0, -1.0, 1.0, integral_limit=5.0), 1)
    for _ in range(10):
        wide(np.array([2.0]), np.zeros(1), 0.1)
    assert wide.integral.tolist() == [1.0]
    # per column: the first of two configurations limited, the second not
    pair = PID([PIDConfig(1.0, 10.0, 0.0, -20.0, 20.0, 0.0, 0.5), PIDConfig(1.0, 10.0)], 1)
    for _ in range(10):
        pair(np.full((1, 2), 2.0), np.zeros((1, 2)), 0.1)
    assert pair.integral.tolist() == [[0.5, 1.0]]
    with pytest.raises(ConfigError, match="integral_limit"):
        from_mapping(PIDConfig, {"integral_limit": -1.0})


def test_reset_forgets_integral_and_derivative() -> None:
    pid = PID(PIDConfig(1.0, 1.0, 1.0, -100.0, 100.0), 2)
    pid(np.array([1.0, 1.0]), np.array([0.0, 0.0]), 0.1)
    pid.reset(np.array([True, False]))
    assert pid.integral.tolist() == [0.0, pytest.approx(0.1)]
    assert pid.has_last.tolist() == [False, True]


def test_inactive_robots_hold_state_and_output_zero() -> None:
    pid = PID(PIDConfig(1.0, 1.0, 0.0, -100.0, 100.0), 2)
    out = pid(np.array([1.0, 1.0]), np.zeros(2), 0.1, active=np.array([True, False]))
    assert out.tolist() == [pytest.approx(1.1), 0.0]
    assert pid.integral[1] == 0.0


def test_conditional_integration_holds_integral() -> None:
    pid = PID(PIDConfig(0.0, 1.0, 0.0, -100.0, 100.0), 1)
    pid(np.array([1.0]), np.zeros(1), 0.1, integrate=np.array([False]))
    assert pid.integral[0] == 0.0


def test_bad_limits_and_dt_are_rejected() -> None:
    with pytest.raises(ConfigError, match="output_min"):
        PIDConfig(1.0, 0.0, 0.0, 1.0, -1.0)
    with pytest.raises(ConfigError, match="distance_pid.output_min"):
        from_mapping(PIDConfig, {"output_min": 2.0, "output_max": 1.0}, "distance_pid")
    with pytest.raises(ValueError, match="dt_s"):
        PID(PIDConfig(), 1)(np.zeros(1), np.zeros(1), 0.0)


def test_columns_of_configurations_match_separate_loops() -> None:
    """PID over a sequence of configurations: column j is exactly a loop of config j,
    with per-loop activity, conditional integration and resets of robots or single loops."""
    configs = [PIDConfig(5.0, 5.0, 0.1, -1000.0, 1000.0), PIDConfig(0.3, 2.0, 0.0, -0.5, 2.0)]
    rng = np.random.default_rng(11)
    both = PID(configs, 4)
    single = [PID(c, 4) for c in configs]
    for step in range(300):
        setpoint = rng.uniform(-3, 3, (4, 2))
        measurement = rng.uniform(-3, 3, (4, 2))
        active = rng.uniform(size=(4, 2)) > 0.2
        integrate = rng.uniform(size=(4, 2)) > 0.5
        dt = float(rng.uniform(0.001, 0.1))
        if step % 40 == 39:
            loops = rng.uniform(size=(4, 2)) > 0.5
            both.reset(loops)
            for j, pid in enumerate(single):
                pid.reset(loops[:, j])
        got = both(setpoint, measurement, dt, active=active, integrate=integrate)
        for j, pid in enumerate(single):
            expected = pid(
                setpoint[:, j],
                measurement[:, j],
                dt,
                active=active[:, j],
                integrate=integrate[:, j],
            )
            assert got[:, j].tolist() == expected.tolist()
