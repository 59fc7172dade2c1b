"""Documented limits on what hct accepts (docs/reliability.md).

Each limit is checked where the value enters (codes, settings, command-line options,
map and results files), so that no buffer is sized from an unchecked number and no
call runs unboundedly long.

>>> import hct
>>> len(hct.Code.from_bits(["1" * MAX_LAYER_BITS]).bits[0]) == MAX_LAYER_BITS
True
"""

from __future__ import annotations

from . import _core

__all__ = [
    "MAX_CENSUS_BITS",
    "MAX_DRAW_SIDE",
    "MAX_FEATURES",
    "MAX_FILE_BYTES",
    "MAX_FRAME_PIXELS",
    "MAX_IMAGE_SIDE",
    "MAX_LAYER_BITS",
]

#: Bits per hull code layer; the Rust core enforces it (``hull::code::MAX_LAYER_BITS``) in
#: ``Code.from_bits``, ``Code.from_bytes``, map loading and ``encode``. Comparing two
#: layers costs O(m * n), so this bounds every distance, Psi and search step.
MAX_LAYER_BITS = _core.MAX_LAYER_BITS

#: Bits of one census code (polar, panorama, grid); the core enforces it wherever a
#: census code is made or decoded. It bounds a query's rotations and every scan step.
MAX_CENSUS_BITS = _core.MAX_CENSUS_BITS

#: Keypoints per image (``max_features``): OpenCV takes a C ``int``.
MAX_FEATURES = 2**31 - 1

#: Width or height of ``image_size`` (frames are resized to it before detection).
MAX_IMAGE_SIDE = 16384

#: Pixels of one frame (width x height), checked from the JPEG / PNG / BMP header before
#: decoding and from the shape of any other image: 2^27 is 11585 x 11585, or 384 MB
#: as BGR. A 631-byte JPEG claiming 20000 x 20000 once decoded to 2.4 GB.
MAX_FRAME_PIXELS = 1 << 27

#: Width or height of a drawing (``hct show``): the image side times ``scale``.
MAX_DRAW_SIDE = 16384

#: Size of a map file (binary or JSON) or a results file that hct reads.
MAX_FILE_BYTES = 1 << 30
