"""Batched running-median filter for range readings.

Each robot and channel keeps the last ``window`` valid samples. The first valid sample fills
the whole window (the legacy filter started from zeros, which put bogus zero readings at the
start of every ride); invalid readings are never pushed, so a dropout cannot pull the median.
"""

from __future__ import annotations

import numpy as np

from nodes.control.pid import BoolArray, FloatArray


class MedianFilter:
    """Median of the last ``window`` valid samples, per robot and channel."""

    def __init__(self, n: int, channels: int, window: int) -> None:
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}")
        self.window = window
        self.buffer = np.zeros((n, channels, window))
        self.filled = np.zeros((n, channels), dtype=bool)
        self.cursor = np.zeros((n, channels), dtype=np.int64)
        self._median_index = window // 2
        self._value: FloatArray | None = None

    def reset(self, mask: BoolArray) -> None:
        """Empty the windows of the robots in ``mask``."""
        self.filled[mask] = False
        self.cursor[mask] = 0
        self._value = None

    def push(self, samples: FloatArray, accept: BoolArray) -> None:
        """Add ``samples`` (N, channels) where ``accept`` is true."""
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

    def value(self) -> FloatArray:
        """Current medians (N, channels); NaN where no valid sample arrived yet."""
        if self._value is not None:
            return self._value
        if self.window % 2:
            med = np.sort(self.buffer, axis=-1)[..., self._median_index]
        else:
            med = np.median(self.buffer, axis=-1)
        result: FloatArray = np.where(self.filled, med, np.nan)
        self._value = result
        return result
