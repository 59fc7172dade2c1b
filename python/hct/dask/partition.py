"""One partition of an archive: its plan entry, its Parquet file, and its index.

A partition is up to ``partition_frames`` consecutive selected frames of one source,
read with ``hct.read_sequence(path, start=, stop=, stride=)``. Its file holds one row
per encoded frame, in frame order, with the columns of :data:`SCHEMA`. Files are
written whole and atomically (:func:`hct._atomic.write_atomic`), so a file with a
partition's final name is a finished partition; a temporary ``.NAME.<hex>.tmp`` left by
a killed writer is never mistaken for one (and pyarrow ignores dot files).

Example
-------
>>> p = Partition(source=0, path="/data/run1", start=1000, stop=2000, stride=1)
>>> p.file
's0000-0000001000-0000002000.parquet'
>>> Partition.from_dict(p.to_dict()) == p
True
"""

from __future__ import annotations

import os
import warnings
from dataclasses import asdict, dataclass

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import hct

from .._atomic import write_atomic
from .._read import open_regular

__all__ = [
    "ArchiveError",
    "CODE_COLUMN",
    "SCHEMA",
    "Partition",
    "encode_partition",
    "index_from_column",
    "read_partition",
]

CODE_COLUMN = "code"

#: Columns of every partition file (and of the whole dataset), in this order.
SCHEMA = pa.schema([
    pa.field(CODE_COLUMN, pa.binary(), nullable=False),   # bytes(code): hct.Code.from_bytes
    pa.field("source", pa.string(), nullable=False),      # the source's absolute path
    pa.field("frame", pa.int64(), nullable=False),        # Frame.index in that source
    pa.field("timestamp", pa.float64()),                  # seconds, null when unknown
    pa.field("pose_x", pa.float64()),                     # pose (x, y, theta), null when unknown
    pa.field("pose_y", pa.float64()),
    pa.field("pose_theta", pa.float64()),
    pa.field("label", pa.string()),                       # place label, null when unknown
    pa.field("path", pa.string()),                        # image file, null for videos and bags
])

#: Parquet key-value metadata: frames of the range that could not be read.
_SKIPPED_KEY = b"hct.skipped"


class ArchiveError(ValueError):
    """An archive (or one of its files) is missing, corrupt, foreign or inconsistent."""


@dataclass(frozen=True)
class Partition:
    """A range of one source: ``read_sequence(path, start=start, stop=stop, stride=stride)``.

    ``stop=None`` reads to the end of the source (the last range of a source, so
    that a video whose frame count was only estimated loses nothing).
    """

    source: int
    path: str
    start: int
    stop: int | None
    stride: int

    @property
    def file(self) -> str:
        """The file name: source number and frame range, zero-padded (sorted = archive order)."""
        stop = "end" if self.stop is None else f"{self.stop:010d}"
        return f"s{self.source:04d}-{self.start:010d}-{stop}.parquet"

    def to_dict(self) -> dict:
        return {**asdict(self), "file": self.file}

    @classmethod
    def from_dict(cls, d: dict) -> "Partition":
        try:
            p = cls(int(d["source"]), str(d["path"]), int(d["start"]),
                    None if d["stop"] is None else int(d["stop"]), int(d["stride"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ArchiveError(f"bad partition entry {d!r}: {exc}") from None
        if d.get("file", p.file) != p.file:
            raise ArchiveError(f"partition entry {d!r}: file name does not match its range")
        return p


def _text(s: str | None) -> str | None:
    """``s`` as valid UTF-8 for a Parquet string column: the bytes of a non-UTF-8 file
    name (held as surrogates, Python's ``surrogateescape``) become ``\\xNN`` escapes."""
    if s is None:
        return None
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:
        return s.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    return s


def _pose(pose):
    if pose is None:
        return (None, None, None)
    if len(pose) != 3:
        raise ValueError(f"a pose must be (x, y, theta), got {pose!r}")
    return tuple(float(v) for v in pose)


def encode_partition(out: str, part: dict, settings: dict, read_options: dict) -> dict:
    """Encode one partition and write its file atomically (a worker's task).

    ``part`` is :meth:`Partition.to_dict`, ``settings`` :meth:`hct.pipeline.Settings.to_dict`
    (plain data, so that only the source path and range travel, never pixels). The
    frames are read here, and encoded by :func:`hct.pipeline.encode_frames`. A file
    that already exists is a finished partition and is left alone.

    Returns ``{"file", "rows", "skipped", "written"}``.
    """
    from ..pipeline import Settings, encode_frames

    p = Partition.from_dict(part)
    target = os.path.join(out, p.file)
    if os.path.exists(target):
        meta = _metadata(target)
        return {"file": p.file, "rows": meta.num_rows, "skipped": _skipped(meta, target), "written": False}
    seq = hct.read_sequence(p.path, start=p.start, stop=p.stop, stride=p.stride, **read_options)
    cols: dict[str, list] = {f.name: [] for f in SCHEMA}
    with warnings.catch_warnings():
        # Unreadable frames are counted (hct.skipped), not warned about once per worker.
        warnings.simplefilter("ignore", hct.FrameSkippedWarning)
        stream = encode_frames(seq, Settings.from_dict(settings))
        for fc in stream:
            x, y, theta = _pose(fc.pose)
            cols[CODE_COLUMN].append(bytes(fc.code))
            cols["source"].append(_text(p.path))
            cols["frame"].append(fc.index)
            cols["timestamp"].append(None if fc.timestamp is None else float(fc.timestamp))
            cols["pose_x"].append(x)
            cols["pose_y"].append(y)
            cols["pose_theta"].append(theta)
            cols["label"].append(_text(fc.label))
            cols["path"].append(_text(fc.path))
    meta = {_SKIPPED_KEY: str(len(stream.skipped)).encode()}
    table = pa.Table.from_pydict(cols, schema=SCHEMA.with_metadata(meta))
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    write_atomic(target, memoryview(sink.getvalue()))
    return {"file": p.file, "rows": table.num_rows, "skipped": len(stream.skipped), "written": True}


def _metadata(path: str) -> pq.FileMetaData:
    try:
        fh, _ = open_regular(path, ArchiveError)  # a FIFO named like a partition would block
        with fh:
            meta = pq.read_metadata(fh)
    except (OSError, pa.ArrowException) as exc:
        raise ArchiveError(f"{path}: not a readable Parquet partition ({' '.join(str(exc).split())}); "
                           "delete it and re-run encode_archive to encode it again") from None
    _check_schema(meta.schema.to_arrow_schema(), path)
    return meta


def _skipped(meta: pq.FileMetaData, path: str) -> int:
    raw = (meta.metadata or {}).get(_SKIPPED_KEY)
    try:
        n = int(raw) if raw is not None else 0
    except ValueError:
        n = -1
    if n < 0:
        raise ArchiveError(f"{path}: bad {_SKIPPED_KEY.decode()} metadata {raw!r} (a count of frames)")
    return n


def _check_schema(schema: pa.Schema, path: str) -> None:
    want = [(f.name, f.type) for f in SCHEMA]
    got = [(f.name, f.type) for f in schema]
    if got != want:
        show = ", ".join(f"{n}: {t}" for n, t in got)
        raise ArchiveError(f"{path}: not an hct archive partition (columns {show}; expected "
                           f"{', '.join(f'{n}: {t}' for n, t in want)})")


def read_partition(path: str, columns: list[str] | None = None, *, max_rows: int | None = None) -> pa.Table:
    """Read a partition file, refusing anything that is not one (the error names the file).

    ``max_rows``: the most rows the partition can hold (its manifest's
    ``partition_frames``), checked from the footer before anything is read, so that
    a crafted file cannot unfold into millions of rows.

    >>> read_partition("/no/such/s0000-0000000000-end.parquet")  # doctest: +SKIP
    Traceback (most recent call last):
    hct.dask.partition.ArchiveError: /no/such/...: missing partition file ...
    """
    if not os.path.lexists(path):
        raise ArchiveError(f"{path}: missing partition file (re-run encode_archive to finish the archive)")
    meta = _metadata(path)
    if max_rows is not None and meta.num_rows > max_rows:
        raise ArchiveError(f"{path}: {meta.num_rows} rows, more than the {max_rows} frames a partition of "
                           "this archive holds (a tampered or foreign file)")
    try:
        fh, _ = open_regular(path, ArchiveError)
        with fh:
            return pq.read_table(fh, columns=columns)
    except (OSError, pa.ArrowException) as exc:
        raise ArchiveError(f"{path}: corrupt Parquet partition ({' '.join(str(exc).split())})") from None


def _packed(array: pa.Array) -> tuple[np.ndarray, np.ndarray]:
    """(data, offsets) views of a (Large)BinaryArray's buffers: no copy, slices honoured
    (``array.offset`` selects the offsets; they need not start at 0)."""
    if array.null_count:
        row = next(i for i, v in enumerate(array.is_null().to_pylist()) if v)
        raise ValueError(f"row {row}: null code")
    width = np.int64 if pa.types.is_large_binary(array.type) else np.int32
    _, off_buf, data_buf = array.buffers()
    n = len(array)
    if off_buf is None:  # an empty array may have no buffers at all
        return np.zeros(0, np.uint8), np.zeros(1, width)
    offsets = np.frombuffer(off_buf, dtype=width, count=n + 1, offset=array.offset * np.dtype(width).itemsize)
    data = np.zeros(0, np.uint8) if data_buf is None else np.frombuffer(data_buf, dtype=np.uint8)
    return data, offsets


def index_from_column(column) -> hct.Index:
    """One :class:`hct.Index` over a column of code bytes, without a Python object per row.

    Parameters
    ----------
    column : pyarrow BinaryArray, LargeBinaryArray or ChunkedArray of them
        The ``code`` column of a partition (``bytes(code)`` per row). Slices
        (``array.offset``) and any number of chunks are handled.

    Returns
    -------
    hct.Index
        Index ids are row numbers in the column.

    Raises
    ------
    ValueError, hct.CodeDecodeError
        A null row ("row N") or an undecodable one ("code N of the packed buffer": N
        counts from the start of ``column``); TypeError for a column of another type.

    Example
    -------
    >>> import pyarrow as pa
    >>> codes = [hct.Code.from_bits(["0110000011010110100010"]), hct.Code.from_bits(["0101101001011"])]
    >>> index = index_from_column(pa.array([bytes(c) for c in codes], pa.binary()).slice(1))
    >>> len(index), index[0] == codes[1]
    (1, True)
    """
    if isinstance(column, pa.ChunkedArray):
        chunks = [c for c in column.chunks if len(c)]
        if len(chunks) > 1:
            column = pa.concat_arrays([c.cast(pa.large_binary()) for c in chunks])
        elif chunks:
            column = chunks[0]
        else:
            column = pa.array([], pa.binary())
    if not isinstance(column, pa.Array) or not (pa.types.is_binary(column.type) or pa.types.is_large_binary(column.type)):
        raise TypeError(f"expected a pyarrow binary column of code bytes, got {getattr(column, 'type', type(column).__name__)}")
    data, offsets = _packed(column)
    return hct.Index.from_packed(data, offsets)
