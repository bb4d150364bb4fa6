"""A one-line progress bar for the command-line tools (a terminal gets a redrawn bar, a log
file or pipe gets a line at every tenth of the work)."""

from __future__ import annotations

import sys
from typing import Optional, TextIO


class ProgressBar:
    """``bar(done, total)``: draws ``[####----] done/total unit``."""

    def __init__(
        self,
        unit: str = "trials",
        stream: Optional[TextIO] = None,
        width: int = 30,
        label: str = "",
    ) -> None:
        self.stream: TextIO = stream if stream is not None else sys.stderr
        self.unit = unit
        self.width = width
        self.label = f"{label} " if label else ""
        self.tty = self.stream.isatty()
        self._last = -1

    def __call__(self, done: int, total: int) -> None:
        if total <= 0:
            return
        steps = self.width if self.tty else 10
        filled = int(steps * done / total)
        if filled == self._last and done < total:
            return
        self._last = filled
        if not self.tty:
            self.stream.write(f"{self.label}{done}/{total} {self.unit}\n")
            self.stream.flush()
            return
        bar = "#" * filled + "-" * (self.width - filled)
        end = "\n" if done >= total else ""
        self.stream.write(f"\r{self.label}[{bar}] {done}/{total} {self.unit}{end}")
        self.stream.flush()
