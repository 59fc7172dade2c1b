"""What the verbs of ``hct`` share: argument types, option groups and helpers.

This module imports no verb (each verb module imports it), so the CLI package has
no import circle. Library modules are imported inside the functions so that
``hct --help`` stays fast and works when an optional part is missing.
"""

from __future__ import annotations

import argparse
import os
import sys
from contextlib import contextmanager

import numpy as np

from ..limits import MAX_FEATURES


class CLIError(Exception):
    """A usage or input problem found by the command line itself (exit status 2)."""


EXAMPLE_PREFIX = "example:\n  "


# --------------------------------------------------------------------------- #
# argument types

def detectors() -> tuple[str, ...]:
    from ..features import DETECTORS

    return DETECTORS


def default_detector() -> str:
    from ..features import DEFAULT_DETECTOR

    return DEFAULT_DETECTOR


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

    ``auto`` and ``none`` stay words, resolved per code kind by :func:`resolve_mask`
    (not given at all is ``None``: the kind's default, see :func:`mask_choice`).

    Examples
    --------
    >>> mask_arg("auto"), mask_arg("none")
    ('auto', 'none')
    >>> mask_arg("320,240,40,200")
    RingMask(center=(320.0, 240.0), inner=40.0, outer=200.0)
    """
    t = text.strip().lower()
    if t == "auto":
        return "auto"
    if t == "none":
        return "none"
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

def code_options(p):
    g = p.add_argument_group("code")
    g.add_argument("--code", choices=("auto", "polar", "panorama", "grid", "hull"), default="auto",
                   help="code kind: 'auto' (default) picks it from the first frames (polar when they show a "
                        "mirror ring, panorama when they are a 360-degree panorama, else grid) and says which; "
                        "'polar' census of a mirror-ring image, 'panorama' census of a 360-degree panorama, "
                        "'grid' census for ordinary cameras, 'hull' the paper's hull census of keypoints (the "
                        "feature options below apply to it)")
    g.add_argument("--cells", type=cells_arg, default=None, metavar="CxR",
                   help="census cells: sectors x bands (polar, panorama) or columns x rows (grid); "
                        "default: the kind's (64x4 polar, 32x8 panorama, 24x12 grid; the grid's two-scale "
                        "default needs even columns and rows, at least 4x4)")
    g.add_argument("--field", type=field_arg, default=None, metavar="TOP,BOTTOM",
                   help="panorama: the rows used, as fractions of the height (default 0.15,0.85: the top and "
                        "bottom 15 %% dropped)")
    g.add_argument("--reduce", type=scale_arg, default=None, metavar="auto|1|2|4|8|16",
                   help="grid: area-average each frame by this factor before the cells are taken (the "
                        "code option scale); 'auto' "
                        "(default) the largest that keeps every cell at least 8 px wide and tall "
                        "(640x480 -> 320x240, 1920x1080 -> 240x135); 1: full resolution, as before this option")
    return g


def scale_arg(text: str):
    """``--reduce``: ``auto`` or a reduction factor (the grid option ``scale``).

    Examples
    --------
    >>> scale_arg("auto"), scale_arg("4")
    ('auto', 4)
    """
    from ..codes.grid import check_scale

    try:
        return check_scale(int(text) if text.isdigit() else text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def settings_kw(args) -> dict:
    """Settings fields from --code, --cells, --field and the feature options (each kind's
    encoder says which of them it takes)."""
    from ..codes import encoder_class

    enc = encoder_class(args.code)
    opts = {}
    if args.cells is not None:
        if enc.CELLS is None:
            raise CLIError(f"--cells is for the census kinds (polar, panorama, grid), not --code {args.code}")
        opts.update(zip(enc.CELLS, args.cells))
    if args.field is not None:
        if enc.FIELD is None:
            raise CLIError("--field is for --code panorama")
        opts[enc.FIELD] = args.field
    if getattr(args, "reduce", None) is not None:
        if "scale" not in enc.DEFAULTS:
            raise CLIError("--reduce is for --code grid")
        opts["scale"] = args.reduce
    kw = {"code": args.code, "code_options": opts or None}
    if enc.FEATURES:
        kw.update({"detector": detector_of(args), "strength": args.strength, "layers": args.layers,
                   "max_features": args.max_features})
    return kw


def feature_options(p, *, mask_default="none", mask_help_extra=""):
    g = p.add_argument_group("features (hull code) and ring")
    g.add_argument("--detector", choices=detectors(), default=None, metavar="D",
                   help="keypoint detector: " + ", ".join(detectors()) +
                        f" (default {default_detector()}; surf needs a non-free OpenCV build)")
    g.add_argument("--strength", choices=("response", "norm", "size"), default="response",
                   help="what is compared along a hull: keypoint response (default), descriptor "
                        "norm (the paper's Eq. 3) or keypoint size")
    g.add_argument("--layers", type=layers_arg, default=2, metavar="N|all",
                   help="number of hull layers (default 2)")
    g.add_argument("--max-features", type=positive_int_upto(MAX_FEATURES), default=None, metavar="N",
                   help="keep at most N keypoints per image (default: no cap, for ORB its own 1000)")
    g.add_argument("--mask", type=mask_arg, default=None, metavar="auto|none|cx,cy,rin,rout",
                   help="mirror ring of an omnidirectional camera: 'auto' estimates it from the image(s), "
                        "'none' is no mask, or give centre and radii in pixels; the polar code samples the "
                        "ring (default auto; with 'none' the disc inscribed in the image), the hull code "
                        f"keeps keypoints inside it (default {mask_default}); panorama and grid take no "
                        "mask. A camera without a mirror: --code grid" + mask_help_extra)
    return g


def input_options(p):
    g = p.add_argument_group("input selection")
    g.add_argument("--stride", type=positive_int, default=1, metavar="N", help="use every N-th frame (default 1)")
    g.add_argument("--start", type=int, default=None, metavar="I", help="first frame index, as in slicing (default: the first frame)")
    g.add_argument("--stop", type=int, default=None, metavar="I", help="stop before this frame index (default: read to the end)")
    g.add_argument("--camera", choices=("omni_cam", "std_cam"), default=None,
                   help="camera of a COLD sequence folder (default omni_cam)")
    bag_options(g)
    return g


def bag_options(g, *, odometry: bool = True):
    g.add_argument("--topic", default=None, metavar="TOPIC",
                   help="image topic of a ROS bag / MCAP file (default: its only image topic)")
    if odometry:
        g.add_argument("--odom", default=None, metavar="TOPIC",
                       help="odometry topic of a bag (nav_msgs/Odometry or geometry_msgs/PoseStamped): "
                            "poses interpolated at each frame's stamp (default: no poses)")


def open_input(source, args, *, stride: int | None = None):
    """The frames of ``source`` (a path, or the INPUT list: several inputs are read in
    order as one run, see :mod:`hct.cli.inputs`) with the selection options."""
    from ..io import read_sequence
    from .inputs import one_run

    kw = {"stride": args.stride if stride is None else stride}
    if args.camera is not None:
        kw["camera"] = args.camera
    # Only when given: other sources refuse the bag options.
    for opt, name in (("topic", "topic"), ("odom", "odometry")):
        if getattr(args, opt, None) is not None:
            kw[name] = getattr(args, opt)
    if not isinstance(source, list):
        return read_sequence(source, start=args.start, stop=args.stop, **kw)
    return one_run(source, lambda s: read_sequence(s, start=args.start, stop=args.stop, **kw),
                   start=args.start, stop=args.stop)


def verb_parser(sub, name, common, fmt, *, help, description, example):
    return sub.add_parser(
        name, parents=[common], formatter_class=fmt, help=help,
        description=description, epilog=EXAMPLE_PREFIX + example.replace("\n", "\n  "),
    )


def plural(n: int, word: str) -> str:
    """``1 node``, ``2 nodes``.

    >>> plural(1, "node"), plural(3, "node")
    ('1 node', '3 nodes')
    """
    return f"{n} {word}{'' if n == 1 else 's'}"


def show_progress(args) -> bool:
    return not getattr(args, "quiet", False)


def say(args, text: str) -> None:
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr)


def source_of(inputs: list[str]):
    """One INPUT as its path; several as the list (read in order as one run)."""
    return inputs[0] if len(inputs) == 1 else list(inputs)


def read_image(path: str) -> np.ndarray:
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a folder, expected an image file")
    from ..io.sources import check_input, decode_bytes

    check_input(path)  # a FIFO would block the read
    with open(path, "rb") as fh:
        data = fh.read()
    # The pixel limit from the header, libjpeg's stderr lines silenced.
    img, reason = decode_bytes(data, False) if data else (None, "empty file")
    if img is None:
        raise ValueError(f"{path}: not a readable image ({reason})")
    return img


def first_frames(source, args) -> list:
    """The frames ``code="auto"`` judges: the first ones of the selection, resized to
    --image-size, exactly those the library's pipeline would judge."""
    from ..codes.choose import FRAMES

    size = getattr(args, "image_size", None)
    images = []
    for frame in open_input(source, args):
        img = frame.image
        if size is not None and (img.shape[1], img.shape[0]) != tuple(size):
            import cv2

            img = cv2.resize(img, tuple(size), interpolation=cv2.INTER_AREA)
        images.append(img)
        if len(images) >= FRAMES:
            break
    if not images:
        raise ValueError("--code auto: the input has no readable frame to choose the code kind from")
    return images


def choose_code(args, images, verb: str | None):
    """``--code auto``: set ``args.code`` to the kind :func:`hct.codes.choose_kind` picks
    from ``images``, say it on stderr (unless ``verb`` is None), and return the
    :class:`hct.codes.Choice` (None when a kind was given)."""
    if args.code != "auto":
        return None
    from ..codes import choose_kind

    given = getattr(args, "mask", None)
    choice = choose_kind(images, mask=given if hasattr(given, "to_dict") else None)
    args.code = choice.kind
    if verb is not None:
        say(args, f"hct {verb}: code {choice}")
    return choice


def mask_choice(args):
    """--mask as given ('auto', 'none' or a RingMask), or the kind's default: auto for
    polar, none for the others."""
    if args.mask is not None:
        return args.mask
    return "auto" if getattr(args, "code", "hull") == "polar" else "none"


def whole_image_ring(shape) -> "RingMask":
    """The polar code without a mirror mask: the disc inscribed in the image.

    >>> whole_image_ring((240, 320))
    RingMask(center=(160.0, 120.0), inner=0.0, outer=120.0)
    """
    from ..mask import RingMask

    h, w = shape[:2]
    return RingMask(center=(w / 2.0, h / 2.0), inner=0.0, outer=min(w, h) / 2.0)


def resolve_mask(mask, images, what: str, *, kind: str):
    """The mask to encode with: 'auto' -> a RingMask estimated from ``images``;
    'none' -> no mask (None), except for the polar code, which samples a ring: the
    disc inscribed in the image; a RingMask unchanged. ``images``: an image, a list
    of them, or a function giving either, called only when needed (reading frames
    takes time)."""
    if not isinstance(mask, str) or (mask == "none" and kind != "polar"):
        return None if isinstance(mask, str) else mask
    if callable(images):
        images = images()
    if mask == "none":
        first = images[0] if isinstance(images, list) else images
        return whole_image_ring(first.shape)
    from ..mask import estimate_ring

    try:
        return estimate_ring(images)
    except ValueError as e:
        raise ValueError(f"--mask auto: could not find the mirror ring in {what} ({e}); for a camera "
                         "without a mirror use --code grid (or --mask none); else give the ring as "
                         "--mask cx,cy,inner,outer") from None


def detector_of(args) -> str:
    return args.detector or default_detector()


def write_text_output(path: str | None, text: str) -> int:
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


def check_output(path: str) -> str:
    """Refuse a bad output path before minutes of work, not after; returns the file
    it will replace (symlinks followed)."""
    from .._atomic import resolve_target

    return resolve_target(path)


def check_new_output(path: str, *, force: bool) -> str:
    """:func:`check_output`, and refuse to replace an existing file unless ``force``."""
    target = check_output(path)
    if not force and os.path.lexists(path):
        raise CLIError(f"{path}: exists; give --force to replace it, or another name with -o")
    return target


def default_output(first_input: str, suffix: str) -> str:
    """``<input name><suffix>`` in the working folder: a folder's name, a file's name
    without its extension.

    >>> default_output("runs/Edge_01/", ".hctmap"), default_output("a/run.bag", ".hctmap")
    ('Edge_01.hctmap', 'run.hctmap')
    """
    path = os.path.abspath(first_input)
    name = os.path.basename(path)
    stem = name if os.path.isdir(path) or not os.path.splitext(name)[1] else os.path.splitext(name)[0]
    return (stem or "map") + suffix


def force_option(p):
    p.add_argument("--force", action="store_true", help="replace output files that exist (default: refuse)")


def ring_sample(source, args, n: int = 24):
    """Up to ``n`` frames spread over the selection, for estimating the ring; resized to
    --image-size when given, since the ring is in the coordinates of the encoded images."""
    total = open_input(source, args).length
    step = max(1, (total or 0) // n) if total else 1
    sample = open_input(source, args, stride=args.stride * step)
    images = []
    for frame in sample:
        images.append(frame.image)
        if len(images) >= n:
            break
    if not images:
        raise ValueError("--mask auto: the input has no readable frame")
    size = getattr(args, "image_size", None)
    if size is not None:
        import cv2

        images = [cv2.resize(im, size, interpolation=cv2.INTER_AREA) for im in images]
    return images


def optional_module(name: str):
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


# --------------------------------------------------------------------------- #
# Dask archives (archive, search)

NEEDS_DASK = "Needs the extra: pip install 'hull-census[dask]'."


def scheduler_option(p):
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on this Dask scheduler, e.g. tcp://127.0.0.1:8786 (started with 'dask scheduler' "
                        "and 'dask worker tcp://127.0.0.1:8786'; the sources and DIR must be at the same paths "
                        "on every worker); default: here, one partition after the other")


@contextmanager
def dask_client(address: str | None):
    if address is None:
        yield None
        return
    from distributed import Client

    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise CLIError(f"--scheduler {address}: cannot reach the Dask scheduler ({' '.join(str(exc).split())})") from None
    try:
        yield client
    finally:
        client.close()


def load_map(path: str):
    """The map at ``path``, binary or JSON (``hct map --json`` writes one), told apart
    by its first bytes, so that every verb reads what `hct map` writes."""
    from ..topomap import Map

    if os.path.isfile(path):
        with open(path, "rb") as fh:
            head = fh.read(64)
        if head.lstrip()[:1] == b"{":
            return Map.load_json(path)
    return Map.load(path)
