"""Hull Census Transform: a tiny binary scene code from the convex-hull layers of an
image's keypoints, for scene change detection, topological maps and place recognition
with omnidirectional cameras.

>>> import hct
>>> a = hct.Code.from_bits(["0110000011010110100010"])
>>> a.ranks
(9,)
>>> hct.distance(a, hct.Code.from_bits(["1100000110101101000100"]))  # a rotated by one
0

The pipeline names (``hct.build_map``, ``hct.Localizer``, ``hct.read_sequence``, ...)
load on first use, so that ``import hct`` stays light (no OpenCV import).
"""

from . import _quiet  # noqa: F401  (before anything imports cv2)
from importlib import import_module
from importlib.metadata import PackageNotFoundError, version as _version
from typing import TYPE_CHECKING

from ._core import (
    Code,
    CodeDecodeError,
    IncompatibleCodesError,
    Index,
    align,
    distance,
    is_scene_change,
    omega,
    phi,
    psi,
    query_distance,
    query_similarity,
    rank_product,
    similarity,
)
from .codes import encode_image
from .codes.hull import DEFAULT_LAYERS, DEFAULT_STRENGTH, FlatStrengthWarning, encode
from .features import DEFAULT_DETECTOR, DetectorUnavailableError, extract

try:
    __version__ = _version("hull-census")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0+unknown"

_LAZY = {
    "FrameCode": "pipeline",
    "Settings": "pipeline",
    "SettingsMismatchError": "pipeline",
    "SettingsWarning": "pipeline",
    "encode_frames": "pipeline",
    "SceneChangeDetector": "scene",
    "FrameInfo": "topomap",
    "Map": "topomap",
    "Node": "topomap",
    "build_map": "topomap",
    "MapFileError": "mapfile",
    "HMMFilter": "localize",
    "Localizer": "localize",
    "Recognition": "localize",
    "Recognitions": "localize",
    "Frame": "io",
    "FrameSkippedWarning": "io",
    "read_sequence": "io",
    "RingMask": "mask",
    "estimate_ring": "mask",
    "draw_hull": "draw",
    "save_png": "draw",
    "plot_map": "plot",
    "plot_similarity_distributions": "plot",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'hct' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:
    from .draw import draw_hull, save_png
    from .io import Frame, FrameSkippedWarning, read_sequence
    from .localize import HMMFilter, Localizer, Recognition, Recognitions
    from .mapfile import MapFileError
    from .mask import RingMask, estimate_ring
    from .pipeline import FrameCode, Settings, SettingsMismatchError, SettingsWarning, encode_frames
    from .plot import plot_map, plot_similarity_distributions
    from .scene import SceneChangeDetector
    from .topomap import FrameInfo, Map, Node, build_map

__all__ = [
    "Code",
    "CodeDecodeError",
    "DEFAULT_DETECTOR",
    "DEFAULT_LAYERS",
    "DEFAULT_STRENGTH",
    "DetectorUnavailableError",
    "FlatStrengthWarning",
    "IncompatibleCodesError",
    "Index",
    "align",
    "distance",
    "encode",
    "encode_image",
    "extract",
    "is_scene_change",
    "omega",
    "phi",
    "psi",
    "query_distance",
    "query_similarity",
    "rank_product",
    "similarity",
    *_LAZY,
]
