"""Batched running-median filter for range readings.

Each robot and channel keeps the last ``window`` valid samples. The first valid sample fills
the whole window (the legacy filter started from zeros, which put bogus zero readings at the
start of every ride); invalid readings are never pushed, so a dropout cannot pull the median.
After ``max_misses`` invalid samples in a row a channel reads NaN (no valid reading): a wall
that is really gone is not hidden behind a stale median.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from nodes.control.pid import BoolArray, FloatArray


class MedianFilter:
    """Median of the last ``window`` valid samples, per robot and channel."""

    def __init__(self, n: int, channels: int, window: int, max_misses: int = 0) -> None:
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}")
        self.window = window
        self.max_misses = max_misses if max_misses > 0 else window
        self.misses = np.zeros((n, channels), dtype=np.int64)
        self.buffer = np.zeros((n, channels, window))
        self.filled = np.zeros((n, channels), dtype=bool)
        self.cursor = np.zeros((n, channels), dtype=np.int64)
        self._median_index = window // 2
        self._value: FloatArray | None = None

    def take(self, index: np.ndarray) -> None:
        """Keep only the robots at ``index`` (in that order)."""
        for name in ("buffer", "filled", "cursor", "misses"):
            setattr(self, name, getattr(self, name)[index])
        self._value = None

    def reset(self, mask: BoolArray) -> None:
        """Empty the windows of the robots in ``mask``."""
        self.filled[mask] = False
        self.cursor[mask] = 0
        self.misses[mask] = 0
        self._value = None

    def push(
        self, samples: FloatArray, accept: BoolArray, arrived: Optional[BoolArray] = None
    ) -> None:
        """Add ``samples`` (N, channels) where ``accept`` is true; a sample that ``arrived``
        (by default: all) but is not accepted counts as a miss (an invalid reading)."""
        missed = ~accept if arrived is None else arrived & ~accept
        self.misses = np.where(accept, 0, np.where(missed, self.misses + 1, self.misses))
        first = accept & ~self.filled
        if first.any():
            self.buffer[first] = samples[first][:, None]
            self.filled |= first
        later = accept & ~first
        if later.any():
            rows, cols = np.nonzero(later)
            self.buffer[rows, cols, self.cursor[rows, cols]] = samples[rows, cols]
        self.cursor = np.where(accept, (self.cursor + 1) % self.window, self.cursor)
        self._value = None

    def push_one(self, channel: int, sample: Optional[float]) -> None:
        """``push`` for a one-robot filter and one channel that arrived: ``sample`` None is an
        invalid reading (a miss). The same state change as ``push``, without the batch's
        array work: the ROS node gets each reading as its own message."""
        if self.buffer.shape[0] != 1:
            raise ValueError(f"push_one is for a one-robot filter, this has {len(self.buffer)}")
        if sample is None:
            self.misses[0, channel] += 1
        else:
            self.misses[0, channel] = 0
            if self.filled[0, channel]:
                self.buffer[0, channel, self.cursor[0, channel]] = sample
            else:
                self.buffer[0, channel, :] = sample
                self.filled[0, channel] = True
            self.cursor[0, channel] = (self.cursor[0, channel] + 1) % self.window
        self._value = None

    def value(self) -> FloatArray:
        """Current medians (N, channels); NaN where no valid sample arrived yet."""
        if self._value is not None:
            return self._value
        if self.window % 2:
            med = np.sort(self.buffer, axis=-1)[..., self._median_index]
        else:
            med = np.median(self.buffer, axis=-1)
        ok = self.filled & (self.misses < self.max_misses)
        result: FloatArray = np.where(ok, med, np.nan)
        self._value = result
        return result
