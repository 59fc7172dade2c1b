"""Frames of one image topic of a bag, streamed, with header stamps and odometry poses."""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator

from ..frames import Frame
from ..sources import Sequence, _in_time
from .bag import BagError, describe_topics, opened, storage_kind, topics_of
from .images import IMAGE_TYPES, UnsupportedImageError, check_supported, decode
from .odometry import ODOMETRY_TYPES, PoseTrack, pose_of

__all__ = ["BagSequence", "OdometryLossWarning", "read_bag"]


class BagSequence(Sequence):
    """A :class:`~hct.io.Sequence` read from one image topic of a bag (``kind == "bag"``).

    Attributes
    ----------
    topic, msgtype : str
        The image topic and its message type.
    odometry : str or None
        The odometry topic the poses come from.
    track : PoseTrack or None
        Its poses, read once when the sequence is opened (32 bytes per message).
    storage : str
        ``"ROS 1 bag"``, ``"ROS 2 bag (sqlite3)"``, ``"ROS 2 bag (mcap)"``, ``"MCAP file"``...
    count : int
        Messages on the image topic, before any selection.
    """

    def __init__(self, source, frames, length, *, topic, msgtype, odometry, track, storage, count):
        super().__init__("bag", source, frames, length)
        self.topic = topic
        self.msgtype = msgtype
        self.odometry = odometry
        self.track = track
        self.storage = storage
        self.count = count

    def __repr__(self) -> str:
        n = "?" if self.length is None else self.length
        odom = f", odometry={self.odometry!r}" if self.odometry else ""
        return f"BagSequence(source={self.source!r}, topic={self.topic!r}{odom}, len={n})"


def _stamp(msg, receive_ns: int) -> float:
    # Header stamp; the receive time only where the publisher left the stamp at zero.
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is not None:
        sec, nsec = int(stamp.sec), int(stamp.nanosec)
        if sec or nsec:
            return sec + nsec * 1e-9
    return receive_ns * 1e-9


def _image_topic(path: str, topics, topic: str | None):
    images = [t for t in topics if t.msgtype in IMAGE_TYPES]
    kinds = " or ".join(IMAGE_TYPES)
    if topic is not None:
        match = [t for t in topics if t.name == topic]
        if not match:
            listed = (f"its image topics: {describe_topics(images)}" if images
                      else f"it has no image topic; its topics: {describe_topics(topics)}")
            raise BagError(f"{path}: no topic {topic!r}; {listed}")
        if match[0].msgtype not in IMAGE_TYPES:
            raise BagError(f"{path}: topic {topic} is {match[0].msgtype}, not {kinds}; "
                           f"its image topics: {describe_topics(images)}")
        chosen = match[0]
    elif not images:
        if not topics or not any(t.count for t in topics):
            raise BagError(f"{path}: empty {storage_kind(path)} (no messages)")
        raise BagError(f"{path}: no image topic ({kinds}); its topics: {describe_topics(topics)}")
    elif len(images) > 1:
        raise BagError(f"{path}: {len(images)} image topics, choose one (command line: --topic NAME; "
                       f"Python: topic='NAME'): {describe_topics(images)}")
    else:
        chosen = images[0]
    if chosen.count == 0:
        raise BagError(f"{path}: topic {chosen.name} has no messages")
    return chosen


def _guarded(messages, path: str, topic: str) -> Iterator:
    # A bag that breaks mid-way (a damaged chunk) raises from inside rosbags, with
    # whatever exception the damage caused; report it as the bag's problem.
    n = 0
    while True:
        try:
            item = next(messages)
        except StopIteration:
            return
        except Exception as exc:
            msg = " ".join(str(exc).split()) or type(exc).__name__
            raise BagError(f"{path}: reading {topic} failed after {n} messages: {msg} "
                           "(the file looks truncated or corrupt)") from None
        n += 1
        yield item


def _read_track(reader, path: str, topics, name: str) -> PoseTrack:
    match = [t for t in topics if t.name == name]
    if not match:
        candidates = [t for t in topics if t.msgtype in ODOMETRY_TYPES]
        raise BagError(f"{path}: no odometry topic {name!r}; its odometry topics: {describe_topics(candidates)}")
    msgtype = match[0].msgtype
    if msgtype not in ODOMETRY_TYPES:
        raise BagError(f"{path}: odometry topic {name} is {msgtype}, expected "
                       f"{' or '.join(ODOMETRY_TYPES)}")
    stamps, poses = [], []
    conns = [c for c in reader.connections if c.topic == name]
    for conn, receive_ns, raw in _guarded(reader.messages(connections=conns), path, name):
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception:  # one damaged message: the others still make a track
            continue
        stamps.append(_stamp(msg, receive_ns))
        poses.append(pose_of(msgtype, msg))
    if not stamps:
        raise BagError(f"{path}: odometry topic {name} has no readable messages")
    if len(stamps) < match[0].count:
        warnings.warn(f"{path}: odometry topic {name}: {match[0].count - len(stamps)} of {match[0].count} "
                      "messages could not be read; the poses are interpolated from the others",
                      OdometryLossWarning, stacklevel=4)
    return PoseTrack(stamps, poses)


class OdometryLossWarning(UserWarning):
    """Some odometry messages of a bag could not be read (the poses come from the rest)."""


def _probe(reader, path: str, chosen) -> None:
    # The first message tells whether the topic's encoding is read at all, before
    # minutes of work; later messages are checked as they come.
    conns = [c for c in reader.connections if c.topic == chosen.name]
    for conn, _, raw in _guarded(reader.messages(connections=conns), path, chosen.name):
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception:
            return  # skipped (and counted) when the frames are read
        try:
            check_supported(conn.msgtype, msg)
        except UnsupportedImageError as exc:
            raise BagError(f"{path}: topic {chosen.name}: {exc}") from None
        return


def _lost(seq: Sequence, path: str, topic: str, read: int, count: int, start: int, stop: int,
          stride: int, timed: bool) -> None:
    """Messages the index promises but the data does not hold (a damaged chunk can end
    the reading early without an error): each is counted and named as skipped, or, in
    a time range (their stamps unknown), the read fails."""
    end = min(stop, count)
    if read >= end:
        return
    reason = (f"message lost: the index of {topic} promises {count} messages, the data holds "
              f"{read} (the file looks truncated or corrupt)")
    if timed:
        raise BagError(f"{path}: {reason}")
    for index in range(start, end, stride):
        if index >= read:
            seq._skip(index, None, reason)


def _frames(path, topic, count, track, start, stop, t_start, t_stop, stride, grayscale):
    timed = t_start is not None or t_stop is not None

    def gen(seq: Sequence) -> Iterator[Frame]:
        with opened(path) as reader:
            conns = [c for c in reader.connections if c.topic == topic]
            selected = 0
            read = 0
            for index, (conn, receive_ns, raw) in enumerate(
                _guarded(reader.messages(connections=conns), path, topic)
            ):
                read = index + 1
                if stop is not None and index >= stop:
                    break
                if index < start:
                    continue
                if not timed:
                    # Only the frames kept are deserialised: stride costs no decoding.
                    keep = selected % stride == 0
                    selected += 1
                    if not keep:
                        continue
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                except Exception as exc:
                    if timed:
                        continue  # no stamp, so it is not in the time range either
                    seq._skip(index, None, f"message cannot be deserialised: {' '.join(str(exc).split())}")
                    continue
                stamp = _stamp(msg, receive_ns)
                if timed:
                    if not _in_time(stamp, t_start, t_stop):
                        continue
                    keep = selected % stride == 0
                    selected += 1
                    if not keep:
                        continue
                try:
                    img, reason = decode(conn.msgtype, msg, grayscale=grayscale)
                except UnsupportedImageError as exc:
                    raise BagError(f"{path}: topic {topic}, message {index}: {exc}") from None
                if img is None:
                    seq._skip(index, None, reason)
                    continue
                pose = track.at(stamp) if track is not None else None
                yield Frame(index, img, None, stamp, pose, None)
            _lost(seq, path, topic, read, count, start, count if stop is None else stop, stride, timed)

    return gen


def read_bag(
    path: str | os.PathLike,
    *,
    topic: str | None = None,
    odometry: str | None = None,
    stride: int = 1,
    start: int | None = None,
    stop: int | None = None,
    t_start: float | None = None,
    t_stop: float | None = None,
    grayscale: bool = False,
) -> BagSequence:
    """Open one image topic of a bag or MCAP file as a lazy :class:`BagSequence`.

    Normally reached through :func:`hct.io.read_sequence`, which checks the
    arguments; see there for their meaning. Frame ``index`` is the position of the
    message on its topic, ``timestamp`` its header stamp in seconds, ``pose`` the
    odometry interpolated at that stamp (``None`` outside the odometry's span), and
    ``path`` is ``None``.

    Raises
    ------
    BagError
        Damaged or empty bag, missing or ambiguous topic, an odometry topic of
        another type, or images in an encoding that is not read.
    hct._extras.MissingExtraError
        ``rosbags`` is not installed.
    """
    path = os.fspath(path)
    with opened(path) as reader:
        topics = topics_of(reader)
        chosen = _image_topic(path, topics, topic)
        track = _read_track(reader, path, topics, odometry) if odometry is not None else None
        _probe(reader, path, chosen)
    count = chosen.count
    timed = t_start is not None or t_stop is not None
    first, last, _ = slice(start, stop).indices(count)
    length = None if timed else len(range(first, last, stride))
    frames = _frames(path, chosen.name, count, track, first, last, t_start, t_stop, stride, grayscale)
    return BagSequence(path, frames, length, topic=chosen.name, msgtype=chosen.msgtype,
                       odometry=odometry, track=track, storage=storage_kind(path), count=count)
