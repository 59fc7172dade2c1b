"""A map as a ``networkx`` graph, and as GraphML or node-link JSON for other tools.

Needs the optional extra ``pip install 'hull-census[graph]'`` (networkx).

Nodes are keyed by node id and carry ``label``, ``pose`` (``(x, y, yaw)`` or ``None``),
``timestamp``, ``frame`` and ``code`` (``bytes(code)``, the code's own binary form).
Edges carry ``transitions``: how many times the mapping run moved between the two
nodes (counted from the per-frame assignment, within each session; one per map edge
when the map was saved without it), ``loop_closure`` (True for the edges that loop
closures made, :attr:`hct.Map.loop_edges`), and ``distance`` in metres when both nodes
have poses.

In the files, which hold only plain values, a node's ``pose`` becomes ``x``, ``y``,
``yaw``, its ``code`` the hex string ``code_hex`` plus the readable ``bits`` (layers
separated by spaces), and ``None`` values are left out.

Examples
--------
>>> import networkx as nx                                     # doctest: +SKIP
>>> g = hct.Map.load("run1.hctmap").to_networkx()             # doctest: +SKIP
>>> nx.shortest_path(g, 0, 7, weight="distance")              # doctest: +SKIP
[0, 1, 2, 5, 7]
"""

from __future__ import annotations

import io
import json
import math
import os
import re
from collections import Counter

from ._atomic import write_atomic
from ._extras import require
from ._json import dumps as strict_dumps

__all__ = ["FORMATS", "export", "format_for", "to_networkx", "to_portable"]

#: Export formats by file suffix.
FORMATS = {".graphml": "graphml", ".json": "json"}
_PURPOSE = "the map as a graph"


def _nx():
    return require("networkx", "graph", _PURPOSE)


def _transitions(m) -> Counter:
    counts: Counter = Counter()
    sessions = [f.session for f in m.frames]
    for k, (a, b) in enumerate(zip(m.assignment, m.assignment[1:])):
        if a != b and sessions[k] == sessions[k + 1]:  # a new session is a new run, not a move
            counts[(min(a, b), max(a, b))] += 1
    for a, b in m.edges:
        key = (min(a, b), max(a, b))
        if a != b and key not in counts:
            counts[key] += 1
    return counts


def to_networkx(m):
    """``m`` (a :class:`hct.Map`) as an undirected ``networkx.Graph``; see the module docstring.

    The graph's own attributes hold the map's settings and detection parameters.
    """
    nx = _nx()
    g = nx.Graph(settings=m.settings.to_dict(), detection=dict(m.detection),
                 frames_read=m.frames_read, frames_skipped=m.frames_skipped)
    for n in m.nodes:
        g.add_node(n.id, label=n.label, pose=None if n.pose is None else tuple(n.pose),
                   timestamp=n.timestamp, frame=n.frame, code=bytes(n.code))
    loops = {(min(a, b), max(a, b)) for a, b in m.loop_edges}
    for (a, b), count in sorted(_transitions(m).items()):
        attrs = {"transitions": count, "loop_closure": (a, b) in loops}
        pa, pb = m.nodes[a].pose, m.nodes[b].pose
        if pa is not None and pb is not None and len(pa) >= 2 and len(pb) >= 2:
            attrs["distance"] = math.hypot(pb[0] - pa[0], pb[1] - pa[1])
        g.add_edge(a, b, **attrs)
    return g


def to_portable(g):
    """A copy of a :func:`to_networkx` graph with only str / int / float attributes."""
    nx = _nx()
    out = nx.Graph()
    for key, value in g.graph.items():
        out.graph[key] = json.dumps(value, sort_keys=True) if isinstance(value, (dict, list)) else value
    for node, data in g.nodes(data=True):
        attrs = {k: v for k, v in data.items() if v is not None and k not in ("pose", "code")}
        pose = data.get("pose")
        if pose is not None:
            attrs.update(zip(("x", "y", "yaw"), (float(v) for v in pose)))
        code = data.get("code")
        if code is not None:
            from . import _core

            attrs["code_hex"] = bytes(code).hex()
            attrs["bits"] = " ".join(_core.Code.from_bytes(bytes(code)).bits)
        out.add_node(node, **attrs)
    for a, b, data in g.edges(data=True):
        out.add_edge(a, b, **{k: v for k, v in data.items() if v is not None})
    return out


def format_for(path, fmt: str | None = None) -> str:
    """``fmt``, or the format named by the suffix of ``path`` (``.graphml`` or ``.json``)."""
    if fmt is not None:
        if fmt not in FORMATS.values():
            raise ValueError(f"format must be one of {', '.join(FORMATS.values())}, got {fmt!r}")
        return fmt
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in FORMATS:
        raise ValueError(f"{os.fspath(path)}: cannot tell the format from the suffix {suffix!r} "
                         f"(use {' or '.join(FORMATS)}, or give the format)")
    return FORMATS[suffix]


#: Characters XML 1.0 cannot hold, not even as character references.
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def _check_xml_text(g) -> None:
    def check(where: str, attrs: dict) -> None:
        for key, value in attrs.items():
            bad = _NOT_XML.search(value) if isinstance(value, str) else None
            if bad:
                raise ValueError(f"{where}: {key} {value!r} holds {bad.group()!r}, which XML cannot hold; "
                                 "GraphML cannot carry it (export as .json instead)")

    check("the map", g.graph)
    for node, data in g.nodes(data=True):
        check(f"node {node}", data)
    for a, b, data in g.edges(data=True):
        check(f"edge {a}-{b}", data)


def _graphml(g) -> bytes:
    _check_xml_text(g)
    buf = io.BytesIO()
    _nx().write_graphml(g, buf, encoding="utf-8")
    return buf.getvalue()


def _node_link(g) -> bytes:
    nx = _nx()
    try:
        # networkx >= 3.4 names the edge list explicitly (and warns without it).
        doc = nx.node_link_data(g, edges="links")
    except TypeError:
        doc = nx.node_link_data(g)
    try:
        return (strict_dumps(doc, indent=1, ensure_ascii=False) + "\n").encode("utf-8")
    except UnicodeEncodeError:
        # Lone surrogates (the bytes of a non-UTF-8 name): as \udcXX escapes, which
        # json.loads turns back into the same str.
        return (strict_dumps(doc, indent=1) + "\n").encode("ascii")


def export(m, path, *, fmt: str | None = None) -> int:
    """Write map ``m`` as GraphML or node-link JSON to ``path``, atomically; returns the bytes.

    The JSON is ``networkx.node_link_data`` with the edges under ``"links"``, so
    ``networkx.node_link_graph(doc, edges="links")`` reads it back.
    """
    fmt = format_for(path, fmt)
    g = to_portable(to_networkx(m))
    data = _graphml(g) if fmt == "graphml" else _node_link(g)
    return write_atomic(path, data)
