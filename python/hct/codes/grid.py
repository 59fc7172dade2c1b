"""The grid census for ordinary (perspective or fisheye) cameras: an area-averaged
thumbnail of ``cols x rows`` cells and ordinal bits between neighbouring cells,
compared by plain Hamming distance (no shift: a perspective camera that turns sees
another scene, not a shifted one).

The default (docs/design.md, "Defaults across data sets (issue 16)" and "Building the
round-4b winner") is 24 x 12 cells, the vertical plane, statistic ``"two-scale"``: per
cell the mean gray, the mean gradient magnitude (of the 3 x 3 binomial-smoothed image),
red minus green and blue minus yellow, each against the cell below, two edge-orientation
bits, and gray and gradient of a 12 x 6 grid of 2 x 2 cells against the cell below and
to the right: 1,884 bits, 245 bytes. A code made from an image also carries *query
weights* (``weights=True``): searched with, it counts a near tie less than a clear
difference; stored, it is the plain code.

A large frame is first reduced (``scale="auto"``) so that every cell spans at least 8
pixels each way and less than 16 in one of them (up to the largest factor, 16), the
cell sizes the defaults were chosen on: the code
of a 640 x 480 frame is the code of its 320 x 240 area-average, and the encode time
hardly grows with the sensor (docs/design.md, "The grid kind's working scale").
"""

from __future__ import annotations

import numpy as np

from .. import _core
from . import census
from .base import CensusEncoder
from .polar import _count

__all__ = ["DEFAULTS", "GridEncoder", "MIN_CELL_PIXELS", "SCALES", "encode", "scale_of"]

#: Default options, chosen across data sets (docs/design.md, "Defaults across data sets").
DEFAULTS = {"cols": 24, "rows": 12, "planes": ((1, 0),), "stat": "two-scale", "scale": "auto",
            "weights": "auto"}
#: Reduction factors ``scale`` may take.
SCALES = (1, 2, 4, 8, 16)
#: ``scale="auto"`` reduces while every cell keeps at least this many pixels each way.
MIN_CELL_PIXELS = 8


def encode(image, *, cols: int = DEFAULTS["cols"], rows: int = DEFAULTS["rows"], planes=DEFAULTS["planes"],
           stat: str = DEFAULTS["stat"], field=None, scale=DEFAULTS["scale"], weights: bool | str = DEFAULTS["weights"]):
    """Grid census code of an image.

    Parameters
    ----------
    image : array or path
        uint8/uint16 gray, BGR or BGRA.
    cols, rows : int
        Thumbnail size in cells.
    planes : sequence of (dr, dc)
        ``(1, 0)``: each cell against the one below (default); ``(0, 1)``: against its
        right neighbour; larger offsets compare cells further apart.
    stat : {"structure+colour", "two-scale", "structure", "opponent", "mean", "mean+rg"}
        Cell statistic: gray, gradient magnitude, red minus green and blue minus
        yellow, plus two orientation bits per cell (default); ``"two-scale"``: the
        same with the gradients of the 3 x 3 binomial-smoothed image, plus gray and
        gradient bits of a coarse grid of 2 x 2 cells against the cell below and to
        the right (even ``cols`` and ``rows``, at least 4; docs/design.md, "Building
        the round-4b winner"); the same without the colour channels; gray, red minus
        green and blue minus yellow; gray only; gray and red minus green. Colour
        channels are 0 in a gray image (all their bits 1).
    field : (x0, y0, x1, y1), optional
        The part of the image to use, in pixels (default: all of it).
    scale : "auto" or {1, 2, 4, 8, 16}
        Reduce the field by this factor (OpenCV's area average, the field cropped to
        whole blocks) before the cells are taken. ``"auto"`` (default): the largest
        factor that leaves every cell at least 8 pixels wide and tall (:func:`scale_of`);
        at the default 24 x 12 cells, 1 when the field is narrower than 384 or lower
        than 192 pixels.
    weights : "auto" or bool
        Give the code *query weights*: per bit how clear its comparison was
        (``min(1, contrast / its group's median)``, in fifteenths), so that a search
        with this code as the query counts a near tie less than a clear difference
        (:meth:`hct.Index.search`, :func:`hct.query_similarity`). The bits, the bytes
        and equality are those of the plain code; a stored code needs no weights. For
        the structure statistics only; ``"auto"`` (default): for those, and not for the
        others.

    Examples
    --------
    >>> import numpy as np, hct
    >>> img = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    >>> c = hct.encode_image(img, kind="grid")
    >>> brighter = img.astype(np.uint16) * 3            # a gain change keeps every bit
    >>> c.kind, c.total_bits, len(bytes(c)), hct.distance(c, hct.encode_image(brighter, kind="grid"))
    ('grid', 1884, 245, 0)
    >>> c.weighted, hct.query_similarity(c, hct.encode_image(brighter, kind="grid"))
    (True, 1.0)
    """
    img = census.as_image(image)
    cols, rows = _count("cols", cols), _count("rows", rows)
    planes = census.check_planes(planes)
    h, w = img.shape[:2]
    fx = field_of(field, w, h)
    census.check_spec("grid", rows, cols, planes, stat)
    weights = check_weights(weights, stat)
    f = scale_of(scale, fx, cols, rows)
    if f > 1:
        img, fx = _reduced(img, fx, f, cols, rows)
        h, w = img.shape[:2]
    key = ("grid", w, h, fx, rows, cols)
    lay = census.layout(key, lambda: _core.grid_layout(w, h, fx, rows, cols))
    return census.encode_with(lay, img, "grid", planes, stat, weights=weights)


#: The statistics that have query weights.
WEIGHTED_STATS = ("structure", "structure+colour", "two-scale")


def check_weights(weights, stat: str) -> bool:
    """``weights`` as a bool for ``stat`` (``"auto"``: whether the statistic has query weights)."""
    if isinstance(weights, str) and weights == "auto":
        return stat in WEIGHTED_STATS
    if not isinstance(weights, (bool, np.bool_)):
        raise ValueError(f"weights must be 'auto', True or False, got {weights!r}")
    if weights and stat not in WEIGHTED_STATS:
        raise ValueError(f"query weights are for the structure statistics (structure, structure+colour, two-scale), "
                         f"not stat {stat!r}")
    return bool(weights)


def scale_of(scale, field, cols: int, rows: int) -> int:
    """The reduction factor of ``scale`` for a field ``(x0, y0, x1, y1)`` of
    ``cols x rows`` cells.

    >>> scale_of("auto", (0, 0, 640, 480), 24, 12), scale_of("auto", (0, 0, 320, 240), 24, 12)
    (2, 1)
    >>> scale_of("auto", (0, 0, 1920, 1080), 24, 12), scale_of(4, (0, 0, 320, 240), 24, 12)
    (8, 4)
    """
    scale = check_scale(scale)
    if scale != "auto":
        return scale
    fw, fh = field[2] - field[0], field[3] - field[1]
    f = 1
    while 2 * f <= SCALES[-1] and fw // (2 * f) >= MIN_CELL_PIXELS * cols and fh // (2 * f) >= MIN_CELL_PIXELS * rows:
        f *= 2
    return f


def check_scale(scale):
    """``scale`` in canonical form: ``"auto"`` or an int of :data:`SCALES`."""
    if isinstance(scale, str) and scale == "auto":
        return scale
    if not isinstance(scale, bool) and isinstance(scale, (int, np.integer)) and int(scale) in SCALES:
        return int(scale)
    raise ValueError(f"scale must be 'auto' or one of {', '.join(map(str, SCALES))}, got {scale!r}")


def _reduced(img, field, f: int, cols: int, rows: int):
    x0, y0, x1, y1 = field
    w, h = (x1 - x0) // f, (y1 - y0) // f
    if w < cols or h < rows:
        raise ValueError(f"scale {f} leaves {w}x{h} pixels of the {x1 - x0}x{y1 - y0} field for {cols}x{rows} cells")
    import cv2  # here: `import hct` does not load OpenCV

    # whole blocks only: OpenCV's area average is then each block's rounded mean
    out = cv2.resize(img[y0:y0 + h * f, x0:x0 + w * f], (w, h), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(out), (0, 0, w, h)


def field_of(field, w: int, h: int) -> tuple[int, int, int, int]:
    if field is None:
        return (0, 0, w, h)
    try:
        if isinstance(field, (str, bytes)):
            raise TypeError("a string")
        x0, y0, x1, y1 = (census.whole(v) for v in field)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"field must be (x0, y0, x1, y1) in whole pixels, got {field!r}") from None
    if not (0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h):
        raise ValueError(f"field {field!r} is empty or outside the {w}x{h} image")
    return (x0, y0, x1, y1)


class GridEncoder(CensusEncoder):
    """The grid kind's encoder (see :mod:`hct.codes.base`)."""

    kind = "grid"
    CELLS = ("cols", "rows")
    DEFAULTS = DEFAULTS
    encode_image = staticmethod(encode)

    @classmethod
    def normalise(cls, name: str, value):
        if name == "scale":
            return check_scale(value)
        if name == "weights":
            return value if isinstance(value, str) and value == "auto" else check_weights(value, "structure")
        return super().normalise(name, value)

    @classmethod
    def check_options(cls, options: dict | None) -> dict:
        out = super().check_options(options)
        out["weights"] = check_weights(out["weights"], out["stat"])  # "auto" resolved: maps record a bool
        return out

    def describe(self) -> str:
        o = self.options
        scale = o.get("scale", "auto")  # maps from before the option: scale 1, said so
        return f"grid census {o['cols']}x{o['rows']} cells, stat {o['stat']}" + (
            "" if scale == "auto" else f", scale {scale}") + (", query weights" if o.get("weights") else "")
