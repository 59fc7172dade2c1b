"""Map files: a compact, versioned, checksummed binary format, and JSON.

Binary layout (format version 2; version 1 files still load)
-------------------------------------------------------------
All integers are unsigned LEB128 varints ("varint") unless stated; floats are IEEE
754 float64, little-endian. Offsets in bytes::

    0       7   magic  b"HCTMAP\\0"
    7       1   format version (2)
    8       ...  sections, each:  tag (1 ASCII byte) | payload length (varint) | payload
    end-4   4   CRC-32 (zlib.crc32) of every preceding byte, little-endian uint32

Sections, written in this order (a reader takes them in any order, skips unknown tags,
and needs ``S`` and ``N``):

``S`` settings
    Compact UTF-8 JSON: ``{"settings": Settings.to_dict() without None fields,
    "detection": {...}, "frames_read": n, "frames_skipped": n}``.
``L`` labels (present when any label is known)
    varint count, then per label: varint byte length, UTF-8 bytes. Nodes and frames
    refer to labels by their position in this table.
``N`` nodes
    varint count, then per node: flags byte (bit 0 timestamp, bit 1 pose, bit 2
    label), varint code length, ``bytes(code)`` (the code's own versioned form, see
    docs/design.md), varint frame index, then if flagged: float64 timestamp; varint
    pose length ``d`` and ``d`` float64; varint label number.
``E`` edges
    varint count, then per edge: varint from, varint to.
``C`` loop closures (present when the map has loop-closure edges)
    varint count, then per loop-closure edge: varint position in the ``E`` list. Readers
    that predate it skip it (the edges themselves are in ``E``).
``F`` frames (optional, per mapping frame; large when poses are stored)
    varint count, then per frame: flags byte (as for nodes, plus bit 3 code, bit 4
    session), zigzag varint of the frame index minus the previous frame's index (the
    first against 0), varint node id, then timestamp / pose / label as for nodes, then
    if flagged: varint code length and ``bytes(code)``; varint session (written when
    not 0). Version 1 had neither bit: its frames have no code and session 0.

A 2-layer map of 12 nodes takes about 300 bytes without its ``F`` section (about 25 of
them per node, the rest settings); with poses and timestamps every mapping frame adds
about 37 bytes, and its code (kept since version 2) the code's size (100-250 bytes
for the census kinds). :func:`save` reports both parts (:class:`FileSize`).

Files are written atomically: a temporary file in the same folder, flushed and
fsync'ed, then ``os.replace`` d over the target; if anything fails the old file is
left intact and the temporary file is removed.

Reading checks, in this order: empty file, foreign file (magic), unknown or future
format version, truncation and checksum, then the content. Every problem raises
:class:`MapFileError` (a ``ValueError``) whose message names the path and the problem.

JSON
----
:func:`to_json` writes ``{"format": "hct-map", "version": 1, "settings": {...},
"detection": {...}, "frames_read": n, "frames_skipped": n, "nodes": [{"id", "kind", "code":
["0101...", ...one string per layer or bit row], "code_bytes": hex of ``bytes(code)`` (what
is read back: it holds a census code's parameters), "frame", "timestamp", "pose", "label"}],
"edges": [[0, 1], ...], "loop_edges": [[5, 0], ...], "frames": [{"index", "node", "timestamp", "pose", "label",
"code_bytes", "session"}]}`` (``"frames"`` is null when left out; a frame's
``"code_bytes"`` is null when it has no code; version 1 documents have neither key).
Floats round-trip exactly.

Example
-------
>>> import hct, os, tempfile
>>> from hct.pipeline import Settings
>>> from hct.topomap import build_map
>>> m = build_map([hct.Code.from_bits(["0110", "101"])] * 3, settings=Settings(code="hull", version="0.1.0"))
>>> path = os.path.join(tempfile.mkdtemp(), "map.hctmap")
>>> size = save(m, path)
>>> load(path, cls=hct.Map) == m
True
"""

from __future__ import annotations

import json
import math
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass

from . import _core
from ._atomic import write_atomic as _atomic_write
from ._json import dumps as strict_dumps
from ._read import open_regular
from .pipeline import Settings
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # for annotations only: the map type is given to the readers (cls=)
    from .topomap import Map

__all__ = [
    "FORMAT_VERSION",
    "MAGIC",
    "FileSize",
    "MapFileError",
    "dumps",
    "from_json",
    "load",
    "load_json",
    "loads",
    "save",
    "save_json",
    "sizes",
    "to_json",
]

MAGIC = b"HCTMAP\0"
#: Binary format version written by this library (and the newest it reads).
FORMAT_VERSION = 2
_HEADER = len(MAGIC) + 1
_CRC = 4

_TS, _POSE, _LABEL = 1, 2, 4
_CODE, _SESSION = 8, 16  # frames only, since version 2


class MapFileError(ValueError):
    """A map file cannot be read: empty, foreign, truncated, corrupt or from a newer version."""


@dataclass(frozen=True)
class FileSize:
    """Size of a saved map in bytes.

    Attributes
    ----------
    total : int
        The whole file.
    frames : int
        The optional per-frame section (tag, length and payload); 0 when left out.
    """

    total: int
    frames: int

    @property
    def map(self) -> int:
        """Everything but the per-frame section: what a robot needs to localise."""
        return self.total - self.frames


# --------------------------------------------------------------------------- varints
def _uvarint(n: int) -> bytes:
    if n < 0:
        raise ValueError(f"varint of a negative number {n}")
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _zigzag(n: int) -> int:
    return 2 * n if n >= 0 else -2 * n - 1


def _unzigzag(z: int) -> int:
    return z >> 1 if not z & 1 else -((z + 1) >> 1)


class _Reader:
    """Bounds-checked reads from one section's payload."""

    def __init__(self, data: bytes, what: str):
        self.data, self.pos, self.what = data, 0, what

    def _fail(self, msg: str):
        raise _Corrupt(f"{self.what}: {msg}")

    def byte(self) -> int:
        if self.pos >= len(self.data):
            self._fail("ends early")
        b = self.data[self.pos]
        self.pos += 1
        return b

    def uvarint(self) -> int:
        shift = n = 0
        while True:
            b = self.byte()
            n |= (b & 0x7F) << shift
            if not b & 0x80:
                return n
            shift += 7
            if shift > 63:
                self._fail("varint longer than 64 bits")

    def take(self, k: int) -> bytes:
        if k > len(self.data) - self.pos:
            self._fail(f"needs {k} more bytes, {len(self.data) - self.pos} left")
        out = self.data[self.pos : self.pos + k]
        self.pos += k
        return out

    def f64(self) -> float:
        return struct.unpack("<d", self.take(8))[0]

    def done(self) -> None:
        if self.pos != len(self.data):
            self._fail(f"{len(self.data) - self.pos} unexpected bytes at the end")


class _Corrupt(Exception):
    pass


# --------------------------------------------------------------------------- encoding
def _labels_table(m: Map, frames: bool) -> tuple[list[str], dict[str, int]]:
    names: dict[str, int] = {}
    for lab in [n.label for n in m.nodes] + ([f.label for f in m.frames] if frames else []):
        if lab is not None and lab not in names:
            names[lab] = len(names)
    return list(names), names


def _meta(ts, pose, label, labels: dict[str, int]) -> tuple[int, bytes]:
    flags, out = 0, bytearray()
    if ts is not None:
        flags |= _TS
        out += struct.pack("<d", float(ts))
    if pose is not None:
        flags |= _POSE
        out += _uvarint(len(pose)) + b"".join(struct.pack("<d", float(v)) for v in pose)
    if label is not None:
        flags |= _LABEL
        out += _uvarint(labels[label])
    return flags, bytes(out)


def _section(tag: bytes, payload: bytes) -> bytes:
    return tag + _uvarint(len(payload)) + payload


def _header_json(m: Map) -> bytes:
    settings = {k: v for k, v in m.settings.to_dict().items() if v is not None}
    doc = {"settings": settings, "detection": m.detection, "frames_read": m.frames_read, "frames_skipped": m.frames_skipped}
    return json.dumps(doc, separators=(",", ":"), ensure_ascii=False).encode("utf-8")


def _encode_chunks(m: Map, frames: bool) -> Iterator[tuple[str, bytes]]:
    """The file's bytes as ``(kind, chunk)``: header, one per section, CRC."""
    if not all(hasattr(m, a) for a in ("nodes", "edges", "assignment", "frames", "settings")):
        raise TypeError(f"expected a hct.topomap.Map, got {type(m).__name__}")
    frames = frames and bool(m.frames)
    names, labels = _labels_table(m, frames)
    crc = 0

    def emit(chunk: bytes) -> bytes:
        nonlocal crc
        crc = zlib.crc32(chunk, crc)
        return chunk

    yield "header", emit(MAGIC + bytes([FORMAT_VERSION]))
    yield "S", emit(_section(b"S", _header_json(m)))
    if names:
        payload = bytearray(_uvarint(len(names)))
        for name in names:
            raw = name.encode("utf-8")
            payload += _uvarint(len(raw)) + raw
        yield "L", emit(_section(b"L", bytes(payload)))
    payload = bytearray(_uvarint(len(m.nodes)))
    for node in m.nodes:
        flags, meta = _meta(node.timestamp, node.pose, node.label, labels)
        code = bytes(node.code)
        payload += bytes([flags]) + _uvarint(len(code)) + code + _uvarint(node.frame) + meta
    yield "N", emit(_section(b"N", bytes(payload)))
    payload = bytearray(_uvarint(len(m.edges)))
    for a, b in m.edges:
        payload += _uvarint(a) + _uvarint(b)
    yield "E", emit(_section(b"E", bytes(payload)))
    if m.loop_edges:
        position = {e: k for k, e in enumerate(m.edges)}
        payload = bytearray(_uvarint(len(m.loop_edges)))
        for e in m.loop_edges:
            payload += _uvarint(position[e])
        yield "C", emit(_section(b"C", bytes(payload)))
    if frames:
        payload = bytearray(_uvarint(len(m.frames)))
        prev = 0
        for info, node in zip(m.frames, m.assignment):
            flags, meta = _meta(info.timestamp, info.pose, info.label, labels)
            if info.code is not None:
                flags |= _CODE
                raw = bytes(info.code)
                meta += _uvarint(len(raw)) + raw
            if info.session:
                flags |= _SESSION
                meta += _uvarint(info.session)
            payload += bytes([flags]) + _uvarint(_zigzag(info.index - prev)) + _uvarint(node) + meta
            prev = info.index
        yield "F", emit(_section(b"F", bytes(payload)))
    yield "crc", struct.pack("<I", crc)


def dumps(m: Map, *, frames: bool = True) -> bytes:
    """The binary map file's bytes. ``frames=False`` leaves out the per-frame section.

    >>> import hct
    >>> from hct.topomap import build_map
    >>> data = dumps(build_map([hct.Code.from_bits(["01"])], settings=Settings(code="hull")))
    >>> data[:7], data[7]
    (b'HCTMAP\\x00', 2)
    """
    return b"".join(chunk for _, chunk in _encode_chunks(m, frames))


def sizes(m: Map, *, frames: bool = True) -> FileSize:
    """Size of the file :func:`save` would write, without writing it."""
    total = frames_part = 0
    for kind, chunk in _encode_chunks(m, frames):
        total += len(chunk)
        if kind == "F":
            frames_part = len(chunk)
    return FileSize(total, frames_part)


def save(m: Map, path, *, frames: bool = True) -> FileSize:
    """Write ``m`` to ``path`` in the binary format, atomically.

    Parameters
    ----------
    m : Map
    path : str or os.PathLike
        Conventionally ``*.hctmap``. The folder must exist.
    frames : bool
        Include the per-frame section (assignment, frame indices, timestamps, poses,
        labels of the mapping run). Without it the file holds what localisation needs.

    Returns
    -------
    FileSize
        ``total`` bytes written and the part taken by the per-frame section.
    """
    frames_part = 0

    def counted():
        nonlocal frames_part
        for kind, chunk in _encode_chunks(m, frames):
            if kind == "F":
                frames_part = len(chunk)
            yield chunk

    total = _atomic_write(path, counted())
    return FileSize(total, frames_part)


# --------------------------------------------------------------------------- decoding
def _describe_foreign(data: bytes) -> str:
    head = data[:16]
    if head.startswith(b"\x89PNG"):
        return "a PNG image"
    if head.startswith(b"\xff\xd8"):
        return "a JPEG image"
    if head.lstrip()[:1] in (b"{", b"["):
        return "a JSON document (use Map.load_json)"
    if head.startswith(b"\x1f\x8b"):
        return "a gzip archive"
    if head.startswith(b"PK"):
        return "a zip archive"
    return f"unknown content starting with {head!r}"


def _split_sections(data: bytes) -> list[tuple[bytes, bytes]]:
    """Sections between the header and the CRC; raises _Corrupt with a truncation hint."""
    end = len(data) - _CRC
    pos = _HEADER
    out = []
    while pos < end:
        tag = data[pos : pos + 1]
        r = _Reader(data[pos + 1 : end], f"section {tag!r}")
        try:
            n = r.uvarint()
        except _Corrupt:
            raise _Corrupt(f"truncated or corrupt: the length of section {tag!r} at byte {pos} runs past the end") from None
        start = pos + 1 + r.pos
        if start + n > end:
            raise _Corrupt(
                f"truncated or corrupt: section {tag!r} at byte {pos} needs {n} bytes, only {max(end - start, 0)} follow"
            )
        out.append((tag, data[start : start + n]))
        pos = start + n
    return out


def _read_meta(r: _Reader, flags: int, labels: list[str], *, allowed: int = _TS | _POSE | _LABEL):
    if flags & ~allowed:
        r._fail(f"unknown flags {flags:#x}")
    ts = r.f64() if flags & _TS else None
    pose = None
    if flags & _POSE:
        d = r.uvarint()
        if d > 64:
            r._fail(f"pose of {d} values")
        pose = tuple(r.f64() for _ in range(d))
    label = None
    if flags & _LABEL:
        k = r.uvarint()
        if k >= len(labels):
            r._fail(f"label number {k} outside the table of {len(labels)}")
        label = labels[k]
    return ts, pose, label


def _read_frame_extra(r: _Reader, flags: int, i: int):
    """A frame's code and session (format version 2)."""
    code = None
    if flags & _CODE:
        raw = r.take(r.uvarint())
        try:
            code = _core.Code.from_bytes(raw)
        except (ValueError, _core.CodeDecodeError) as exc:
            r._fail(f"frame {i}: bad code: {exc}")
    session = r.uvarint() if flags & _SESSION else 0
    return code, session


def _check_header(data: bytes) -> None:
    """Magic and version, from the first bytes alone (before a big file is read)."""
    if not data:
        raise _Corrupt("empty file")
    if len(data) < len(MAGIC) and MAGIC.startswith(data):
        raise _Corrupt(f"truncated: only {len(data)} bytes")
    if not data.startswith(MAGIC):
        raise _Corrupt(f"not an HCT map file: it looks like {_describe_foreign(data)}")
    if len(data) < _HEADER:
        raise _Corrupt(f"truncated: only {len(data)} bytes")
    version = data[len(MAGIC)]
    if version > FORMAT_VERSION:
        raise _Corrupt(
            f"format version {version} is newer than this library reads (up to {FORMAT_VERSION}); "
            "upgrade hct (or the file is damaged)"
        )
    if version < 1:
        raise _Corrupt(f"unknown format version {version}")


def _count(v, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**63:
        raise _Corrupt(f"{what} must be an integer in [0, 2^63), got {_short(v)}")
    return v


def _short(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _scalar(v) -> bool:
    return v is None or isinstance(v, (bool, int, str)) or (isinstance(v, float) and math.isfinite(v))


def _head_fields(head) -> tuple[Settings, dict, int, int]:
    """Settings, detection, frames_read, frames_skipped of a map, every field checked.

    Shared by the binary settings section and the JSON document, which hold the same
    keys; anything out of type or range is a _Corrupt, not an error later on.
    """
    if not isinstance(head, dict):
        raise _Corrupt(f"expected a JSON object, got {type(head).__name__}")
    if "settings" not in head:
        raise _Corrupt("no settings")
    try:
        settings = Settings.from_dict(head["settings"])
    except (TypeError, ValueError, KeyError, OverflowError) as exc:
        raise _Corrupt(f"settings: {exc}") from None
    detection = head.get("detection")
    detection = {} if detection is None else detection
    if not isinstance(detection, dict) or not all(isinstance(k, str) and _scalar(v) for k, v in detection.items()):
        raise _Corrupt(f"detection must be an object of numbers and strings, got {_short(detection)}")
    frames_read = _count(head.get("frames_read", 0), "frames_read")
    frames_skipped = _count(head.get("frames_skipped", 0), "frames_skipped")
    return settings, dict(detection), frames_read, frames_skipped


def _json(text: str):
    # Deep nesting exhausts the parser's recursion; it is a bad file like any other.
    try:
        return json.loads(text)
    except RecursionError:
        raise _Corrupt("JSON nested too deeply") from None


def _decode(data: bytes, cls) -> Map:
    _check_header(data)
    version = data[len(MAGIC)]
    if len(data) < _HEADER + _CRC:
        raise _Corrupt(f"truncated: {len(data)} bytes, shorter than header and checksum")
    stored = struct.unpack("<I", data[-_CRC:])[0]
    if zlib.crc32(data[:-_CRC]) != stored:
        _split_sections(data)  # a more precise message when the file was cut short
        raise _Corrupt("checksum mismatch: the file is corrupt (CRC-32 does not match its content)")
    sections: dict[bytes, bytes] = {}
    for tag, payload in _split_sections(data):
        if tag in sections:
            raise _Corrupt(f"section {tag!r} appears twice")
        sections[tag] = payload
    for tag in (b"S", b"N"):
        if tag not in sections:
            raise _Corrupt(f"missing section {tag!r}")

    try:
        head = _json(sections[b"S"].decode("utf-8"))
        settings, detection, frames_read, frames_skipped = _head_fields(head)
    except (UnicodeDecodeError, json.JSONDecodeError, _Corrupt) as exc:
        raise _Corrupt(f"settings section: {exc}") from None

    labels: list[str] = []
    if b"L" in sections:
        r = _Reader(sections[b"L"], "labels section")
        for _ in range(r.uvarint()):
            try:
                labels.append(r.take(r.uvarint()).decode("utf-8"))
            except UnicodeDecodeError as exc:
                r._fail(str(exc))
        r.done()

    r = _Reader(sections[b"N"], "nodes section")
    nodes = []
    for i in range(r.uvarint()):
        flags = r.byte()
        raw = r.take(r.uvarint())
        try:
            code = _core.Code.from_bytes(raw)
        except (ValueError, _core.CodeDecodeError) as exc:
            r._fail(f"node {i}: bad code: {exc}")
        frame = r.uvarint()
        ts, pose, label = _read_meta(r, flags, labels)
        nodes.append(cls.Node(i, code, frame, ts, pose, label))
    r.done()

    edges = []
    if b"E" in sections:
        r = _Reader(sections[b"E"], "edges section")
        edges = [(r.uvarint(), r.uvarint()) for _ in range(r.uvarint())]
        r.done()
    loop_edges = []
    if b"C" in sections:
        r = _Reader(sections[b"C"], "loop-closure section")
        for _ in range(r.uvarint()):
            k = r.uvarint()
            if k >= len(edges):
                r._fail(f"edge number {k} outside the {len(edges)} edges")
            loop_edges.append(edges[k])
        r.done()

    infos, assignment = [], []
    if b"F" in sections:
        r = _Reader(sections[b"F"], "frames section")
        prev = 0
        allowed = _TS | _POSE | _LABEL | (_CODE | _SESSION if version >= 2 else 0)
        for i in range(r.uvarint()):
            flags = r.byte()
            index = prev + _unzigzag(r.uvarint())
            node = r.uvarint()
            ts, pose, label = _read_meta(r, flags, labels, allowed=allowed)
            code, session = _read_frame_extra(r, flags, i)
            infos.append(cls.FrameInfo(index, ts, pose, label, code, session))
            assignment.append(node)
            prev = index
        r.done()
    try:
        return cls(tuple(nodes), tuple(edges), tuple(assignment), tuple(infos), settings, frames_read, frames_skipped,
                   detection, loop_edges=tuple(loop_edges))
    except (ValueError, TypeError) as exc:
        raise _Corrupt(f"inconsistent content: {exc}") from None


def loads(data: bytes, *, cls, path=None) -> Map:
    """Parse a binary map file's bytes. ``path`` only names the source in errors."""
    # bytes(n) of an int would allocate n zero bytes.
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"expected bytes, got {type(data).__name__}")
    try:
        return _decode(bytes(data), cls)
    except _Corrupt as exc:
        raise MapFileError(f"{path if path is not None else '<bytes>'}: {exc}") from None


def load(path, *, cls) -> Map:
    """Read a map saved by :func:`save`.

    Raises
    ------
    MapFileError
        Empty, foreign (not a map file), truncated, corrupt or future-version file,
        not a regular file (a folder, ``/dev/zero``), or larger than
        :data:`hct.limits.MAX_FILE_BYTES`; the message names the path and the problem.
    FileNotFoundError
        No such file.
    """
    path = os.fspath(path)
    fh, _ = open_regular(path, MapFileError)
    with fh:
        # The header first: a large foreign file is refused without reading it.
        data = fh.read(_HEADER)
        try:
            _check_header(data)
        except _Corrupt as exc:
            raise MapFileError(f"{path}: {exc}") from None
        data += fh.read()
    return loads(data, cls=cls, path=path)


# --------------------------------------------------------------------------- JSON
def _json_doc(m: Map, frames: bool) -> dict:
    doc = {
        "format": "hct-map",
        "version": FORMAT_VERSION,
        "settings": m.settings.to_dict(),
        "detection": m.detection,
        "frames_read": m.frames_read,
        "frames_skipped": m.frames_skipped,
        "nodes": [
            {"id": n.id, "kind": n.code.kind, "code": list(n.code.bits), "code_bytes": bytes(n.code).hex(),
             "frame": n.frame, "timestamp": n.timestamp,
             "pose": None if n.pose is None else list(n.pose), "label": n.label}
            for n in m.nodes
        ],
        "edges": [list(e) for e in m.edges],
        "loop_edges": [list(e) for e in m.loop_edges],
        "frames": None,
    }
    if frames:
        doc["frames"] = [
            {"index": f.index, "node": a, "timestamp": f.timestamp,
             "pose": None if f.pose is None else list(f.pose), "label": f.label,
             "code_bytes": None if f.code is None else bytes(f.code).hex(), "session": f.session}
            for f, a in zip(m.frames, m.assignment)
        ]
    return doc


def to_json(m: Map, *, frames: bool = True, indent: int | None = None) -> str:
    """The map as a JSON document (see the module docstring for its fields)."""
    # Strict JSON: NaN / inf as null (a pose value reloads as NaN, a timestamp as None).
    return strict_dumps(_json_doc(m, frames), indent=indent, ensure_ascii=False)


def _pose(p):
    return None if p is None else tuple(float(v) for v in p)


def from_json(text: str, *, cls, path=None) -> Map:
    """Parse :func:`to_json` output; problems raise :class:`MapFileError`."""
    where = path if path is not None else "<json>"
    try:
        doc = _json(text)
    except json.JSONDecodeError as exc:
        raise MapFileError(f"{where}: not valid JSON: {exc}") from None
    except _Corrupt as exc:
        raise MapFileError(f"{where}: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != "hct-map":
        raise MapFileError(f"{where}: not an HCT map JSON document (no \"format\": \"hct-map\")")
    version = doc.get("version")
    if not isinstance(version, int) or version > FORMAT_VERSION or version < 1:
        raise MapFileError(f"{where}: unsupported map format version {version!r} (this library reads up to {FORMAT_VERSION})")
    try:
        return _map_from_doc(doc, cls)
    except _Corrupt as exc:
        raise MapFileError(f"{where}: bad map JSON: {exc}") from None


def _field(obj, key: str, what: str, conv, *, required: bool = False):
    """``conv(obj[key])``; a missing key or null is None unless ``required``."""
    if not isinstance(obj, dict):
        raise _Corrupt(f"{what}: expected an object, got {_short(obj)}")
    v = obj.get(key)
    if v is None:
        if required:
            raise _Corrupt(f"{what}: no {key!r}")
        return None
    try:
        return conv(v)
    except (TypeError, ValueError, OverflowError) as exc:
        raise _Corrupt(f"{what}: bad {key!r} {_short(v)}: {exc}") from None


def _as_int(v) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**63:
        raise ValueError("expected an integer in [0, 2^63)")
    return v


def _as_float(v) -> float:
    # Non-finite values are allowed: the binary format stores any float64, and
    # json.dumps writes them as NaN / Infinity.
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError("expected a number")
    return float(v)


def _as_str(v) -> str:
    if not isinstance(v, str):
        raise TypeError("expected a string")
    return v


def _as_pose(v) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) > 64:
        raise TypeError("expected a list of at most 64 numbers")
    return tuple(math.nan if x is None else _as_float(x) for x in v)


def _as_bits(v) -> list[str]:
    if not isinstance(v, list) or not all(isinstance(b, str) for b in v):
        raise TypeError("expected a list of bit strings")
    longest = max(_core.MAX_LAYER_BITS, _core.MAX_CENSUS_BITS)
    if any(len(b) > longest for b in v):
        raise ValueError(f"a row of more than {longest} bits, over the limit of any code kind")
    return v


def _as_code(v):
    return _core.Code.from_bits(_as_bits(v))


def _as_code_bytes(v):
    if not isinstance(v, str) or len(v) > 2 * 16384:
        raise TypeError("expected the hex of a code's bytes")
    return _core.Code.from_bytes(bytes.fromhex(v))


def _as_edge(v) -> tuple[int, int]:
    if not isinstance(v, list) or len(v) != 2:
        raise TypeError("expected [from, to]")
    return _as_int(v[0]), _as_int(v[1])


def _map_from_doc(doc: dict, cls) -> Map:
    settings, detection, frames_read, frames_skipped = _head_fields(doc)
    nodes_doc, edges_doc, frames_doc = doc.get("nodes"), doc.get("edges"), doc.get("frames") or []
    for key, v in (("nodes", nodes_doc), ("edges", edges_doc), ("frames", frames_doc)):
        if not isinstance(v, list):
            raise _Corrupt(f"{key!r} must be a list, got {_short(v)}")
    nodes = []
    for i, n in enumerate(nodes_doc):
        what = f"node {i}"
        # Census codes need their parameters, which only the bytes hold; JSON written
        # before census codes has hull bits only. When both are there they must agree.
        bits = _field(n, "code", what, _as_bits, required="code_bytes" not in n)
        if "code_bytes" in n:
            code = _field(n, "code_bytes", what, _as_code_bytes, required=True)
            if bits is not None and tuple(bits) != code.bits:
                raise _Corrupt(f"{what}: 'code' and 'code_bytes' disagree")
        else:
            code = _field(n, "code", what, _as_code, required=True)
        nodes.append(cls.Node(
            _field(n, "id", what, _as_int, required=True), code,
            _field(n, "frame", what, _as_int, required=True), _field(n, "timestamp", what, _as_float),
            _field(n, "pose", what, _as_pose), _field(n, "label", what, _as_str),
        ))
    edges = [_field({"edge": e}, "edge", f"edge {i}", _as_edge, required=True) for i, e in enumerate(edges_doc)]
    loop_doc = doc.get("loop_edges") or []
    if not isinstance(loop_doc, list):
        raise _Corrupt(f"'loop_edges' must be a list, got {_short(loop_doc)}")
    loop_edges = [_field({"edge": e}, "edge", f"loop edge {i}", _as_edge, required=True) for i, e in enumerate(loop_doc)]
    infos, assignment = [], []
    for i, f in enumerate(frames_doc):
        what = f"frame {i}"
        infos.append(cls.FrameInfo(
            _field(f, "index", what, _as_int, required=True), _field(f, "timestamp", what, _as_float),
            _field(f, "pose", what, _as_pose), _field(f, "label", what, _as_str),
            _field(f, "code_bytes", what, _as_code_bytes), _field(f, "session", what, _as_int) or 0,
        ))
        assignment.append(_field(f, "node", what, _as_int, required=True))
    try:
        return cls(tuple(nodes), tuple(edges), tuple(assignment), tuple(infos), settings, frames_read,
                   frames_skipped, detection, loop_edges=tuple(loop_edges))
    except (ValueError, TypeError) as exc:
        raise _Corrupt(f"inconsistent content: {exc}") from None


def save_json(m: Map, path, *, frames: bool = True, indent: int | None = 1) -> int:
    """Write :func:`to_json` to ``path`` atomically (UTF-8); returns the bytes written."""
    return _atomic_write(path, [to_json(m, frames=frames, indent=indent).encode("utf-8")])


def load_json(path, *, cls) -> Map:
    """Read a map written by :func:`save_json`; problems raise :class:`MapFileError`."""
    path = os.fspath(path)
    fh, _ = open_regular(path, MapFileError)
    with fh:
        raw = fh.read()
    if not raw:
        raise MapFileError(f"{path}: empty file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        what = _describe_foreign(raw) if not raw.startswith(MAGIC) else "a binary HCT map (use Map.load)"
        raise MapFileError(f"{path}: not a JSON map file: it looks like {what}") from None
    return from_json(text, cls=cls, path=path)
