"""Opening ROS 1 bags, ROS 2 bags (sqlite3, MCAP) and MCAP files; their topics.

Everything goes through ``rosbags.highlevel.AnyReader`` (the optional extra
``hull-census[ros]``), imported on first use.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path

from ..._extras import require

__all__ = [
    "BAG_SUFFIXES",
    "BagError",
    "BagInfo",
    "TopicSummary",
    "bag_info",
    "describe_topics",
    "folder_hint",
    "is_bag",
    "opened",
    "storage_kind",
]

#: File suffixes read as bags: ROS 1, MCAP, a ROS 2 sqlite3 storage file.
BAG_SUFFIXES = (".bag", ".mcap", ".db3")
_METADATA = "metadata.yaml"


class BagError(ValueError):
    """A bag or MCAP file cannot be used: damaged, empty, or without the topic asked for."""


def is_bag(path: str | os.PathLike) -> bool:
    """True for a ``.bag``, ``.mcap`` or ``.db3`` file, or a folder with ``metadata.yaml``.

    Examples
    --------
    >>> is_bag("run.bag"), is_bag("run.mp4")
    (True, False)
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        return os.path.lexists(os.path.join(path, _METADATA))  # not a file: refused when opened
    return os.path.splitext(path)[1].lower() in BAG_SUFFIXES


def folder_hint(path: str | os.PathLike) -> str:
    """For a folder that is not a bag: why, when it looks like a damaged ROS 2 bag, else ``""``."""
    path = os.fspath(path)
    with suppress(OSError):
        storage = [n for n in os.listdir(path) if os.path.splitext(n)[1].lower() in (".db3", ".mcap")]
        if storage:
            return (f"it has {storage[0]} but no {_METADATA}, so it is not a complete ROS 2 bag "
                    "(pass the storage file itself to read it without the metadata)")
    return ""


def storage_kind(path: str | os.PathLike) -> str:
    """What kind of recording ``path`` is, in words (for messages and ``hct info``).

    Examples
    --------
    >>> storage_kind("run.bag"), storage_kind("run.mcap")
    ('ROS 1 bag', 'MCAP file')
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        names = os.listdir(path) if os.path.isdir(path) else []
        if any(n.lower().endswith(".mcap") for n in names):
            return "ROS 2 bag (mcap)"
        return "ROS 2 bag (sqlite3)"
    return {".bag": "ROS 1 bag", ".mcap": "MCAP file", ".db3": "ROS 2 sqlite3 file"}.get(
        os.path.splitext(path)[1].lower(), "bag"
    )


def _hint(message: str) -> str:
    low = message.lower()
    if "index" in low or "end magic" in low or "malformed" in low or "truncat" in low:
        return " (the file looks truncated or corrupt)"
    return ""


@functools.cache
def _default_typestore():
    typesys = require("rosbags.typesys", "ros", "reading ROS bags and MCAP files")
    return typesys.get_typestore(typesys.Stores.LATEST)


def _check_files(path: str) -> None:
    # rosbags would block opening a FIFO (the bag itself, or a file of a ROS 2 bag folder).
    from ..sources import check_input

    try:
        check_input(path)
        if os.path.isdir(path):
            for name in os.listdir(path):
                if os.path.splitext(name)[1].lower() in (".yaml", *BAG_SUFFIXES):
                    check_input(os.path.join(path, name))
    except ValueError as exc:
        raise BagError(str(exc)) from None
    except OSError:
        pass  # missing or unreadable: rosbags' own error says so


@contextmanager
def opened(path: str | os.PathLike) -> Iterator:
    """An open ``rosbags`` ``AnyReader`` on ``path``; damage raises :class:`BagError`."""
    highlevel = require("rosbags.highlevel", "ros", "reading ROS bags and MCAP files")
    path = os.fspath(path)
    _check_files(path)
    try:
        # The default store only serves bags that carry no message definitions.
        reader = highlevel.AnyReader(
            [Path(path)], default_typestore=_default_typestore()
        )
        reader.open()
    except PermissionError:
        raise
    except Exception as exc:  # rosbags' own errors and, on damaged files, plain ones
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise BagError(f"{path}: cannot read this {storage_kind(path)}: {msg}{_hint(msg)}") from None
    try:
        _check_connections(reader, path)
        yield reader
    finally:
        with suppress(Exception):
            reader.close()


def _check_connections(reader, path: str) -> None:
    # A ROS 2 bag's metadata.yaml is plain YAML: `name: 5` or `type: [x]` reach here
    # as an int or a list, and would fail far from their cause.
    for conn in reader.connections:
        for what, value in (("topic name", conn.topic), ("message type", conn.msgtype)):
            if not isinstance(value, str) or not value:
                raise BagError(f"{path}: {what} {value!r} is not a non-empty string "
                               f"(a damaged {'metadata.yaml' if os.path.isdir(path) else 'index'})")
        count = getattr(conn, "msgcount", 0)
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise BagError(f"{path}: topic {conn.topic}: message count {count!r} is not an int >= 0")


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag: name, message type (``None`` when mixed) and message count."""

    name: str
    msgtype: str | None
    count: int

    def __str__(self) -> str:
        return f"{self.name} ({self.msgtype or 'mixed types'}, {self.count} messages)"


@dataclass(frozen=True)
class BagInfo:
    """What :func:`bag_info` finds: kind, topics, message count and time span.

    ``start`` and ``end`` are the receive times of the first and last message in
    seconds (``None`` for an empty bag).
    """

    path: str
    kind: str
    topics: tuple[TopicSummary, ...]
    messages: int
    start: float | None
    end: float | None

    @property
    def duration(self) -> float | None:
        return None if self.start is None else self.end - self.start

    def to_dict(self) -> dict:
        return {
            "path": self.path, "kind": self.kind, "messages": self.messages,
            "start": self.start, "end": self.end, "duration": self.duration,
            "topics": [{"name": t.name, "type": t.msgtype, "count": t.count} for t in self.topics],
        }


def topics_of(reader) -> tuple[TopicSummary, ...]:
    """The topics of an open reader, by name."""
    return tuple(
        TopicSummary(name, info.msgtype, int(info.msgcount))
        for name, info in sorted(reader.topics.items())
    )


def describe_topics(topics) -> str:
    """``"/a (type, n messages), /b (...)"``, or ``"none"``."""
    return ", ".join(str(t) for t in topics) or "none"


def bag_info(path: str | os.PathLike) -> BagInfo:
    """Topics, types, counts and time span of a bag or MCAP file, from its index.

    Examples
    --------
    >>> info = bag_info("run.bag")                  # doctest: +SKIP
    >>> [(t.name, t.msgtype, t.count) for t in info.topics]   # doctest: +SKIP
    [('/camera/image_raw', 'sensor_msgs/msg/Image', 120), ('/odom', 'nav_msgs/msg/Odometry', 600)]
    """
    path = os.fspath(path)
    with opened(path) as reader:
        topics = topics_of(reader)
        count = int(reader.message_count)
        start = end = None
        if count:
            # end_time is one nanosecond after the last message.
            start, end = reader.start_time / 1e9, (reader.end_time - 1) / 1e9
    return BagInfo(path, storage_kind(path), topics, count, start, end)
