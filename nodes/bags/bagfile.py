"""Write driver-neutral messages into a ROS 1 bag with rosbags (no ROS installation needed).

A bag is written to ``NAME.bag.part`` and renamed to ``NAME.bag`` only when it is complete,
so an interrupted run never leaves a half-written bag that looks finished. Messages are packed
by ``ros1wire`` and appended to rosbags' open chunk directly (``_append``): rosbags' own
``Writer.write`` searches its connection list per message, which dominated a sweep's time.
That relies on rosbags' Writer internals (``chunks``, a chunk's ``connections``, ``data``,
``start``, ``end``, ``chunk_threshold``, ``write_chunk``), so rosbags is pinned in
pyproject.toml and tests/test_bags.py checks that this writer's bag is byte for byte the one
the public ``Writer.write`` makes of the same messages.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any, Dict

from nodes.bags import ros1wire
from nodes.common.errors import DockingError
from nodes.common.topics import MSGTYPES, Message

PART_SUFFIX = ".part"
_MSGDATA = 2  # rosbag 1 record opcode of a message
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<II")


class BagWriteError(DockingError, OSError):
    """A trial bag could not be written."""


def typestore() -> Any:
    """rosbags' ROS 1 (Noetic) typestore: every message type a trial bag holds."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC)


class TrialBagWriter:
    """One trial bag, written to ``<path>.part`` and renamed when closed."""

    def __init__(self, path: Path, store: Any = None) -> None:
        from rosbags.rosbag1 import Writer

        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + PART_SUFFIX)
        self.store = store if store is not None else typestore()
        if self.part.exists():
            self.part.unlink()
        try:
            self.writer = Writer(self.part)
            self.writer.open()
        except Exception as err:
            raise BagWriteError(f"{self.part}: cannot open bag for writing ({err})") from err
        self.connections: Dict[str, Any] = {}
        self.prefix: Dict[str, bytes] = {}
        self.messages = 0

    def write(self, msg: Message) -> None:
        prefix = self.prefix.get(msg.topic)
        if prefix is None:
            prefix = self._connect(msg)
        self._append(self.connections[msg.topic].id, prefix, msg.stamp_ns, ros1wire.serialize(msg))
        self.messages += 1

    def _connect(self, msg: Message) -> bytes:
        conn = self.writer.add_connection(
            msg.topic,
            MSGTYPES[msg.kind],
            typestore=self.store,
            latching=1 if msg.kind == "string" else None,
        )
        self.connections[msg.topic] = conn
        # The record header rosbags writes for a message: op, conn, time (as Header.write).
        fields = [b"op=" + bytes([_MSGDATA]), b"conn=" + _U32.pack(conn.id)]
        head = b"".join(_U32.pack(len(f)) + f for f in fields) + _U32.pack(13) + b"time="
        prefix = _U32.pack(len(head) + 8) + head
        self.prefix[msg.topic] = prefix
        return prefix

    def _append(self, conn_id: int, prefix: bytes, stamp_ns: int, data: bytes) -> None:
        """What rosbags' ``Writer.write`` does, without its per-message connection search."""
        writer = self.writer
        chunk = writer.chunks[-1]
        chunk.connections[conn_id].append((stamp_ns, chunk.data.tell()))
        chunk.start = min(stamp_ns, chunk.start)
        chunk.end = max(stamp_ns, chunk.end)
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        chunk.data.write(prefix + _TIME.pack(sec, nsec) + _U32.pack(len(data)) + data)
        if chunk.data.tell() > writer.chunk_threshold:
            writer.write_chunk(chunk)

    def close(self) -> Path:
        """Finish the bag and give it its final name."""
        self.writer.close()
        self.part.replace(self.path)
        return self.path

    def abort(self) -> None:
        """Drop an unfinished bag."""
        try:
            self.writer.close()
        finally:
            self.part.unlink(missing_ok=True)
