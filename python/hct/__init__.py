"""Hull Census Transform: a tiny binary scene code from the convex-hull layers of an
image's keypoints, for scene change detection, topological maps and place recognition
with omnidirectional cameras.

>>> import hct, numpy as np
>>> a = hct.Code.from_bits(["0110000011010110100010"])
>>> a.ranks
(9,)
>>> hct.distance(a, a)
0
"""

from importlib.metadata import PackageNotFoundError, version as _version

from ._core import (
    Code,
    CodeDecodeError,
    Index,
    align,
    distance,
    is_scene_change,
    omega,
    phi,
    psi,
    rank_product,
    similarity,
)
from ._encode import DEFAULT_LAYERS, DEFAULT_STRENGTH, FlatStrengthWarning, encode
from .features import DEFAULT_DETECTOR, DetectorUnavailableError, extract

try:
    __version__ = _version("hull-census")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "Code",
    "CodeDecodeError",
    "DEFAULT_DETECTOR",
    "DEFAULT_LAYERS",
    "DEFAULT_STRENGTH",
    "DetectorUnavailableError",
    "FlatStrengthWarning",
    "Index",
    "align",
    "distance",
    "encode",
    "extract",
    "is_scene_change",
    "omega",
    "phi",
    "psi",
    "rank_product",
    "similarity",
]
