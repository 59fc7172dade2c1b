"""The panorama census: a 360-degree equirectangular or cylindrical panorama (its
full width is one turn) cut into sectors (columns) x bands (rows) of a vertical
field, with the polar kind's bits and distance. A mirror-ring image unwrapped about
its centre is such a panorama; a change of heading is a cyclic shift of the columns,
so a turn by whole sectors leaves the distance at 0.

The default (docs/design.md, "Defaults across data sets (issue 16)") is 32 sectors x
8 bands of rows [0.15, 0.85) of the height (the top and bottom 15 % dropped),
statistic ``"structure"``: per cell the mean gray and the mean gradient magnitude, each
with next-sector and next-band bits (the band comparisons on each band divided by its
mean over the sectors), and two orientation bits (signs of the cell sums of
``(gx^2 - gy^2) / |g|`` and ``2 gx gy / |g|``): 1,472 bits, 195 bytes. Gradients are
central differences that wrap across the seam, so a turn by whole sectors is still
exact.
"""

from __future__ import annotations

from .. import _core
from . import census
from .base import CensusEncoder
from .polar import _count

__all__ = ["DEFAULTS", "PanoramaEncoder", "encode"]

#: Default options, chosen across data sets (docs/design.md, "Defaults across data sets").
DEFAULTS = {"sectors": 32, "bands": 8, "planes": ((0, 1), (1, 0)), "stat": "structure", "rows": (0.15, 0.85)}


def encode(image, *, sectors: int = DEFAULTS["sectors"], bands: int = DEFAULTS["bands"], planes=DEFAULTS["planes"],
           stat: str = DEFAULTS["stat"], rows=DEFAULTS["rows"]):
    """Panorama census code.

    Parameters
    ----------
    image : array or path
        uint8/uint16 gray, BGR or BGRA panorama whose width spans 360 degrees.
    sectors, bands : int
        Cells: columns of equal angle, rows of equal height.
    planes : sequence of (dr, dc)
        As for the polar kind: ``(0, 1)`` next sector, ``(1, 0)`` next band down.
    stat : {"structure", "structure+colour", "mean", "mean+rg", "opponent"}
        Cell statistic: ``"structure"`` (default; gray and gradient-magnitude census
        plus orientation bits, see above), the same with the opponent colour bits, or
        the polar kind's means.
    rows : (top, bottom)
        The vertical field used, as fractions of the height (default ``(0.15, 0.85)``;
        e.g. ``(2/7, 1)`` drops only the sky of a street panorama).

    Examples
    --------
    >>> import numpy as np, hct
    >>> pano = np.random.default_rng(0).integers(0, 255, (64, 256, 3), dtype=np.uint8)
    >>> c = hct.encode_image(pano, kind="panorama")
    >>> c.params["stat"], len(c.bits), len(c.bits[0])  # 46 rows of 32 bits
    ('structure', 46, 32)
    >>> hct.distance(c, hct.encode_image(np.roll(pano, 40, axis=1), kind="panorama"))  # 5 of 32 sectors
    0
    >>> hct.encode_image(pano.astype(np.uint16) * 3, kind="panorama") == c  # gain
    True
    >>> m = hct.encode_image(pano, kind="panorama", stat="mean", sectors=64, bands=6, rows=(0, 1))
    >>> hct.distance(m, hct.encode_image(np.roll(pano, 40, axis=1), kind="panorama", stat="mean", sectors=64,
    ...                                  bands=6, rows=(0, 1)))  # 10 of 64 sectors
    0
    """
    img = census.as_image(image)
    sectors, bands = _count("sectors", sectors), _count("bands", bands)
    planes = census.check_planes(planes)
    h, w = img.shape[:2]
    y0, y1 = field_rows(rows, h)
    census.check_spec("panorama", bands, sectors, planes, stat)
    key = ("panorama", w, h, y0, y1, bands, sectors)
    lay = census.layout(key, lambda: _core.grid_layout(w, h, (0, y0, w, y1), bands, sectors, wrap=True))
    return census.encode_with(lay, img, "panorama", planes, stat)


def field_rows(rows, h: int) -> tuple[int, int]:
    try:
        if isinstance(rows, (str, bytes)):
            raise TypeError("a string")
        top, bottom = (float(v) for v in rows)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"rows must be (top, bottom) fractions of the height, got {rows!r}") from None
    if not (0.0 <= top < bottom <= 1.0):
        raise ValueError(f"rows must satisfy 0 <= top < bottom <= 1, got {rows!r}")
    y0, y1 = int(round(top * h)), int(round(bottom * h))
    if y1 <= y0:
        raise ValueError(f"rows {rows!r} select no pixel row of a {h}-pixel-high image")
    return y0, y1


class PanoramaEncoder(CensusEncoder):
    """The panorama kind's encoder (see :mod:`hct.codes.base`)."""

    kind = "panorama"
    CELLS = ("sectors", "bands")
    FIELD = "rows"
    DEFAULTS = DEFAULTS
    encode_image = staticmethod(encode)

    @classmethod
    def normalise(cls, name: str, value):
        if name != "rows":
            return super().normalise(name, value)
        try:
            top, bottom = (float(x) for x in value)
        except (TypeError, ValueError):
            raise ValueError(f"Settings.code_options: rows must be (top, bottom) fractions, got {value!r}") from None
        if not 0.0 <= top < bottom <= 1.0:
            raise ValueError(f"Settings.code_options: rows must satisfy 0 <= top < bottom <= 1, got {value!r}")
        return (top, bottom)

    @classmethod
    def cells_drawn(cls, shape, options: dict, mask=None) -> dict:
        h, w = shape[:2]
        y0, y1 = field_rows(options["rows"], h)
        return {"field": (0, y0, w, y1)}

    def describe(self) -> str:
        o = self.options
        top, bottom = o["rows"]
        return (f"panorama census {o['sectors']} sectors x {o['bands']} bands of rows {top:.2f}..{bottom:.2f} "
                f"of the height, stat {o['stat']}")
