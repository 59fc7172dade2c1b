"""Frame sources for hct: videos, image folders, path lists, COLD sequences, arrays.

Only numpy, OpenCV and the standard library are used, so this package works
without the compiled core.

Examples
--------
>>> from hct.io import read_sequence
>>> seq = read_sequence("run1/omni_cam", stride=2)    # doctest: +SKIP
>>> for frame in seq:                                 # doctest: +SKIP
...     frame.index, frame.timestamp, frame.label
"""

from . import cold
from .cold import parse_cold_name, read_places
from .frames import Frame, FrameSkippedWarning
from .sources import IMAGE_EXTENSIONS, Sequence, natural_key, read_sequence

__all__ = [
    "Frame",
    "FrameSkippedWarning",
    "IMAGE_EXTENSIONS",
    "Sequence",
    "cold",
    "natural_key",
    "parse_cold_name",
    "read_places",
    "read_sequence",
]
