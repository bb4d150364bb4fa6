"""Counter-based random numbers: every draw is a pure function of (seed, stream, counter, channel).

A trial's noise therefore does not depend on which other trials share its batch, nor on the
order in which draws are made: a batch of N gives exactly the results of N single runs, and the
ROS simulator (N = 1) draws the same numbers as the headless engine for the same seed.
"""

from __future__ import annotations

from typing import Any, Dict, Tuple

import numpy as np
import numpy.typing as npt

U64 = npt.NDArray[np.uint64]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _mix(z: U64) -> U64:
    """SplitMix64 finaliser (wrapping uint64 arithmetic)."""
    z = z + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    result: U64 = z ^ (z >> np.uint64(31))
    return result


class CounterNoise:
    """Noise for N trials, one seed per trial."""

    def __init__(self, seeds: npt.ArrayLike) -> None:
        self.seeds = _mix(np.asarray(seeds, dtype=np.uint64).reshape(-1))
        self._streams: Dict[int, U64] = {}

    def take(self, index: npt.NDArray[np.int64]) -> None:
        """Keep only the trials at ``index`` (in that order)."""
        self.seeds = self.seeds[index]
        self._streams = {k: v[index] for k, v in self._streams.items()}

    def subset(self, index: npt.NDArray[np.int64]) -> CounterNoise:
        """The noise of the trials at ``index`` alone (the same draws as theirs here)."""
        part = CounterNoise(np.zeros(0, dtype=np.uint64))
        part.seeds = self.seeds[index]
        part._streams = {k: v[index] for k, v in self._streams.items()}
        return part

    def replace(self, mask: npt.NDArray[np.bool_], seeds: npt.ArrayLike) -> None:
        """Give the trials in ``mask`` new seeds (a freed batch slot takes the next trial)."""
        self.seeds[mask] = _mix(np.asarray(seeds, dtype=np.uint64).reshape(-1))
        for stream, base in self._streams.items():
            base[mask] = _mix(self.seeds[mask] ^ np.uint64(stream))

    def _stream(self, stream: int) -> U64:
        base = self._streams.get(stream)
        if base is None:
            base = self._streams[stream] = _mix(self.seeds ^ np.uint64(stream))
        return base

    def bits(self, stream: int, counter: npt.ArrayLike, channels: int) -> U64:
        """(N, channels) raw 64-bit hashes of (seed, stream, counter, channel)."""
        return self._bits_at(stream, counter, np.arange(channels, dtype=np.uint64))

    def _bits_at(self, stream: int, counter: npt.ArrayLike, chan: npt.NDArray[Any]) -> U64:
        with np.errstate(over="ignore"):
            base = self._stream(stream)
            count = np.broadcast_to(np.asarray(counter, dtype=np.uint64), base.shape)
            base = _mix(base + count * _GOLDEN)
            return _mix(base[:, None] ^ (chan.astype(np.uint64)[None, :] * _M1))

    def uniform(
        self, stream: int, counter: npt.ArrayLike, channels: int
    ) -> npt.NDArray[np.float64]:
        """(N, channels) uniforms in [0, 1)."""
        bits = self.bits(stream, counter, channels)
        result: npt.NDArray[np.float64] = (bits >> np.uint64(11)).astype(np.float64) * 2.0**-53
        return result

    def normal(self, stream: int, counter: npt.ArrayLike, channels: int) -> npt.NDArray[np.float64]:
        """(N, channels) standard normals: Box-Muller, both the cosine and the sine of each
        pair of uniforms."""
        pairs = (channels + 1) // 2
        u = self.uniform(stream, counter, 2 * pairs)
        radius = np.sqrt(-2.0 * np.log1p(-u[:, :pairs]))
        phase = 2 * np.pi * u[:, pairs:]
        both = np.concatenate([radius * np.cos(phase), radius * np.sin(phase)], axis=1)
        result: npt.NDArray[np.float64] = both[:, :channels]
        return result

    def beam_draws(
        self, stream: int, counter: npt.ArrayLike, channels: npt.NDArray[Any]
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Two draws per channel from one hash each, cheap enough for hundreds of laser
        beams per scan: (N, k) near-normal values (Irwin-Hall: the sum of four 13-bit
        uniforms, centred and scaled to unit variance; within +-3.46) and (N, k) uniforms in
        [0, 1) of 12-bit resolution (the hash's top bits)."""
        bits = self._bits_at(stream, counter, np.asarray(channels))
        mask = np.uint64(0x1FFF)
        total = bits & mask
        for shift in (13, 26, 39):
            total = total + ((bits >> np.uint64(shift)) & mask)
        normal = (total.astype(np.float64) + 2.0) * (_SQRT3 / 8192.0) - 2.0 * _SQRT3
        uniform = (bits >> np.uint64(52)).astype(np.float64) / 4096.0
        return normal, uniform


_SQRT3 = float(np.sqrt(3.0))


class LookaheadNoise(CounterNoise):
    """CounterNoise for one trial that draws ``block`` counters of a stream at once.

    A single robot's draws cost mostly per-call overhead, and its counters (sample indices)
    only move forward, so the next ``block`` counters of each (stream, channels) request are
    computed in one vectorised call, one row per counter, and served from there. The values
    are those of CounterNoise: the same element-wise arithmetic, only batched over counters
    instead of trials (tests/test_sim.py checks they are identical).
    """

    def __init__(self, seeds: npt.ArrayLike, block: int = 128) -> None:
        super().__init__(seeds)
        if len(self.seeds) != 1:
            raise ValueError(f"LookaheadNoise is for one trial, got {len(self.seeds)} seeds")
        if block < 1:
            raise ValueError(f"block must be >= 1, got {block}")
        self.block = block
        self._ahead: Dict[Tuple[str, int, int], Tuple[int, Any]] = {}

    def take(self, index: npt.NDArray[np.int64]) -> None:
        super().take(index)
        self._ahead.clear()

    def replace(self, mask: npt.NDArray[np.bool_], seeds: npt.ArrayLike) -> None:
        super().replace(mask, seeds)
        self._ahead.clear()

    def _draw(self, kind: str, stream: int, counter: npt.ArrayLike, channels: int) -> Any:
        first = int(np.asarray(counter).reshape(-1)[0])
        key = (kind, stream, channels)
        cached = self._ahead.get(key)
        if cached is None or not cached[0] <= first < cached[0] + self.block:
            rows = CounterNoise(np.zeros(self.block, dtype=np.uint64))
            rows.seeds = np.repeat(self.seeds, self.block)  # already mixed
            counters = np.arange(first, first + self.block, dtype=np.uint64)
            cached = self._ahead[key] = (first, getattr(rows, kind)(stream, counters, channels))
        return cached[1][first - cached[0]][None, :]

    def uniform(
        self, stream: int, counter: npt.ArrayLike, channels: int
    ) -> npt.NDArray[np.float64]:
        result: npt.NDArray[np.float64] = self._draw("uniform", stream, counter, channels)
        return result

    def normal(self, stream: int, counter: npt.ArrayLike, channels: int) -> npt.NDArray[np.float64]:
        result: npt.NDArray[np.float64] = self._draw("normal", stream, counter, channels)
        return result
