"""The archive's manifest: settings, sources, read options and the partition plan.

``<archive>/_hct_manifest.json`` is written (atomically) before any partition. It
names every partition in **archive order** -- sources in the order given, ranges in
frame order -- which is also the files' lexicographic order. A re-run must ask for
exactly the same archive (same sources, settings, options and plan), or it is
refused: mixing codes made with other settings would make the archive meaningless.

Example
-------
>>> plan_source(0, "/data/run1", length=2500, partition_frames=1000)  # doctest: +SKIP
[Partition(source=0, path='/data/run1', start=0, stop=1000, stride=1), ..., stop=None, ...]
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

import hct

from .._atomic import create_atomic, write_atomic
from .._read import open_regular
from ..pipeline import Settings
from .partition import ArchiveError, Partition

__all__ = ["FORMAT", "MANIFEST", "Manifest", "load_manifest", "plan_source", "read_options_of"]

MANIFEST = "_hct_manifest.json"  # leading "_": pyarrow and dask skip it when reading the dataset
FORMAT = "hct-archive"
VERSION = 1
_MAX_MANIFEST_BYTES = 256 * 1024 * 1024

#: ``read_sequence`` options an archive accepts besides ``start``, ``stop``, ``stride``.
_PASSED_OPTIONS = ("grayscale", "camera", "topic", "odometry")


def read_options_of(options: dict) -> tuple[dict, int, int | None, int | None]:
    """Split ``**read_options`` into the passed-through ones and (stride, start, stop).

    Time ranges are refused: partitions are ranges of frame indices.

    >>> read_options_of({"stride": 2, "camera": "std_cam"})
    ({'camera': 'std_cam'}, 2, None, None)
    """
    opts = dict(options)
    stride = opts.pop("stride", 1)
    start = opts.pop("start", None)
    stop = opts.pop("stop", None)
    for name in ("t_start", "t_stop"):
        if opts.pop(name, None) is not None:
            raise ValueError(f"encode_archive: {name}= is not supported (partitions are ranges of frame "
                             "indices); select frames with start=, stop= and stride=")
    unknown = sorted(set(opts) - set(_PASSED_OPTIONS))
    if unknown:
        raise TypeError(f"encode_archive: unknown read option(s) {', '.join(unknown)} (read_sequence takes "
                        f"stride, start, stop, {', '.join(_PASSED_OPTIONS)})")
    for name, v in (("stride", stride), ("start", start), ("stop", stop)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
            raise TypeError(f"{name} must be an int, got {v!r}")
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    return {k: v for k, v in opts.items() if v is not None}, stride, start, stop


def plan_source(number: int, path: str, *, partition_frames: int, stride: int = 1, start: int | None = None,
                stop: int | None = None, options: dict | None = None) -> list[Partition]:
    """The partitions of one source: ``partition_frames`` selected frames each.

    The source is opened (not decoded) to learn its length. The last range is open
    (``stop=None``) unless ``stop`` was given, so frames past an estimated video
    length are still read. A source of unknown length is one partition.
    """
    opts = options or {}
    length = hct.read_sequence(path, **opts).length
    if length is None:
        return [Partition(number, path, start or 0, stop, stride)]
    first, last, _ = slice(start, stop).indices(length)
    selected = len(range(first, last, stride))
    step = partition_frames * stride
    parts = []
    for p in range(-(-selected // partition_frames)):
        lo = first + p * step
        final = (p + 1) * partition_frames >= selected
        # The last range ends where asked (a video's length may be an underestimate), or is open.
        end = None if stop is None else (stop if stop >= 0 else last)
        hi = end if final else lo + step
        parts.append(Partition(number, path, lo, hi, stride))
    return parts


@dataclass(frozen=True)
class Manifest:
    """What an archive holds and how it was made (see the module docstring)."""

    settings: Settings           # the settings the codes were made with (ring resolved)
    requested: dict              # the settings as asked for (compared on a re-run)
    sources: tuple[str, ...]     # absolute paths
    read_options: dict           # stride / start / stop and the passed-through options
    partition_frames: int
    partitions: tuple[Partition, ...]

    def to_dict(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "hct_version": hct.__version__,
            "settings": self.settings.to_dict(),
            "requested": self.requested,
            "sources": list(self.sources),
            "read_options": self.read_options,
            "partition_frames": self.partition_frames,
            "partitions": [p.to_dict() for p in self.partitions],
        }

    def capacity(self, p: Partition) -> int:
        """The most rows partition ``p`` can hold: its frames, at most ``partition_frames``."""
        if p.stop is None:
            return self.partition_frames
        return min(self.partition_frames, len(range(p.start, p.stop, p.stride)))

    def request(self) -> dict:
        """The fields a re-run must match."""
        d = self.to_dict()
        return {k: d[k] for k in ("requested", "sources", "read_options", "partition_frames", "partitions")}

    def write(self, folder: str) -> None:
        write_atomic(os.path.join(folder, MANIFEST), self._bytes())

    def create(self, folder: str) -> bool:
        """Write the manifest only if there is none yet; False when another run was first."""
        try:
            create_atomic(os.path.join(folder, MANIFEST), self._bytes())
        except FileExistsError:
            return False
        return True

    def _bytes(self) -> bytes:
        return (json.dumps(self.to_dict(), indent=1) + "\n").encode()

    @classmethod
    def from_dict(cls, d, where: str) -> "Manifest":
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ArchiveError(f"{where}: not an hct archive manifest")
        if d.get("version") != VERSION:
            raise ArchiveError(f"{where}: archive format version {d.get('version')!r}; this hct reads {VERSION}")
        try:
            m = cls(
                settings=Settings.from_dict(d["settings"]),
                requested=dict(d["requested"]),
                sources=tuple(str(s) for s in d["sources"]),
                read_options=dict(d["read_options"]),
                partition_frames=int(d["partition_frames"]),
                partitions=tuple(Partition.from_dict(p) for p in d["partitions"]),
            )
        except ArchiveError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise ArchiveError(f"{where}: bad manifest ({type(exc).__name__}: {exc})") from None
        m._check(where)
        return m

    def _check(self, where: str) -> None:
        # What encode_archive never writes: a tampered manifest would make search
        # return nothing, or rows twice.
        if self.partition_frames < 1:
            raise ArchiveError(f"{where}: partition_frames {self.partition_frames} is not positive")
        if not self.partitions:
            raise ArchiveError(f"{where}: no partitions (an archive holds at least one)")
        files = [p.file for p in self.partitions]
        if len(set(files)) != len(files):
            dup = next(f for f in files if files.count(f) > 1)
            raise ArchiveError(f"{where}: partition {dup} is listed {files.count(dup)} times")
        if files != sorted(files):
            raise ArchiveError(f"{where}: the partitions are not in archive order")
        for p in self.partitions:
            if not 0 <= p.source < len(self.sources) or self.sources[p.source] != p.path:
                raise ArchiveError(f"{where}: partition {p.file} names source {p.source} ({p.path!r}), "
                                   "which is not that source of the manifest")
            if p.stride < 1 or p.start < 0 or (p.stop is not None and p.stop < p.start):
                raise ArchiveError(f"{where}: partition {p.file}: not a frame range")


def load_manifest(folder) -> Manifest:
    """Read ``<folder>/_hct_manifest.json``; :class:`ArchiveError` names what is wrong."""
    folder = os.fspath(folder)
    where = os.path.join(folder, MANIFEST)
    if not os.path.isdir(folder):
        raise ArchiveError(f"{folder}: no such archive folder")
    if not os.path.exists(where):
        raise ArchiveError(f"{folder}: not an hct archive (no {MANIFEST})")
    fh, _ = open_regular(where, ArchiveError, limit=_MAX_MANIFEST_BYTES)
    with fh:
        try:
            d = json.loads(fh.read().decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise ArchiveError(f"{where}: not valid JSON ({exc})") from None
    return Manifest.from_dict(d, where)
