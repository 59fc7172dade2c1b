"""``hct info INPUT``: what an input or a map holds, before building anything from it.

For a map file (binary or JSON, told by its first bytes): code kind and parameters,
size, scene-change rule, ring or field, time span and poses (hct.mapinfo). For a bag
or MCAP file: its kind, topics with types and message counts, and time span (from the
index, nothing is decoded). For a folder, COLD sequence or video: frame count, image
size and time span.
"""

from __future__ import annotations

import os
import re
import sys

from .._json import dumps as strict_dumps
from .common import CLIError, verb_parser

__all__ = ["add_info", "run_info"]


def add_info(sub, common, fmt):
    p = verb_parser(sub, "info", common, fmt,
                    help="describe a map, or list a bag's topics, or a sequence's frames, size and time span",
                    description="Describe INPUT without building anything. A map file (binary .hctmap or its\n"
                                "JSON): the code kind and its parameters, nodes, edges, frames and sessions,\n"
                                "bytes per node, the scene-change criterion and threshold, the ring (polar,\n"
                                "hull) or field (panorama), the time span and how many frames have poses.\n"
                                "A ROS 1 bag, ROS 2 bag folder or MCAP file: its topics with message types and\n"
                                "counts, which are image and odometry topics (for --topic and --odom), and the\n"
                                "recording's time span\n"
                                "(receive times, from the index). A folder, COLD sequence or video: the number\n"
                                "of frames, the image size and the time span when the frames have timestamps.\n"
                                "Output: text, or JSON with --json.",
                    example="hct info run1.hctmap\nhct info run.bag\nhct info cold/seq1_cloudy1 --json")
    p.add_argument("input", metavar="INPUT", help="map file, bag, MCAP file, video, image folder or COLD sequence")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run_info)


def _span(start, end) -> str:
    if start is None:
        return "no timestamps"
    return f"{start:.3f} .. {end:.3f} s ({end - start:.3f} s)"


def _bag(path: str) -> tuple[dict, list[str]]:
    from ..io.ros import IMAGE_TYPES, ODOMETRY_TYPES, bag_info

    info = bag_info(path)
    doc = info.to_dict()
    lines = [f"{path}: {info.kind}, {info.messages} messages, {len(info.topics)} topics, "
             f"{_span(info.start, info.end)}"]
    width = max((len(t.name) for t in info.topics), default=0)
    for t in info.topics:
        role = " [image]" if t.msgtype in IMAGE_TYPES else " [odometry]" if t.msgtype in ODOMETRY_TYPES else ""
        lines.append(f"  {t.name:<{width}}  {t.msgtype or 'mixed types'}  {t.count}{role}")
    return doc, lines


def _frames(path: str) -> tuple[dict, list[str]]:
    from ..io import read_sequence

    seq = read_sequence(path)
    doc = {"path": path, "kind": seq.kind, "frames": seq.length, "width": None, "height": None,
           "start": None, "end": None, "duration": None}
    if seq.kind == "video":
        import cv2

        cap = cv2.VideoCapture(path)
        try:
            fps = cap.get(cv2.CAP_PROP_FPS)
            doc["width"] = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) or None
            doc["height"] = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) or None
        finally:
            cap.release()
        if seq.length and fps and fps > 0:
            # the first to the last frame's time, as for folders and maps (frame i at i / fps)
            end = (seq.length - 1) / fps
            doc.update(start=0.0, end=end, duration=end)
    else:
        # First and last frame only: their names carry the time span (COLD), and the
        # first gives the size.
        first = next(iter(read_sequence(path, stop=1)), None)
        last = next(iter(read_sequence(path, start=-1)), None) if seq.length else None
        if first is not None:
            doc["height"], doc["width"] = first.image.shape[:2]
        if first is not None and last is not None and first.timestamp is not None and last.timestamp is not None:
            doc.update(start=first.timestamp, end=last.timestamp, duration=last.timestamp - first.timestamp)
    size = f"{doc['width']}x{doc['height']}" if doc["width"] else "size unknown"
    count = "unknown number of" if doc["frames"] is None else str(doc["frames"])
    lines = [f"{path}: {seq.kind}, {count} frames, {size}, {_span(doc['start'], doc['end'])}"]
    return doc, lines


def _map_format(path: str) -> str | None:
    """'binary' or 'json' when ``path`` is a map file, by its first bytes; else None.
    Checked before any video probe, which would make FFmpeg print about a map."""
    if not os.path.isfile(path):  # folders, FIFOs: never opened here
        return None
    from ..mapfile import MAGIC

    with open(path, "rb") as fh:
        head = fh.read(4096)
    if head.startswith(MAGIC):
        return "binary"
    if head.lstrip()[:1] == b"{" and re.search(rb'"format"\s*:\s*"hct-map"', head):
        return "json"
    if path.lower().endswith(".hctmap"):
        return "binary"  # named as a map: the map reader says what is wrong with it
    return None


def _map(path: str, fmt: str) -> tuple[dict, list[str]]:
    from ..mapinfo import describe, format_text
    from .common import load_map

    m = load_map(path)
    doc = {"path": path, "format": fmt, "file_bytes": os.path.getsize(path), **describe(m)}
    return doc, format_text(doc, name=path).splitlines()


def run_info(args) -> int:
    from ..io.ros import is_bag

    path = args.input
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file or folder")
    fmt = _map_format(path)
    if fmt is not None:
        doc, lines = _map(path, fmt)
    elif is_bag(path):
        doc, lines = _bag(path)
    else:
        try:
            doc, lines = _frames(path)
        except TypeError as exc:  # pragma: no cover - read_sequence takes any path
            raise CLIError(str(exc)) from None
    if args.json:
        sys.stdout.write(strict_dumps(doc, indent=1) + "\n")
    else:
        sys.stdout.write("\n".join(lines) + "\n")
    return 0
