import numpy as np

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
