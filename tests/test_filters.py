import numpy as np
import pytest

from nodes.control.filters import MedianFilter


def test_first_sample_fills_window_and_invalid_is_not_pushed() -> None:
    f = MedianFilter(1, 1, 5)
    assert np.isnan(f.value()[0, 0])
    f.push(np.array([[100.0]]), np.array([[True]]))
    assert f.value()[0, 0] == 100.0
    f.push(np.array([[0.0]]), np.array([[False]]))  # a dropout never reaches the window
    assert f.value()[0, 0] == 100.0


def test_running_median_rejects_a_spike() -> None:
    f = MedianFilter(1, 1, 5)
    for v in [10.0, 11.0, 12.0, 500.0, 13.0]:
        f.push(np.array([[v]]), np.array([[True]]))
    assert f.value()[0, 0] == 12.0


def test_channels_and_robots_are_independent() -> None:
    f = MedianFilter(2, 2, 3)
    f.push(np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[True, False], [False, True]]))
    v = f.value()
    assert v[0, 0] == 1.0 and np.isnan(v[0, 1]) and np.isnan(v[1, 0]) and v[1, 1] == 4.0


def test_channel_reads_nan_after_consecutive_misses() -> None:
    f = MedianFilter(1, 1, 3)
    f.push(np.array([[100.0]]), np.array([[True]]))
    for _ in range(2):
        f.push(np.array([[0.0]]), np.array([[False]]))
    assert f.value()[0, 0] == 100.0
    f.push(np.array([[0.0]]), np.array([[False]]))
    assert np.isnan(f.value()[0, 0])
    f.push(np.array([[90.0]]), np.array([[True]]))
    assert f.value()[0, 0] == 100.0


def test_push_one_is_push_for_one_arrived_channel() -> None:
    """The ROS node's per-message push_one leaves exactly the state push leaves, over a random
    stream of valid readings and misses on random channels (window 5, misses after 3)."""
    rng = np.random.default_rng(4)
    batch, single = MedianFilter(1, 4, 5, max_misses=3), MedianFilter(1, 4, 5, max_misses=3)
    for _ in range(400):
        channel = int(rng.integers(4))
        value = None if rng.random() < 0.2 else float(rng.normal(400.0, 20.0))
        samples = np.full((1, 4), np.nan)
        accept = np.zeros((1, 4), dtype=bool)
        arrived = np.zeros((1, 4), dtype=bool)
        arrived[0, channel] = True
        if value is not None:
            samples[0, channel], accept[0, channel] = value, True
        batch.push(samples, accept, arrived)
        single.push_one(channel, value)
        np.testing.assert_array_equal(batch.value(), single.value())
        for name in ("buffer", "filled", "cursor", "misses"):
            np.testing.assert_array_equal(getattr(batch, name), getattr(single, name))
    with pytest.raises(ValueError, match="one-robot"):
        MedianFilter(2, 4, 5).push_one(0, 1.0)
