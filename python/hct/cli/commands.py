"""The subcommands of ``hct``: argument definitions and what each one does.

Each ``add_<name>`` registers a subparser; each ``run_<name>`` takes the parsed
arguments and returns an exit status. Library modules are imported inside the
``run_`` functions so that ``hct --help`` stays fast and works even when an optional
part of the library is missing.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from ..limits import MAX_FEATURES
from . import CLIError

EXAMPLE_PREFIX = "example:\n  "


# --------------------------------------------------------------------------- #
# argument types

def _detectors() -> tuple[str, ...]:
    from ..features import DETECTORS

    return DETECTORS


def layers_arg(text: str):
    """``--layers``: a positive integer or ``all``.

    Examples
    --------
    >>> layers_arg("3"), layers_arg("all")
    (3, 'all')
    """
    if text.strip().lower() == "all":
        return "all"
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer or 'all', got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer or 'all', got {text!r}")
    return n


def mask_arg(text: str):
    """``--mask``: ``auto``, ``none`` or ``cx,cy,inner,outer`` (pixels) -> RingMask.

    Examples
    --------
    >>> mask_arg("auto"), mask_arg("none")
    ('auto', None)
    >>> mask_arg("320,240,40,200")
    RingMask(center=(320.0, 240.0), inner=40.0, outer=200.0)
    """
    t = text.strip().lower()
    if t == "auto":
        return "auto"
    if t == "none":
        return None
    parts = [p.strip() for p in text.split(",")]
    try:
        if len(parts) != 4:
            raise ValueError
        cx, cy, inner, outer = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected auto, none or cx,cy,inner,outer (four numbers in pixels), got {text!r}"
        ) from None
    from ..mask import RingMask

    try:
        return RingMask(center=(cx, cy), inner=inner, outer=outer)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return n


def positive_int_upto(limit: int):
    """An argument type: a positive integer of at most ``limit``.

    >>> positive_int_upto(10)("7")
    7
    """

    def parse(text: str) -> int:
        n = positive_int(text)
        if n > limit:
            raise argparse.ArgumentTypeError(f"expected at most {limit}, got {text!r}")
        return n

    return parse


#: ``hct demo --frames``: the renderer allocates per frame; 300 take about a minute.
MAX_DEMO_FRAMES = 100_000


def nonneg_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return n


def size_arg(text: str) -> tuple[int, int]:
    """``--image-size``: ``WxH`` in pixels.

    Examples
    --------
    >>> size_arg("512x384")
    (512, 384)
    """
    from ..limits import MAX_IMAGE_SIDE

    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if not (1 <= w <= MAX_IMAGE_SIDE and 1 <= h <= MAX_IMAGE_SIDE):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WxH with integers in 1..{MAX_IMAGE_SIDE}, e.g. 512x384, got {text!r}"
        ) from None
    return (w, h)


def unit_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not np.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def cells_arg(text: str) -> tuple[int, int]:
    """``--cells``: ``CxR`` cells (sectors x bands, or columns x rows).

    Examples
    --------
    >>> cells_arg("64x6")
    (64, 6)
    """
    try:
        c, r = (int(v) for v in text.lower().split("x"))
        if not (1 <= c <= 1024 and 1 <= r <= 1024):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected CxR with integers in 1..1024, e.g. 64x6, got {text!r}") from None
    return (c, r)


def field_arg(text: str) -> tuple[float, float]:
    """``--field``: ``top,bottom`` fractions of a panorama's height.

    Examples
    --------
    >>> field_arg("0.2,0.9")
    (0.2, 0.9)
    """
    try:
        top, bottom = (float(v) for v in text.split(","))
        if not 0.0 <= top < bottom <= 1.0:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected top,bottom with 0 <= top < bottom <= 1, got {text!r}") from None
    return (top, bottom)


# --------------------------------------------------------------------------- #
# shared option groups

def _code_options(p):
    g = p.add_argument_group("code")
    g.add_argument("--code", choices=("polar", "panorama", "grid", "hull"), default="polar",
                   help="code kind: 'polar' census of a mirror-ring image (default), 'panorama' census of a "
                        "360-degree panorama, 'grid' census for ordinary cameras, 'hull' the paper's hull "
                        "census of keypoints (the feature options below apply to it)")
    g.add_argument("--cells", type=cells_arg, default=None, metavar="CxR",
                   help="census cells: sectors x bands (polar, panorama) or columns x rows (grid); "
                        "default: the kind's (64x4 polar, 32x5 panorama, 24x12 grid)")
    g.add_argument("--field", type=field_arg, default=None, metavar="TOP,BOTTOM",
                   help="panorama: the rows used, as fractions of the height (default 0.2857,1: the top 2/7 dropped)")
    return g


def _settings_kw(args) -> dict:
    """Settings fields from --code, --cells, --field and the feature options."""
    opts = {}
    if args.cells is not None:
        if args.code == "hull":
            raise CLIError("--cells is for the census kinds (polar, panorama, grid), not --code hull")
        a, b = args.cells
        opts.update({"sectors": a, "bands": b} if args.code in ("polar", "panorama") else {"cols": a, "rows": b})
    if args.field is not None:
        if args.code != "panorama":
            raise CLIError("--field is for --code panorama")
        opts["rows"] = args.field
    kw = {"code": args.code, "code_options": opts or None}
    if args.code == "hull":
        kw.update({"detector": _detector(args), "strength": args.strength, "layers": args.layers,
                   "max_features": args.max_features})
    return kw

def _feature_options(p, *, mask_default="none", mask_help_extra=""):
    g = p.add_argument_group("features (hull code) and ring")
    g.add_argument("--detector", choices=_detectors(), default=None, metavar="D",
                   help="keypoint detector: " + ", ".join(_detectors()) +
                        " (default: the library's, sift; surf needs a non-free OpenCV build)")
    g.add_argument("--strength", choices=("response", "norm", "size"), default="response",
                   help="what is compared along a hull: keypoint response (default), descriptor "
                        "norm (the paper's Eq. 3) or keypoint size")
    g.add_argument("--layers", type=layers_arg, default=2, metavar="N|all",
                   help="number of hull layers (default 2)")
    g.add_argument("--max-features", type=positive_int_upto(MAX_FEATURES), default=None, metavar="N",
                   help="keep at most N keypoints per image (detector's own limit)")
    g.add_argument("--mask", type=mask_arg, default=None, metavar="auto|none|cx,cy,rin,rout",
                   help="mirror ring of an omnidirectional camera: 'auto' estimates it from the image(s), or "
                        "give centre and radii in pixels; the polar code needs it (default auto), the hull "
                        f"code keeps keypoints inside it (default {mask_default})" + mask_help_extra)
    return g


def _input_options(p):
    g = p.add_argument_group("input selection")
    g.add_argument("--stride", type=positive_int, default=1, metavar="N", help="use every N-th frame (default 1)")
    g.add_argument("--start", type=int, default=None, metavar="I", help="first frame index (as in slicing)")
    g.add_argument("--stop", type=int, default=None, metavar="I", help="stop before this frame index")
    g.add_argument("--camera", choices=("omni_cam", "std_cam"), default=None,
                   help="camera of a COLD sequence folder (default omni_cam)")
    _bag_options(g)
    return g


def _bag_options(g, *, odometry: bool = True):
    g.add_argument("--topic", default=None, metavar="TOPIC",
                   help="image topic of a ROS bag / MCAP file (default: its only image topic)")
    if odometry:
        g.add_argument("--odom", default=None, metavar="TOPIC",
                       help="odometry topic of a bag (nav_msgs/Odometry or geometry_msgs/PoseStamped): "
                            "poses interpolated at each frame's stamp")


def _open_input(source, args, *, stride: int | None = None):
    from ..io import read_sequence

    kw = {"stride": args.stride if stride is None else stride, "start": args.start, "stop": args.stop}
    if args.camera is not None:
        kw["camera"] = args.camera
    # Only when given: other sources refuse the bag options.
    for opt, name in (("topic", "topic"), ("odom", "odometry")):
        if getattr(args, opt, None) is not None:
            kw[name] = getattr(args, opt)
    return read_sequence(source, **kw)


def _add(sub, name, common, fmt, *, help, description, example):
    return sub.add_parser(
        name, parents=[common], formatter_class=fmt, help=help,
        description=description, epilog=EXAMPLE_PREFIX + example.replace("\n", "\n  "),
    )


def _progress(args) -> bool:
    return not getattr(args, "quiet", False)


def _say(args, text: str) -> None:
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr)


def _source(inputs: list[str]):
    return inputs[0] if len(inputs) == 1 else list(inputs)


def _read_image(path: str) -> np.ndarray:
    import cv2

    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a folder, expected an image file")
    data = np.fromfile(path, dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if img is None:
        raise ValueError(f"{path}: not a readable image")
    return img


def _mask_choice(args):
    """--mask as given, or its default for the code kind: auto for polar, else none."""
    if args.mask is not None or getattr(args, "code", "hull") != "polar":
        return args.mask
    return "auto"


def _resolve_mask(mask, images, what: str):
    """'auto' -> a RingMask estimated from ``images``; anything else unchanged."""
    if not (isinstance(mask, str) and mask == "auto"):
        return mask
    from ..mask import estimate_ring

    try:
        return estimate_ring(images)
    except ValueError as e:
        raise ValueError(f"--mask auto: could not find the mirror ring in {what} ({e}); "
                         "give it as cx,cy,inner,outer or use --mask none") from None


def _detector(args) -> str:
    from ..features import DEFAULT_DETECTOR

    return args.detector or DEFAULT_DETECTOR


def _write_text_output(path: str | None, text: str) -> int:
    from .._atomic import write_atomic

    # File names that are not UTF-8 reach us as surrogate escapes (os.fsdecode);
    # surrogateescape writes their original bytes back, so nothing is lost.
    data = text.encode("utf-8", "surrogateescape")
    if path in (None, "-"):
        out = getattr(sys.stdout, "buffer", None)
        if out is None:  # a text-only stream (tests, IDEs)
            sys.stdout.write(text)
        else:
            sys.stdout.flush()
            out.write(data)
        sys.stdout.flush()
        return len(data)
    return write_atomic(path, data)


def _check_output(path: str) -> str:
    """Refuse a bad output path before minutes of work, not after; returns the file
    it will replace (symlinks followed)."""
    from .._atomic import resolve_target

    return resolve_target(path)


# --------------------------------------------------------------------------- #
# encode

def add_encode(sub, common, fmt):
    p = _add(sub, "encode", common, fmt,
             help="print the code of images",
             description="Print the code of each IMAGE. The census kinds (--code polar, the default, for\n"
                         "mirror-ring images; panorama; grid for ordinary cameras) average the image over\n"
                         "cells and give one bit per pair of neighbouring cells (1 when the first is at\n"
                         "least as bright). --code hull is the paper's Hull Census Transform: keypoints\n"
                         "peeled into convex hull layers, one bit per hull vertex (0 when its strength is\n"
                         "below the previous vertex clockwise, else 1), outermost layer first.\n\n"
                         "Output (stdout): one line per image, 'path<TAB>bits of row/layer 1<SPACE>...';\n"
                         "with --json a list of objects with path, kind, bits, lengths, ranks, n_keypoints\n"
                         "(hull) and hex (the binary form bytes(code)).",
             example="hct encode frame1.png frame2.png --code grid --json\n"
                     "hct encode frame1.png --code hull --detector orb --layers 3")
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files (or ROS bags: every frame)")
    _code_options(p)
    _feature_options(p)
    _bag_options(p.add_argument_group("bags"), odometry=False)
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run_encode)


def _encode_images(args):
    """(name, image) per IMAGE; a bag gives each frame of its topic, named ``bag#index``."""
    from ..io.ros import is_bag

    for path in args.images:
        if os.path.exists(path) and is_bag(path):
            from ..io import read_sequence

            for frame in read_sequence(path, topic=args.topic):
                yield f"{path}#{frame.index}", frame.image
        else:
            yield path, _read_image(path)


def run_encode(args) -> int:
    from ..codes import IMAGE_KINDS, options_of
    from ..codes.hull import encode
    from ..features import extract

    kw = _settings_kw(args)
    records = []
    for path, img in _encode_images(args):
        mask = _resolve_mask(_mask_choice(args), img, path)
        n_kps = None
        if args.code == "hull":
            kps, desc = extract(img, detector=kw["detector"], mask=mask, max_features=args.max_features)
            code = encode(kps, desc, layers=args.layers, strength=args.strength)
            n_kps = len(kps)
        else:
            opts = options_of(args.code, kw["code_options"])
            extra = {"mask": mask} if args.code == "polar" else {}
            code = IMAGE_KINDS[args.code].encode(img, **extra, **opts)
        rec = {
            "path": path,
            "kind": code.kind,
            "bits": list(code.bits),
            "lengths": list(code.lengths),
            "ranks": list(code.ranks),
            "n_keypoints": n_kps,
            "hex": bytes(code).hex(),
        }
        if mask is not None and hasattr(mask, "to_dict"):
            rec["mask"] = mask.to_dict()
        if args.json:
            records.append(rec)
        else:
            # One line per image as soon as it is done: useful on long lists.
            _write_text_output(None, f"{path}\t{' '.join(code.bits)}\n")
    if args.json:
        _write_text_output(None, json.dumps(records, indent=2) + "\n")
    return 0


# --------------------------------------------------------------------------- #
# map

def add_map(sub, common, fmt):
    p = _add(sub, "map", common, fmt,
             help="build a topological map from a sequence",
             description="Encode every frame of INPUT, detect scene changes (by default when the similarity\n"
                         "to the current node drops below --min-similarity; --criterion paper for Eq. 10:\n"
                         "Omega >= eta1 and Phi >= eta2), at least --min-gap frames apart, and save the map:\n"
                         "one node per scene, each mapping frame assigned to a node.\n\n"
                         "INPUT: a video file, a folder of images, a COLD sequence folder or several image\n"
                         "paths. Output: the binary map file MAP (and JSON with --json); a progress bar and\n"
                         "a summary (frames read and skipped, nodes, bytes written, frames/s) on stderr.",
             example="hct map cold/seq1_cloudy1 -o seq1.hctmap --mask auto --stride 2 --json seq1.json")
    p.add_argument("input", nargs="+", metavar="INPUT", help="video, image folder, COLD sequence, ROS bag / MCAP file, or image paths")
    p.add_argument("-o", "--output", required=True, metavar="MAP", help="map file to write")
    _code_options(p)
    _feature_options(p, mask_help_extra="; 'auto' uses a sample of the frames")
    g = p.add_argument_group("scene change detection")
    g.add_argument("--eta1", type=unit_float, default=0.75, help="threshold on Omega (default 0.75)")
    g.add_argument("--eta2", type=unit_float, default=0.25, help="threshold on Phi (default 0.25)")
    g.add_argument("--min-gap", type=nonneg_int, default=None, metavar="N",
                   help="at least N frames between two scene changes (default: the library's)")
    g.add_argument("--criterion", choices=("paper", "distance"), default=None,
                   help="scene change rule: 'distance' (similarity to the current node below "
                        "--min-similarity; the default) or 'paper' (Eq. 10 between consecutive frames, "
                        "which never fired on the measured runs: see docs/results.md)")
    g.add_argument("--min-similarity", type=unit_float, default=None, metavar="S",
                   help="for --criterion distance: start a node when the similarity to the current "
                        "node drops below S (default: the library's)")
    g.add_argument("--image-size", type=size_arg, default=None, metavar="WxH",
                   help="resize every frame to W x H pixels before detection (default: as they come)")
    _input_options(p)
    p.add_argument("--json", metavar="MAP.json", default=None, help="also write the map as JSON")
    p.set_defaults(func=run_map)


def _ring_sample(source, args, n: int = 24):
    """Up to ``n`` frames spread over the selection, for estimating the ring."""
    total = _open_input(source, args).length
    step = max(1, (total or 0) // n) if total else 1
    sample = _open_input(source, args, stride=args.stride * step)
    images = []
    for frame in sample:
        images.append(frame.image)
        if len(images) >= n:
            break
    if not images:
        raise ValueError("--mask auto: the input has no readable frame")
    return images


def run_map(args) -> int:
    from ..topomap import build_map

    if args.json and _check_output(args.json) == _check_output(args.output):
        raise CLIError(f"-o and --json name the same file ({args.output}); give the JSON its own name")
    _check_output(args.output)
    source = _source(args.input)
    mask = _mask_choice(args)
    if isinstance(mask, str):
        mask = _resolve_mask(mask, _ring_sample(source, args), "the input frames")
        _say(args, f"hct map: ring mask centre ({mask.center[0]:.1f}, {mask.center[1]:.1f}), "
                   f"radii {mask.inner:.1f}..{mask.outer:.1f} px")
    seq = _open_input(source, args)
    kw = {
        **_settings_kw(args), "mask": mask, "image_size": args.image_size,
        "criterion": args.criterion, "eta1": args.eta1, "eta2": args.eta2,
        "min_similarity": args.min_similarity, "min_gap": args.min_gap,
    }
    # Options not given keep the library's defaults.
    kw = {k: v for k, v in kw.items() if v is not None}
    t0 = time.perf_counter()
    m = build_map(seq, progress=_progress(args), **kw)
    elapsed = time.perf_counter() - t0
    written = m.save(args.output)
    extra = f" (JSON: {m.save_json(args.json)} bytes to {args.json})" if args.json else ""
    rate = f"{m.frames_read / elapsed:.1f} frames/s" if elapsed > 0 else "instant"
    detail = f" ({written.map} for the nodes)" if written.frames else ""
    _say(args, f"hct map: {m.frames_read} frames read, {m.frames_skipped} skipped, {len(m.nodes)} nodes, "
               f"{written.total} bytes{detail} written to {args.output}{extra}, {rate}")
    return 0


# --------------------------------------------------------------------------- #
# localize

def add_localize(sub, common, fmt):
    p = _add(sub, "localize", common, fmt,
             help="recognise the map node of every frame of a sequence",
             description="Encode every frame of INPUT with the map's settings and give it the most\n"
                         "similar node of MAP (rotation-minimised Hamming similarity, or the paper's Psi\n"
                         "rule), optionally smoothed along the sequence by an HMM filter.\n\n"
                         "Output: one row per frame (frame, node, score, label of the node, true label\n"
                         "when the input has labels, timestamp, pose, top-k nodes) as CSV or JSON to\n"
                         "FILE or stdout; a progress bar and a summary line (frames, rate of correct\n"
                         "labels when true labels are known) on stderr.",
             example="hct localize seq1.hctmap cold/seq2_cloudy1 --filter hmm -o seq2.csv")
    p.add_argument("map", metavar="MAP", help="map file written by 'hct map'")
    p.add_argument("input", nargs="+", metavar="INPUT", help="video, image folder, COLD sequence, ROS bag / MCAP file, or image paths")
    p.add_argument("--rule", choices=("hamming", "paper"), default="hamming",
                   help="node choice: best Hamming similarity (default) or the paper's Eq. 11")
    p.add_argument("--filter", choices=("none", "hmm"), default="none",
                   help="temporal filter over the sequence (default none)")
    p.add_argument("--k", type=positive_int, default=3, help="number of best nodes listed per frame (default 3)")
    p.add_argument("--format", choices=("csv", "json"), default=None,
                   help="output format (default: from the -o suffix, else csv)")
    p.add_argument("-o", "--output", default=None, metavar="FILE", help="output file (default stdout)")
    _input_options(p)
    p.set_defaults(func=run_localize)


def run_localize(args) -> int:
    from ..localize import Localizer
    from ..topomap import Map
    from .results import format_records, to_record

    fmt = args.format or ("json" if (args.output or "").lower().endswith(".json") else "csv")
    if args.output not in (None, "-"):
        _check_output(args.output)
    if not os.path.exists(args.map):
        raise FileNotFoundError(f"{args.map}: no such map file")
    m = Map.load(args.map)
    seq = _open_input(_source(args.input), args)
    loc = Localizer(m, rule=args.rule, filter=None if args.filter == "none" else args.filter, k=args.k)
    t0 = time.perf_counter()
    results = loc.localize(seq, progress=_progress(args))
    elapsed = time.perf_counter() - t0
    records = [to_record(r) for r in results]
    _write_text_output(args.output, format_records(records, fmt))
    n = len(records)
    judged = [r["correct"] for r in records if r["correct"] is not None]
    parts = [f"hct localize: {n} frames", f"{results.frames_skipped} skipped",
             f"{n / elapsed:.1f} frames/s" if elapsed > 0 else "instant"]
    if judged:
        good = sum(judged)
        parts.append(f"correct labels {good}/{len(judged)} ({100.0 * good / len(judged):.1f}%)")
    else:
        parts.append("no true labels")
    if args.output not in (None, "-"):
        parts.append(f"written to {args.output}")
    _say(args, ", ".join(parts))
    return 0


# --------------------------------------------------------------------------- #
# show

def add_show(sub, common, fmt):
    p = _add(sub, "show", common, fmt,
             help="draw an image's code: census cells and bits, or hull layers (paper Fig. 1)",
             description="Draw IMAGE with its code. The census kinds (--code polar, the default; panorama;\n"
                         "grid) draw the cells over the image: polar the band circles and sector rays of\n"
                         "the mirror ring (--mask, default auto), panorama and grid the cell rectangles of\n"
                         "the field (--field for panorama); sector / column 0 is orange. A legend band\n"
                         "below gives the kind, cells and bit count, and the bits as a black (0) / white\n"
                         "(1) raster, one row per bit row (the grid kind's single row wrapped at the\n"
                         "columns). --code hull draws the keypoints (small dark circles), each hull layer\n"
                         "as a closed polyline in its own colour, each hull vertex with its census bit\n"
                         "(filled dot = 1, ring = 0, and the digit), the ring mask as yellow circles and a\n"
                         "legend band with the bits of every layer. Output: the PNG file given with -o.",
             example="hct show omni.jpg -o cells.png --mask auto --cells 32x4\n"
                     "hct show pano.png -o pano.png --code panorama --field 0.2,0.9\n"
                     "hct show omni.jpg -o hull.png --code hull --mask auto --layers 3")
    p.add_argument("image", metavar="IMAGE", help="image file")
    p.add_argument("-o", "--output", required=True, metavar="PNG", help="PNG file to write")
    _code_options(p)
    _feature_options(p, mask_help_extra="; panorama and grid take no mask")
    g = p.add_argument_group("drawing")
    g.add_argument("--scale", default="auto", metavar="N|auto",
                   help="integer upscaling; auto makes the short side at least 480 px (default)")
    g.add_argument("--no-legend", action="store_true", help="no legend band under the image")
    g.add_argument("--no-keypoints", action="store_true", help="hull: do not mark every keypoint")
    p.set_defaults(func=run_show)


def run_show(args) -> int:
    from ..draw import draw_cells, draw_hull, save_png

    scale = args.scale
    if scale != "auto":
        try:
            scale = positive_int(scale)
        except argparse.ArgumentTypeError as e:
            raise CLIError(f"argument --scale: {e}") from None
    kw = _settings_kw(args)
    mask = _mask_choice(args)
    if args.code in ("panorama", "grid") and mask is not None:
        raise CLIError(f"--mask is for --code polar and hull; --code {args.code} takes --field / the whole image")
    if args.code != "hull" and args.no_keypoints:
        raise CLIError("--no-keypoints is for --code hull")
    _check_output(args.output)
    img = _read_image(args.image)
    mask = _resolve_mask(mask, img, args.image)
    if args.code == "hull":
        out = draw_hull(img, detector=kw["detector"], strength=args.strength, layers=args.layers,
                        max_features=args.max_features, mask=mask, legend=not args.no_legend,
                        show_keypoints=not args.no_keypoints, scale=scale)
    else:
        from ..codes import IMAGE_KINDS, options_of
        from ..codes.panorama import field_rows

        opts = options_of(args.code, kw["code_options"])
        if args.code == "polar":
            code = IMAGE_KINDS["polar"].encode(img, mask=mask, **opts)
            out = draw_cells(img, code, ring=mask, legend=not args.no_legend, scale=scale)
        else:
            code = IMAGE_KINDS[args.code].encode(img, **opts)
            h, w = img.shape[:2]
            if args.code == "panorama":
                y0, y1 = field_rows(opts["rows"], h)
                field = (0, y0, w, y1)
            else:
                field = (0, 0, w, h)
            out = draw_cells(img, code, field=field, legend=not args.no_legend, scale=scale)
    n = save_png(out, args.output)
    _say(args, f"hct show: {args.code}, {out.shape[1]}x{out.shape[0]} PNG, {n} bytes written to {args.output}")
    return 0


# --------------------------------------------------------------------------- #
# plot

def add_plot(sub, common, fmt):
    p = _add(sub, "plot", common, fmt,
             help="plot a map (and localisation results) (paper Fig. 3/5)",
             description="Plot MAP: with odometry poses, the mapping path coloured by assigned node with\n"
                         "the nodes as big dots (paper Fig. 3a/5), and, given RESULTS (the CSV/JSON of\n"
                         "'hct localize'), a second panel with the test path coloured by recognised node,\n"
                         "wrong labels crossed out. Without poses, a timeline of node assignments per\n"
                         "frame, with the true labels as a band when known. Output: the PNG given with -o.",
             example="hct plot seq1.hctmap seq2.csv -o map.png")
    p.add_argument("map", metavar="MAP", help="map file written by 'hct map'")
    p.add_argument("results", nargs="?", default=None, metavar="RESULTS",
                   help="results of 'hct localize' (CSV or JSON)")
    p.add_argument("-o", "--output", required=True, metavar="PNG", help="PNG file to write")
    p.add_argument("--title", default=None, help="figure title")
    p.set_defaults(func=run_plot)


def run_plot(args) -> int:
    from ..plot import plot_map
    from ..topomap import Map
    from .results import read_results

    _check_output(args.output)
    if not os.path.exists(args.map):
        raise FileNotFoundError(f"{args.map}: no such map file")
    m = Map.load(args.map)
    results = read_results(args.results) if args.results else None
    plot_map(m, results, args.output, title=args.title)
    _say(args, f"hct plot: {os.path.getsize(args.output)} bytes written to {args.output}")
    return 0


# --------------------------------------------------------------------------- #
# demo and eval: thin wiring to modules written elsewhere

def _optional_module(name: str):
    import importlib

    try:
        mod = importlib.import_module(name)
    except ModuleNotFoundError as e:
        # Only the module itself missing is "not available"; a missing dependency
        # inside it is a real error and must not be hidden.
        if e.name == name:
            raise CLIError(f"{name} is not available in this installation") from None
        raise
    if not callable(getattr(mod, "run", None)):
        raise CLIError(f"{name} has no run() in this installation")
    return mod


def add_demo(sub, common, fmt):
    p = _add(sub, "demo", common, fmt,
             help="run the whole pipeline on a synthetic omnidirectional tour",
             description="Render a synthetic indoor tour seen by an omnidirectional camera (nothing is\n"
                         "downloaded), build a map from a day run, localise a second run at night and write\n"
                         "pictures and results to OUTDIR; prints a summary (hct.demo.run).",
             example="hct demo -o demo/ --frames 300 --seed 1")
    p.add_argument("-o", "--out-dir", default="hct-demo", metavar="OUTDIR", help="output folder (default hct-demo)")
    p.add_argument("--frames", type=positive_int_upto(MAX_DEMO_FRAMES), default=None, metavar="N",
                   help="frames per run")
    p.add_argument("--seed", type=int, default=None, metavar="S", help="random seed of the floor plan")
    p.set_defaults(func=run_demo)


def run_demo(args) -> int:
    mod = _optional_module("hct.demo")
    kw = {"out_dir": args.out_dir, "progress": _progress(args)}
    kw.update({k: v for k, v in (("frames", args.frames), ("seed", args.seed)) if v is not None})
    summary = mod.run(**kw)
    if summary:
        print(summary)
    return 0


def add_eval(sub, common, fmt):
    p = _add(sub, "eval", common, fmt,
             help="run the paper's experiments on the real data",
             description="Run the evaluation experiments on real data (hct.eval.run) and write tables and\n"
                         "figures to OUTDIR (results.md and img/*.png). The real data is looked for in\n"
                         "--data-dir, $HCT_DATA_DIR, or ../shared/data beside the checkout; sections\n"
                         "whose data is missing are reported as skipped. The full run takes about 5\n"
                         "minutes on 2 cores, --quick well under one.",
             example="hct eval -o eval/ --data-dir ../shared/data --quick")
    p.add_argument("-o", "--out-dir", default=None, metavar="OUTDIR",
                   help="output folder (default: docs/ of the source checkout when run from one, else ./hct-eval)")
    p.add_argument("--data-dir", default=None, metavar="DIR", help="folder with the real data sets")
    p.add_argument("--quick", action="store_true", help="a fast subset")
    p.set_defaults(func=run_eval)


def run_eval(args) -> int:
    mod = _optional_module("hct.eval")
    summary = mod.run(out_dir=args.out_dir, data_dir=args.data_dir, quick=args.quick)
    if isinstance(summary, str) and summary:
        print(summary)
    return 0


from .archive import add_archive, add_search  # noqa: E402  (new verbs live in their own modules)
from .export import add_export  # noqa: E402
from .info import add_info  # noqa: E402

COMMANDS = (
    ("encode", add_encode),
    ("map", add_map),
    ("localize", add_localize),
    ("show", add_show),
    ("plot", add_plot),
    ("info", add_info),
    ("export", add_export),
    ("archive", add_archive),
    ("search", add_search),
    ("demo", add_demo),
    ("eval", add_eval),
)
