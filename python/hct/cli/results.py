"""Per-frame localisation results as CSV or JSON records (``hct localize`` output).

A record is a plain dict with the keys of :data:`FIELDS`; ``pose`` is split into
``x, y, heading`` in CSV and kept as a list in JSON; ``top_k`` is a list of
``(node, score)`` pairs (CSV: ``"node:score node:score ..."``).

Examples
--------
>>> rec = {"frame": 3, "node": 1, "score": 0.9, "label": "CR", "true_label": "CR",
...        "timestamp": None, "pose": None, "top_k": [(1, 0.9), (0, 0.5)]}
>>> rows = read_records_text(format_records([rec], "csv"), "csv")
>>> rows[0]["node"], rows[0]["correct"], rows[0]["top_k"]
(1, True, [(1, 0.9), (0, 0.5)])
"""

from __future__ import annotations

import csv
import io
import json
import math
import os

from .._json import dumps as strict_dumps
from .._read import open_regular

__all__ = ["FIELDS", "format_records", "read_records_text", "read_results", "to_record"]

#: Keys of a record, in CSV column order (``pose`` is written as x, y, heading).
FIELDS = ("frame", "node", "score", "label", "true_label", "correct", "timestamp", "pose", "top_k", "path",
          "map_frame", "confidence", "new_place")
_CSV_COLUMNS = ("frame", "node", "score", "label", "true_label", "correct", "timestamp",
                "x", "y", "heading", "top_k", "path", "map_frame", "confidence", "new_place")


def _get(obj, name, default=None):
    if isinstance(obj, dict):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _num(v):
    if v is None:
        return None
    try:
        f = float(v)
    except OverflowError:  # an int beyond float range
        raise ValueError(f"number out of range: {str(v)[:40]}") from None
    return f if math.isfinite(f) else None


def _pair(entry) -> tuple[int | None, float | None]:
    """A top-k entry as (node, score), whatever shape the localiser used."""
    if hasattr(entry, "node"):
        return _int(entry.node), _num(getattr(entry, "score", None))
    if isinstance(entry, dict):
        return _int(entry.get("node")), _num(entry.get("score"))
    if isinstance(entry, (tuple, list)):
        if not entry:
            raise ValueError("empty top-k entry")
        return _int(entry[0]), (_num(entry[1]) if len(entry) > 1 else None)
    return _int(entry), None


def _int(v):
    """An integer that fits int64 (frame and node numbers), or None."""
    if v is None:
        return None
    if isinstance(v, float) and not (math.isfinite(v) and v.is_integer()):
        raise ValueError(f"expected an integer, got {v!r}")
    n = int(v)
    if not -(2**63) <= n < 2**63:
        raise ValueError(f"integer out of range: {str(n)[:40]}")
    return n


def to_record(result) -> dict:
    """A localisation result (``hct.Recognition`` or a dict) as a plain record.

    ``correct`` is ``label == true_label`` when both are known, else ``None``.

    Examples
    --------
    >>> to_record({"frame": 0, "node": 2, "label": "a", "true_label": "b"})["correct"]
    False
    """
    frame = _get(result, "frame")
    # A Frame object instead of an index is accepted, too.
    if frame is not None and hasattr(frame, "index"):
        frame = frame.index
    label = _get(result, "label")
    true_label = _get(result, "true_label")
    pose = _get(result, "pose")
    if pose is not None:
        pose = [_num(v) for v in pose]
        if not pose or any(v is None for v in pose[:2]):
            pose = None
    return {
        "frame": _int(frame),
        "node": _int(_get(result, "node")),
        "score": _num(_get(result, "score")),
        "label": None if label is None else str(label),
        "true_label": None if true_label is None else str(true_label),
        "correct": None if label is None or true_label is None else str(label) == str(true_label),
        "timestamp": _num(_get(result, "timestamp")),
        "pose": pose,
        "top_k": [_pair(e) for e in (_get(result, "top_k") or ())],
        "path": None if _get(result, "path") is None else str(_get(result, "path")),
        "map_frame": _int(_get(result, "map_frame")),
        "confidence": _num(_get(result, "confidence")),
        "new_place": None if _get(result, "new_place") is None else bool(_get(result, "new_place")),
    }


def _fmt_float(v) -> str:
    return "" if v is None else repr(float(v))


def format_records(results, fmt: str = "csv") -> str:
    """Results (Recognitions or records) as CSV or JSON text.

    Examples
    --------
    >>> print(format_records([{"frame": 0, "node": 1, "score": 0.5}], "csv").splitlines()[1])
    0,1,0.5,,,,,,,,,,,,
    """
    records = [to_record(r) for r in results]
    if fmt == "json":
        out = []
        for r in records:
            r = dict(r)
            r["top_k"] = [{"node": n, "score": s} for n, s in r["top_k"]]
            out.append(r)
        # ensure_ascii (the default) writes a non-UTF-8 file name's surrogate escapes
        # as \udcXX, which json.loads turns back into the same str: lossless.
        return strict_dumps(out, indent=1) + "\n"
    if fmt != "csv":
        raise ValueError(f"format must be 'csv' or 'json', got {fmt!r}")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_CSV_COLUMNS)
    for r in records:
        pose = list(r["pose"] or []) + [None] * 3
        w.writerow([
            "" if r["frame"] is None else r["frame"],
            "" if r["node"] is None else r["node"],
            _fmt_float(r["score"]),
            r["label"] or "",
            r["true_label"] or "",
            "" if r["correct"] is None else int(r["correct"]),
            _fmt_float(r["timestamp"]),
            _fmt_float(pose[0]), _fmt_float(pose[1]), _fmt_float(pose[2]),
            " ".join(f"{n}:{'' if s is None else format(s, '.6g')}" for n, s in r["top_k"]),
            r["path"] or "",
            "" if r["map_frame"] is None else r["map_frame"],
            _fmt_float(r["confidence"]),
            "" if r["new_place"] is None else int(r["new_place"]),
        ])
    return buf.getvalue()


def _opt(text: str, conv):
    text = text.strip()
    return None if text == "" else conv(text)


def read_records_text(text: str, fmt: str, *, name: str = "results") -> list[dict]:
    """Parse CSV or JSON text written by :func:`format_records` back into records.

    Raises
    ------
    ValueError
        On anything that is not such a file, naming ``name`` and the bad line.
    """
    if fmt == "json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"{name}: not valid JSON ({e})") from None
        except RecursionError:
            raise ValueError(f"{name}: JSON nested too deeply") from None
        if isinstance(data, dict) and "results" in data:
            data = data["results"]
        if not isinstance(data, list) or not all(isinstance(d, dict) for d in data):
            raise ValueError(f"{name}: expected a JSON list of per-frame results")
        try:
            return [to_record(d) for d in data]
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name}: bad value in a result ({e})") from None
    if fmt != "csv":
        raise ValueError(f"format must be 'csv' or 'json', got {fmt!r}")
    # csv refuses fields over 128 KiB by default (a process-wide setting): a long
    # top-k list is legitimate, and no field can be longer than the text itself.
    old_limit = csv.field_size_limit()
    csv.field_size_limit(max(old_limit, len(text)))
    try:
        return _read_csv(text, name)
    except csv.Error as e:
        raise ValueError(f"{name}: not a results CSV ({e})") from None
    finally:
        csv.field_size_limit(old_limit)


def _read_csv(text: str, name: str) -> list[dict]:
    reader = csv.DictReader(io.StringIO(text))
    if reader.fieldnames is None or "frame" not in reader.fieldnames or "node" not in reader.fieldnames:
        raise ValueError(f"{name}: not a results CSV (needs the columns frame and node, as written by 'hct localize')")
    out = []
    for line, row in enumerate(reader, start=2):
        try:
            row = {k: (v or "") for k, v in row.items() if k is not None}
            xs = [_opt(row.get(k, ""), float) for k in ("x", "y", "heading")]
            top = []
            for item in row.get("top_k", "").split():
                n, _, s = item.partition(":")
                top.append((int(n), _opt(s, float)))
            out.append(to_record({
                "frame": _opt(row["frame"], int),
                "node": _opt(row["node"], int),
                "score": _opt(row.get("score", ""), float),
                "label": _opt(row.get("label", ""), str),
                "true_label": _opt(row.get("true_label", ""), str),
                "timestamp": _opt(row.get("timestamp", ""), float),
                "pose": None if xs[0] is None or xs[1] is None else [xs[0], xs[1], xs[2] or 0.0],
                "top_k": top,
                "path": _opt(row.get("path", ""), str),
                "map_frame": _opt(row.get("map_frame", ""), int),
                "confidence": _opt(row.get("confidence", ""), float),
                "new_place": _opt(row.get("new_place", ""), lambda t: bool(int(t))),
            }))
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name}: line {line}: bad value ({e})") from None
    return out


def read_results(path) -> list[dict]:
    """Read a results file written by ``hct localize`` (CSV or JSON, told apart by
    content).

    Examples
    --------
    >>> recs = read_results("run2.csv")          # doctest: +SKIP
    >>> recs[0]["node"], recs[0]["correct"]      # doctest: +SKIP
    (0, True)
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such results file")
    fh, _ = open_regular(path, ValueError)
    with fh:
        raw = fh.read()
    if b"\0" in raw:
        raise ValueError(f"{path}: not a results file (binary data)")
    # surrogateescape: file names that are not UTF-8 were written as their raw bytes.
    text = raw.decode("utf-8", "surrogateescape")
    fmt = "json" if text.lstrip()[:1] in ("[", "{") else "csv"
    return read_records_text(text, fmt, name=path)
