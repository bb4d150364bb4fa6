import numpy as np
import pytest

from nodes.common.errors import ConfigError
from nodes.control.docking import DockingConfig, DockingController, DockingTargets, Phase


def _controller(n: int = 1, **overrides: object) -> DockingController:

    ctrl = DockingController(DockingConfig().with_values(**overrides), n)
    targets = DockingTargets(
        np.full(n, 500.0), np.full(n, 2.6), np.ones(n, bool), np.full(n, 300.0)
    )
    ctrl.start(targets, np.ones(n, bool))
    return ctrl


def test_front_reading_needs_both_forward_sensors_to_agree() -> None:
    ctrl = _controller(3)
    forward = np.array([[800.0, 805.0], [600.0, np.nan], [400.0, 900.0]])
    front = ctrl._front_reading(forward, np.zeros(3))
    assert front[0] == pytest.approx(802.5)
    assert np.isnan(front[1]) and np.isnan(front[2])


def test_estimator_dead_reckons_the_front_distance_between_samples() -> None:
    ctrl = _controller()
    side = np.array([[350.0, 350.0]])  # parallel, distance 350 + 150 = 500 mm
    wheels = np.array([[2.6, 2.6]])
    _, first = ctrl.step(side, np.array([[1000.0, 1000.0]]), wheels, 0.02)
    assert first.front_distance_mm[0] == pytest.approx(1000.0)
    _, second = ctrl.step(side, np.array([[np.nan, np.nan]]), wheels, 0.02)
    assert second.front_distance_mm[0] == pytest.approx(1000.0 - 47.3 * 2.6 * 0.02)


def test_wall_lost_after_missing_side_readings() -> None:
    ctrl = _controller(wall_lost_time_s=0.1)
    for _ in range(6):
        speeds, _ = ctrl.step(
            np.full((1, 2), np.nan), np.full((1, 2), np.nan), np.zeros((1, 2)), 0.02
        )
    assert ctrl.phase[0] == Phase.WALL_LOST
    assert speeds.tolist() == [[0.0, 0.0]]


def test_cancel_stops_only_active_robots() -> None:
    ctrl = _controller(2)
    ctrl.stop(Phase.CANCELLED, np.array([True, False]))
    assert ctrl.phase.tolist() == [Phase.CANCELLED, Phase.APPROACH]
    ctrl.stop(Phase.COLLISION, np.array([True, False]))
    assert ctrl.phase[0] == Phase.CANCELLED


def test_bad_controller_values_are_rejected() -> None:
    with pytest.raises(ConfigError, match="stop_rule"):
        DockingConfig().with_values(stop_rule="sometimes")
    with pytest.raises(ConfigError, match="front_estimator_time_s"):
        DockingConfig().with_values(front_estimator_time_s=0.0)
    with pytest.raises(ConfigError, match="unknown fields \\['speed'\\]"):
        DockingConfig().with_values(speed=1.0)


def _run_estimator(lag_s: float, steps: int) -> np.ndarray:
    """A turning robot whose side readings step at step 5: the estimate compares each
    reading with its own value ``lag_s`` ago."""
    ctrl = _controller(measurement_lag_s=lag_s)
    wheels = np.array([[2.4, 2.8]])
    out = []
    for k in range(steps):
        side = np.full((1, 2), 350.0 if k < 5 else 360.0)
        _, telem = ctrl.step(side, np.full((1, 2), np.nan), wheels, 0.02)
        out.append(telem.angle_rad[0])
    return np.array(out)


def test_a_long_measurement_lag_is_honoured_not_capped() -> None:
    # 0.6 s at 50 Hz is 30 steps: more than the history first holds (HISTORY_STEPS = 16);
    # a silent cap would make it behave exactly like a lag of 15 steps
    long, capped = _run_estimator(0.6, 60), _run_estimator(0.3, 60)
    assert not np.allclose(long, capped)
    ctrl = _controller(measurement_lag_s=0.6)
    ctrl.step(np.full((1, 2), 350.0), np.full((1, 2), np.nan), np.zeros((1, 2)), 0.02)
    assert len(ctrl.history) == 31


def test_growing_the_history_keeps_its_order() -> None:
    ctrl = _controller()
    size = len(ctrl.history)
    for k in range(size + 3):  # wrap the ring
        ctrl.history_pos = (ctrl.history_pos + 1) % size
        ctrl.history[ctrl.history_pos] = k
    ctrl._grow_history(size + 10)
    newest = ctrl.history[ctrl.history_pos, 0, 0]
    lag3 = ctrl.history[(ctrl.history_pos - 3) % len(ctrl.history), 0, 0]
    assert (newest, lag3) == (size + 2, size - 1)
    assert np.isnan(ctrl.history[(ctrl.history_pos - size) % len(ctrl.history)]).all()


def test_the_controller_config_is_split_by_concern() -> None:
    from nodes.control.docking import legacy_preset
    from nodes.sim.settings import config_from_mapping

    config = config_from_mapping({"controllers": {"default": {"stop": {"settle_time_s": 0.5}}}})
    assert config.default_controller.stop.settle_time_s == 0.5
    assert config.default_controller.estimator == DockingConfig().estimator
    legacy = legacy_preset()
    assert (legacy.stop.stop_rule, legacy.steering.allocation) == ("legacy", "clamp")
    assert legacy.estimator.estimator_time_s == 0.0 and legacy.distance_pid.kp == 0.001
    # a flat key of the old layout is refused, with the section names it may go in
    with pytest.raises(ConfigError, match="default_controller.settle_time_s: unknown field"):
        config_from_mapping({"controllers": {"default": {"settle_time_s": 0.5}}})


def test_unsafe_goals_are_refused_with_the_limit() -> None:
    safety = DockingConfig().safety
    assert safety.goal_problem(500.0, 2.5) is None
    assert "below the safe minimum 180 mm" in str(safety.goal_problem(100.0, 2.5))
    for speed in (0.0, -1.0, 50.0):
        assert "outside (0, 20] rad/s" in str(safety.goal_problem(500.0, speed))
    assert "finite" in str(safety.goal_problem(float("nan"), 2.5))


@pytest.mark.parametrize(
    ("trials", "message"),
    [
        ({"distance_setpoint_mm": [100.0, 700.0]}, "below the safe minimum"),
        ({"base_speed_rad_s": [0.0, 2.8]}, "outside \\(0, 20\\] rad/s"),
        ({"base_speed_rad_s": [2.5, 50.0]}, "outside \\(0, 20\\] rad/s"),
        ({"distance_mm": [150.0, 850.0]}, "trials.distance_mm: must start >= 180 mm"),
    ],
)
def test_sampled_trials_must_be_safe_for_the_robot(trials: dict, message: str) -> None:
    from nodes.sim.settings import config_from_mapping

    with pytest.raises(ConfigError, match=message):
        config_from_mapping({"trials": trials})
