"""``code="auto"``: which code kind suits a camera, judged from its first frames.

One rule, used by the Python API and the CLI alike (docs/design.md, "code=auto"):

1. a mirror ring that :func:`hct.mask.mirror_ring` accepts -> ``"polar"``;
2. else an aspect of 2:1 or wider whose left and right edges meet (a 360-degree
   panorama wraps around: its first and last columns differ about as much as
   neighbouring columns do) -> ``"panorama"``;
3. anything else -> ``"grid"``.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

__all__ = ["FRAMES", "MAX_SEAM_RATIO", "PANORAMA_ASPECT", "Choice", "aspect_text", "choose_kind"]

#: First frames the choice looks at (more make the ring test surer; they are kept in memory).
FRAMES = 8
#: Width over height from which a frame can be a 360-degree panorama (equirectangular: 2).
PANORAMA_ASPECT = 2.0
#: Largest median ratio of the seam step (first vs last column) to the typical step between
#: neighbouring columns for a panorama, on frames area-averaged to at most 128 x 32
#: (measured over every 8 consecutive frames: TSUNAMI at most 1.61, the demo's rendered
#: panoramas 1.52, the 2:1 Nordland front-camera thumbnails at least 2.3).
MAX_SEAM_RATIO = 2.0
#: Frames whose typical step between neighbouring columns is below this many grey levels
#: (of 255) are too flat to judge the seam.
_MIN_COLUMN_STEP = 2.0
#: The seam is judged on frames area-averaged to at most this many columns x rows: a
#: fine panorama's neighbouring columns barely differ, and the ratio would be noise.
_SEAM_SIZE = (128, 32)


@dataclass(frozen=True)
class Choice:
    """What :func:`choose_kind` decided.

    Attributes
    ----------
    kind : str
        ``"polar"``, ``"panorama"`` or ``"grid"``.
    reason : str
        Why, for people (``"no mirror ring, aspect 4:3"``).
    mask : hct.RingMask or None
        The mirror ring found, when ``kind == "polar"``.
    detail : str
        Why there is no mirror ring, in full (empty for the polar kind).
    """

    kind: str
    reason: str
    mask: Any = None
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.kind} (auto: {self.reason})"


def aspect_text(width: int, height: int) -> str:
    """``"4:3"``, ``"2:1"``, or ``"4.6:1"`` when no small ratio fits.

    >>> aspect_text(160, 120), aspect_text(64, 32), aspect_text(1024, 224)
    ('4:3', '2:1', '4.6:1')
    """
    f = Fraction(width, height)
    if f.numerator <= 21 and f.denominator <= 10:
        return f"{f.numerator}:{f.denominator}"
    return f"{width / height:.1f}:1" if width >= height else f"1:{height / width:.1f}"


def _gray8(image: np.ndarray) -> np.ndarray:
    g = image.astype(np.float64)
    if g.ndim == 3:
        g = g[..., :3] @ np.array([0.114, 0.587, 0.299])  # BGR weights
    return g * (255.0 / 65535.0) if image.dtype == np.uint16 else g


def _seam_ratio(image: np.ndarray) -> float | None:
    """Step across the left/right seam over the median step between neighbouring columns."""
    import cv2

    g = _gray8(image)
    if g.shape[1] < 3:
        return None
    size = (min(_SEAM_SIZE[0], g.shape[1]), min(_SEAM_SIZE[1], g.shape[0]))
    g = cv2.resize(g, size, interpolation=cv2.INTER_AREA)
    step = float(np.median(np.abs(np.diff(g, axis=1)).mean(axis=0)))
    if step < _MIN_COLUMN_STEP:
        return None
    return float(np.abs(g[:, 0] - g[:, -1]).mean()) / step


def choose_kind(images, *, mask=None) -> Choice:
    """The code kind for frames of one camera (``code="auto"``), with the reason.

    Parameters
    ----------
    images : sequence of arrays
        The first frames of a run (uint8/uint16 gray, BGR or BGRA, one size); the
        first :data:`FRAMES` are used.
    mask : hct.RingMask, optional
        A ring the user gave: the polar kind, without looking.

    Returns
    -------
    Choice

    Raises
    ------
    ValueError
        No frame, frames of several sizes, or frames under 8 pixels on a side.

    Examples
    --------
    >>> import numpy as np, cv2
    >>> from hct.codes import choose_kind
    >>> str(choose_kind([np.zeros((120, 160), np.uint8)]))
    'grid (auto: flat frames (grey levels 0..0), nothing to judge: the kind for ordinary cameras)'
    >>> c = choose_kind([np.random.default_rng(0).integers(0, 255, (120, 160), dtype=np.uint8)])
    >>> c.kind, c.reason
    ('grid', 'no mirror ring, aspect 4:3')
    >>> ring = np.zeros((480, 640), np.uint8)
    >>> _ = cv2.circle(ring, (330, 250), 200, 180, -1)
    >>> _ = cv2.circle(ring, (330, 250), 50, 10, -1)
    >>> choose_kind([ring]).kind
    'polar'
    >>> turn = np.linspace(0, 16 * np.pi, 512, endpoint=False)          # 8 periods in one turn
    >>> pano = np.tile(np.sin(turn) * 100 + 120, (96, 1)).astype(np.uint8)
    >>> print(choose_kind([pano]))
    panorama (auto: aspect 16:3, left and right edges meet: a 360-degree panorama)
    >>> print(choose_kind([pano[:, :400]]))                              # not a whole turn
    grid (auto: no mirror ring, aspect 4.2:1 but the left and right edges do not meet)
    """
    from ..mask import mirror_ring
    from .census import as_image

    frames = [as_image(im) for im in list(images)[:FRAMES]]
    if not frames:
        raise ValueError("choosing the code kind needs at least one frame")
    h, w = frames[0].shape[:2]
    if any(f.shape[:2] != (h, w) for f in frames):
        raise ValueError("the first frames differ in size: they do not come from one camera")
    aspect = aspect_text(w, h)
    if mask is not None:
        return Choice("polar", "the ring given", mask)
    if min(h, w) < 4:
        raise ValueError(f"{w}x{h} frames are too small to judge which code kind suits them, and for any "
                         "census code (the smallest, code='grid' with 4 x 4 cells, hct: --code grid --cells 4x4, "
                         "needs frames of at least 4 x 4 pixels)")
    if min(h, w) < 8:
        raise ValueError(f"{w}x{h} frames are too small to judge which code kind suits them: give the kind "
                         "(e.g. code='grid' with cells that fit, hct: --code grid --cells 4x4)")
    lo = min(float(_gray8(f).min()) for f in frames)
    hi = max(float(_gray8(f).max()) for f in frames)
    if hi - lo < 10.0:
        return Choice("grid", f"flat frames (grey levels {lo:.0f}..{hi:.0f}), nothing to judge: "
                              "the kind for ordinary cameras")
    try:
        ring = mirror_ring(frames)
    except ValueError as exc:
        why = str(exc)
    else:
        (cx, cy), r0, r1 = ring.center, ring.inner, ring.outer
        return Choice("polar", f"mirror ring centre ({cx:.1f}, {cy:.1f}), radii {r0:.1f}..{r1:.1f} px", ring)
    if w < PANORAMA_ASPECT * h:
        return Choice("grid", f"no mirror ring, aspect {aspect}", detail=why)
    ratios = [r for r in map(_seam_ratio, frames) if r is not None]
    if not ratios:
        return Choice("grid", f"no mirror ring, aspect {aspect} but too flat to tell whether the left and right "
                              "edges meet", detail=why)
    if float(np.median(ratios)) > MAX_SEAM_RATIO:
        return Choice("grid", f"no mirror ring, aspect {aspect} but the left and right edges do not meet",
                      detail=why)
    return Choice("panorama", f"aspect {aspect}, left and right edges meet: a 360-degree panorama", detail=why)
