"""Outputs that appear whole or not at all. Every tool writes into a hidden sibling of its
output (``.NAME.partial-PID``) and moves it in only when complete, so an interrupted, killed
or out-of-disk run leaves the output as it was (a killed run may leave the hidden sibling,
which no tool reads and the next run of the same output removes)."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
from pathlib import Path
from typing import Iterator

from nodes.common.errors import DockingError


class OutputError(DockingError):
    """An output path that cannot be written as asked (exists, not a folder, ...)."""


def refuse_existing(out: Path, force: bool, flag: str = "-o") -> None:
    """An existing ``out`` is replaced only with ``force``."""
    if out.exists() and not force:
        raise OutputError(f"{flag} {out}: already exists (use --force to replace)")


def partial_name(out: Path) -> Path:
    """The hidden sibling a run writes ``out`` into (keeps the suffix: some writers infer the
    format from it)."""
    return out.with_name(f".{out.stem}.partial-{os.getpid()}{out.suffix}")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def remove_stale_partials(out: Path) -> None:
    """Hidden siblings of ``out`` left by runs that were killed (their process is gone)."""
    pattern = re.compile(rf"\.{re.escape(out.stem)}\.partial-(\d+){re.escape(out.suffix)}")
    for stale in out.parent.glob(f".{out.stem}.partial-*"):
        found = pattern.fullmatch(stale.name)
        if found and not process_alive(int(found.group(1))):
            _remove(stale)


def process_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (one of another user counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextlib.contextmanager
def staged_file(out: Path) -> Iterator[Path]:
    """A hidden sibling path to write ``out`` to; it replaces ``out`` when the block ends
    normally and is removed when it raises."""
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_partials(out)
    tmp = partial_name(out)
    tmp.unlink(missing_ok=True)
    try:
        yield tmp
        tmp.replace(out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(out: Path, text: str) -> None:
    """``out`` holds ``text`` or is as it was."""
    with staged_file(out) as tmp:
        tmp.write_text(text)


@contextlib.contextmanager
def staged_folder(out: Path) -> Iterator[Path]:
    """A hidden empty sibling folder of ``out`` to write into; it replaces ``out`` when the
    block ends normally and is removed when it raises, so a failed write leaves nothing."""
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_partials(out)
    tmp = partial_name(out)
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        yield tmp
        replace_folder(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def replace_folder(new: Path, out: Path) -> None:
    """Move ``new`` to ``out``; an existing ``out`` is removed only after the move."""
    old = out.with_name(f".{out.name}.old-{os.getpid()}")
    if out.exists():
        out.rename(old)
    new.rename(out)
    shutil.rmtree(old, ignore_errors=True)
