"""What a map holds, as a plain dict (``hct info MAP``): code kind and parameters,
size, scene-change rule, ring or field, time span and poses.

Examples
--------
>>> import hct
>>> from hct.pipeline import Settings
>>> m = hct.build_map([hct.Code.from_bits(["0101"])] * 3, settings=Settings(code="hull"))
>>> d = describe(m)
>>> d["kind"], d["nodes"], d["frames"], d["scene_change"]["criterion"]
('hull', 1, 3, 'distance')
>>> print(format_text(d, name="m.hctmap").splitlines()[0])
m.hctmap: hct map, hull code, 1 node, 0 edges, 3 frames, 1 session
"""

from __future__ import annotations

from typing import Any

__all__ = ["describe", "format_text"]


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _jsonable(v):
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (tuple, list)):
        return [_jsonable(x) for x in v]
    return v


def _sessions(m) -> int:
    # Frames carry their session (maps that grew); a map without frames is one run.
    return len({f.session for f in m.frames}) if m.frames else 1


def _span(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    return {"start": min(values), "end": max(values), "duration": max(values) - min(values)}


def describe(m) -> dict[str, Any]:
    """Everything ``hct info`` reports about map ``m``, JSON-ready.

    Frame statistics come from the per-frame section; a map saved without it
    (``Map.without_frames``) reports its nodes' timestamps and poses instead.
    """
    s = m.settings
    kind = s.code
    if kind == "hull":
        params = {"detector": s.detector, "strength": s.strength, "layers": s.layers,
                  "max_features": s.max_features}
    else:
        params = dict(s.options)
    det = dict(m.detection)
    criterion = det.get("criterion")
    if criterion == "paper":
        threshold = {"eta1": det.get("eta1"), "eta2": det.get("eta2")}
    else:
        threshold = {"min_similarity": det.get("min_similarity")}
    # Frames if the map has them, else its nodes (each a frame of the run).
    items = m.frames if m.frames else m.nodes
    stamps = [x.timestamp for x in items if x.timestamp is not None]
    with_pose = sum(x.pose is not None for x in items)
    code_bytes = [len(bytes(n.code)) for n in m.nodes]
    doc = {
        "kind": kind,
        # Why code="auto" picked this kind, when it did.
        "chosen": s.chosen,
        "parameters": params,
        "nodes": len(m.nodes),
        "edges": len(m.edges),
        "frames": len(m.frames),
        "frames_read": m.frames_read,
        "frames_skipped": m.frames_skipped,
        "sessions": _sessions(m),
        "bytes_per_node": sum(code_bytes) / len(code_bytes) if code_bytes else 0.0,
        "bits_per_node": m.nodes[0].code.total_bits if m.nodes else 0,
        "scene_change": {"criterion": criterion, "threshold": threshold, "min_gap": det.get("min_gap")},
        "ring": s.mask.to_dict() if s.mask is not None and hasattr(s.mask, "to_dict") else None,
        "field": params.get("rows") if kind == "panorama" else None,
        "image_size": s.image_size,
        "time_span": _span(stamps),
        "poses": {"with_pose": with_pose, "of": len(items), "counted_over": "frames" if m.frames else "nodes"},
        "labels": sorted({n.label for n in m.nodes if n.label is not None}),
        "version": s.version,
    }
    return _jsonable(doc)


def format_text(doc: dict[str, Any], *, name: str = "map") -> str:
    """The text form of :func:`describe`'s dict, a few lines."""
    p = doc["parameters"]
    params = ", ".join(f"{k} {_value(v)}" for k, v in p.items())
    sc = doc["scene_change"]
    thr = ", ".join(f"{k} {v}" for k, v in sc["threshold"].items())
    lines = [
        f"{name}: hct map, {doc['kind']} code, {_plural(doc['nodes'], 'node')}, {_plural(doc['edges'], 'edge')}, "
        f"{_plural(doc['frames'], 'frame')}, {_plural(doc['sessions'], 'session')}",
        f"  code: {doc['kind']} ({params}); {doc['bits_per_node']} bits, {doc['bytes_per_node']:.1f} bytes per node",
        *([f"  kind chosen by code=auto: {doc['chosen']}"] if doc.get("chosen") else []),
        f"  scene change: criterion {sc['criterion']}, {thr}, min gap {sc['min_gap']} frames",
    ]
    if doc["kind"] in ("polar", "hull"):
        r = doc["ring"]
        lines.append("  ring: none (whole image)" if r is None else
                     f"  ring: centre ({r['center'][0]:.1f}, {r['center'][1]:.1f}), radii "
                     f"{r['inner']:.1f}..{r['outer']:.1f} px")
    if doc["field"] is not None:
        lines.append(f"  field: rows {doc['field'][0]:.4g}..{doc['field'][1]:.4g} of the panorama's height")
    size = doc["image_size"]
    lines.append(f"  images: {'as they came' if size is None else f'{size[0]}x{size[1]} (frames of another size are resized to it)'}")
    span = doc["time_span"]
    lines.append("  time span: no timestamps" if span is None else
                 f"  time span: {span['start']:.3f} .. {span['end']:.3f} s ({span['duration']:.3f} s)")
    ps = doc["poses"]
    lines.append(f"  poses: {ps['with_pose']} of {ps['of']} {ps['counted_over']}")
    lines.append(f"  frames read {doc['frames_read']}, skipped {doc['frames_skipped']}; "
                 f"labels: {', '.join(doc['labels']) or 'none'}; made by hct {doc['version']}")
    return "\n".join(lines)


def _value(v) -> str:
    if isinstance(v, list) and v and all(isinstance(x, list) for x in v):
        return " ".join("(" + ",".join(str(y) for y in x) + ")" for x in v)
    if isinstance(v, list):
        return ",".join(f"{x:.4g}" if isinstance(x, float) else str(x) for x in v)
    return str(v)
