"""What every command-line tool here shares: one-line argparse errors, integer argument
types, and the guard that turns a known error into one ``prog: error: ...`` line."""

from __future__ import annotations

import argparse
import re
import sys
from typing import Callable, NoReturn, Tuple, Type


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports a bad argument on one line (exit status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def count(text: str) -> int:
    """argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def positive(text: str) -> int:
    """argparse type: an integer >= 1."""
    value = count(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be >= 1, got 0")
    return value


SEED_LIMIT = 2**63  # numpy's seeds, and the trials' noise seeds drawn from them


def seed(text: str) -> int:
    """argparse type: a seed, an integer in [0, 2^63)."""
    value = count(text)
    if value >= SEED_LIMIT:
        raise argparse.ArgumentTypeError(f"must be below 2^63, got {value}")
    return value


_RUN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")


def run_name(text: str) -> str:
    """argparse type: a run name that is one plain folder name (letters, digits, ``.``, ``_``,
    ``-``; not ``.`` or ``..``, no separator), so outputs named by it stay inside their root."""
    if not _RUN_NAME.fullmatch(text):
        raise argparse.ArgumentTypeError(
            f"must be a plain name (letters, digits, '.', '_', '-', starting with a letter or "
            f"digit, at most 64), got {text!r}"
        )
    return text


def guarded(prog: str, run: Callable[[], int], known: Tuple[Type[BaseException], ...]) -> int:
    """``run()``; a known error is one line on stderr and status 2; a failed read or write
    (a full disk, a missing permission) one line and status 1; Ctrl-C status 130. The tools
    write their outputs whole or not at all (nodes.common.outputs), so each line can say
    that nothing was written."""
    from nodes.common.outputs import OutputError

    expected: Tuple[Type[BaseException], ...] = (*known, OutputError)
    try:
        return run()
    except expected as err:
        print(f"{prog}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"{prog}: error: {err}; nothing written", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; nothing written", file=sys.stderr)
        return 130
