"""What every census kind shares: reading the image, the cell layout cache, the call
into the core. Each kind module (:mod:`.polar`, :mod:`.panorama`, :mod:`.grid`)
only says which pixels make which cell and which cells are compared.

Cells are exact area means (every pixel whose centre falls in a cell counts once),
of gray computed with OpenCV's BGR weights. A bit is 1 when a cell is at least its
neighbour, so ties give 1: an all-black (or any constant) frame has every bit 1.
"""

from __future__ import annotations

import os

import numpy as np

from .. import _core
from .._lru import LRU

__all__ = ["STATS", "as_image", "check_planes", "check_spec", "check_stat", "encode_with", "layout", "whole"]

#: Cell statistics: gray mean; gray and red minus green; gray, red minus green and
#: blue minus yellow (``2 B - R - G``). Colour channels are 0 for gray images.
#: ``"structure"`` (panorama and grid kinds, the panorama default): gray mean and
#: mean gradient magnitude census, band-normalised across bands, plus two
#: orientation bits per cell (docs/design.md, "Panorama code (issue 10)").
#: ``"structure+colour"`` (panorama and grid kinds): ``"structure"`` with the red minus
#: green and blue minus yellow census bits of ``"opponent"`` added (docs/design.md,
#: "Defaults across data sets (issue 16)").
#: ``"two-scale"`` (grid kind): ``"structure+colour"`` with smoothed gradients and a
#: coarse part of 2 x 2 cells (docs/design.md, "Building the round-4b winner").
STATS = ("mean", "mean+rg", "opponent", "structure", "structure+colour", "two-scale")

#: Layouts kept per process (one per image size and geometry).
_layouts = LRU(16)


def as_image(image) -> np.ndarray:
    """A C-contiguous uint8/uint16 array (H, W), (H, W, 3) BGR or (H, W, 4) BGRA.

    A path is read with OpenCV (16-bit files stay 16-bit). Anything else is refused
    with a ``TypeError`` (wrong type or dtype) or ``ValueError`` (wrong shape, empty).
    """
    if isinstance(image, (str, os.PathLike)):
        import cv2

        from ..io.sources import check_input
        from ..io.header import check_pixels
        from ..io.quiet import c_stderr_silenced

        path = os.fspath(image)
        if not os.path.exists(path):
            raise FileNotFoundError(f"no such image file: {path}")
        if os.path.isdir(path):
            raise ValueError(f"{path}: is a folder, not an image file")
        check_input(path)
        with open(path, "rb") as fh:
            data = fh.read()
        check_pixels(data, path)  # from the header, before decoding
        with c_stderr_silenced():  # libjpeg prints its own warnings to C stderr
            img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) if data else None
        if img is None:
            raise ValueError(f"not a decodable image: {path}")
        image = img
    if not isinstance(image, np.ndarray):
        raise TypeError(f"image must be a numpy array or a path, got {type(image).__name__}")
    if image.dtype.kind == "u" and image.dtype.itemsize == 2 and not image.dtype.isnative:
        image = image.astype(np.uint16)  # big-endian ">u2": the same values, native order
    if image.dtype not in (np.uint8, np.uint16):
        raise TypeError(
            f"image dtype must be uint8 or uint16, got {image.dtype} "
            "(convert float images explicitly, e.g. (img * 255).astype(np.uint8))"
        )
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (3, 4))):
        raise ValueError(f"image must be (H, W) gray, (H, W, 3) BGR or (H, W, 4) BGRA, got shape {image.shape}")
    if image.size == 0:
        raise ValueError(f"empty image of shape {image.shape}")
    from ..limits import MAX_FRAME_PIXELS

    if image.shape[0] * image.shape[1] > MAX_FRAME_PIXELS:
        raise ValueError(f"image of {image.shape[1]}x{image.shape[0]} pixels, more than the limit of "
                         f"{MAX_FRAME_PIXELS} (hct.limits.MAX_FRAME_PIXELS)")
    return np.ascontiguousarray(image)


def check_planes(planes) -> tuple[tuple[int, int], ...]:
    """Bit planes as a tuple of ``(dr, dc)`` pairs of small non-negative ints."""
    try:
        planes = list(planes)  # an iterator would be used up by the first pass
        out = tuple((int(dr), int(dc)) for dr, dc in planes)
        ok = all(
            isinstance(v, (int, np.integer)) and not isinstance(v, bool) for p in planes for v in p
        ) and all(0 <= v < 256 for p in out for v in p)
    except (TypeError, ValueError):
        ok = False
    if not ok or not out:
        raise ValueError(f"planes must be a non-empty sequence of (row, column) offsets in 0..255, got {planes!r}")
    return out


def whole(v) -> int:
    """``v`` as an int when it is a whole number (``3``, ``3.0``, ``np.int64(3)``), else ValueError."""
    if isinstance(v, bool):
        raise TypeError("a bool")
    i = int(v)
    if i != v:
        raise ValueError(f"{v!r} is not a whole number")
    return i


def check_spec(kind: str, rows: int, cols: int, planes, stat: str) -> None:
    """Refuse parameters beyond the limits (``MAX_CENSUS_BITS``) before a layout is built:
    building one for a large image takes seconds, to be thrown away."""
    _core.census_check(kind, rows, cols, list(planes), check_stat(stat))


def check_stat(stat) -> str:
    if stat not in STATS:
        raise ValueError(f"stat must be one of {', '.join(STATS)}, got {stat!r}")
    return stat


def layout(key: tuple, make):
    """The layout for ``key`` (kind, image size, geometry, cells), built once."""
    return _layouts.get(key, make)


def encode_with(lay, image: np.ndarray, kind: str, planes, stat: str, *, weights: bool = False) -> _core.Code:
    return _core.census_encode(lay, image, kind, list(planes), check_stat(stat), weights)
