"""The grid census for ordinary (perspective or fisheye) cameras: an area-averaged
thumbnail of ``cols x rows`` cells and ordinal bits between neighbouring cells,
compared by plain Hamming distance (no shift: a perspective camera that turns sees
another scene, not a shifted one).

The default (docs/design.md, "Defaults across data sets (issue 16)") is 24 x 12 cells,
the vertical plane, statistic ``"structure+colour"``: per cell the mean gray, the mean
gradient magnitude, red minus green and blue minus yellow, each against the cell
below, and two edge-orientation bits: 1,632 bits, 213 bytes.
"""

from __future__ import annotations

from .. import _core
from . import census
from .base import CensusEncoder
from .polar import _count

__all__ = ["DEFAULTS", "GridEncoder", "encode"]

#: Default options, chosen across data sets (docs/design.md, "Defaults across data sets").
DEFAULTS = {"cols": 24, "rows": 12, "planes": ((1, 0),), "stat": "structure+colour"}


def encode(image, *, cols: int = DEFAULTS["cols"], rows: int = DEFAULTS["rows"], planes=DEFAULTS["planes"],
           stat: str = DEFAULTS["stat"], field=None):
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
    stat : {"structure+colour", "structure", "opponent", "mean", "mean+rg"}
        Cell statistic: gray, gradient magnitude, red minus green and blue minus
        yellow, plus two orientation bits per cell (default); the same without the
        colour channels; gray, red minus green and blue minus yellow; gray only; gray
        and red minus green. Colour channels are 0 in a gray image (all their bits 1).
    field : (x0, y0, x1, y1), optional
        The part of the image to use, in pixels (default: all of it).

    Examples
    --------
    >>> import numpy as np, hct
    >>> img = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    >>> c = hct.encode_image(img, kind="grid")
    >>> brighter = img.astype(np.uint16) * 3            # a gain change keeps every bit
    >>> c.kind, c.total_bits, len(bytes(c)), hct.distance(c, hct.encode_image(brighter, kind="grid"))
    ('grid', 1632, 213, 0)
    """
    img = census.as_image(image)
    cols, rows = _count("cols", cols), _count("rows", rows)
    planes = census.check_planes(planes)
    h, w = img.shape[:2]
    fx = field_of(field, w, h)
    census.check_spec("grid", rows, cols, planes, stat)
    key = ("grid", w, h, fx, rows, cols)
    lay = census.layout(key, lambda: _core.grid_layout(w, h, fx, rows, cols))
    return census.encode_with(lay, img, "grid", planes, stat)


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

    def describe(self) -> str:
        o = self.options
        return f"grid census {o['cols']}x{o['rows']} cells, stat {o['stat']}"
