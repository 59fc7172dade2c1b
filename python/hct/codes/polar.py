"""The polar census: a mirror-ring (catadioptric) image unwrapped around the ring's
centre into sectors (columns) x bands (rows), and ordinal bits between neighbouring
cells. A turn of the robot on the spot rotates the image about the centre, which
shifts every band by the same number of sectors: the distance minimises over one
joint cyclic shift, so a turn by whole sectors leaves it at 0.
"""

from __future__ import annotations

from .. import _core
from . import census
from .base import CensusEncoder

__all__ = ["DEFAULTS", "PolarEncoder", "RING_WAY_OUT", "encode"]

#: Default options, chosen by measurement (docs/design.md, "Census codes").
DEFAULTS = {"sectors": 64, "bands": 4, "planes": ((0, 1), (1, 0)), "stat": "mean+rg"}


def encode(image, *, mask=None, sectors: int = 64, bands: int = 4, planes=DEFAULTS["planes"],
           stat: str = DEFAULTS["stat"]):
    """Polar census code of a mirror-ring image.

    Parameters
    ----------
    image : array or path
        uint8/uint16 gray, BGR or BGRA.
    mask : hct.RingMask, optional
        The ring (centre, inner and outer radius) in this image's pixels. When None it
        is estimated from this image with :func:`hct.estimate_ring` (slow, and it can
        move a little from frame to frame: estimate once and pass it for a video).
    sectors, bands : int
        Cells of the unwrapped ring: angles (clockwise from the +x axis, as seen in the
        image) and radii (innermost band first).
    planes : sequence of (dr, dc)
        Which cells are compared: ``(0, 1)`` each cell with the next sector
        (azimuth bits), ``(1, 0)`` with the next band outward (radial bits).
    stat : {"mean+rg", "mean", "opponent"}
        Cell statistic: gray and red minus green (default), gray only, or gray and
        both opponent colour channels. Every channel gets every plane's bits.

    Examples
    --------
    >>> import numpy as np, hct
    >>> img = np.random.default_rng(0).integers(0, 255, (240, 320), dtype=np.uint8)
    >>> ring = hct.RingMask(center=(160.0, 120.0), inner=30.0, outer=110.0)
    >>> c = hct.encode_image(img, kind="polar", mask=ring)
    >>> c.kind, c.total_bits, len(bytes(c))
    ('polar', 896, 123)
    >>> turned = np.rot90(img).copy()   # 90 degrees = 16 of 64 sectors; the ring centre moves with it
    >>> hct.distance(c, hct.encode_image(turned, kind="polar", mask=hct.RingMask(center=(120.0, 159.0), inner=30.0, outer=110.0)))
    0
    """
    from ..mask import RingMask, estimate_ring

    img = census.as_image(image)
    if mask is None:
        mask = estimate_ring(img)
    if not isinstance(mask, RingMask):
        raise TypeError(f"mask must be a hct.RingMask or None, got {type(mask).__name__}")
    sectors, bands = _count("sectors", sectors), _count("bands", bands)
    planes = census.check_planes(planes)
    h, w = img.shape[:2]
    (cx, cy), r0, r1 = mask.center, mask.inner, mask.outer
    census.check_spec("polar", bands, sectors, planes, stat)
    key = ("polar", w, h, float(cx), float(cy), float(r0), float(r1), bands, sectors)
    lay = census.layout(key, lambda: _core.polar_layout(w, h, (cx, cy), r0, r1, bands, sectors))
    return census.encode_with(lay, img, "polar", planes, stat)


def _count(name: str, v) -> int:
    if isinstance(v, bool) or not hasattr(v, "__index__"):
        raise TypeError(f"{name} must be an int, got {v!r}")
    v = int(v)
    if not 1 <= v <= 1024:
        raise ValueError(f"{name} must be in 1..1024, got {v}")
    return v


#: What to do when the ring does not suit the frames (said in every ring error).
RING_WAY_OUT = "if these are not mirror-ring images, use code='grid' (hct: --code grid)"


class PolarEncoder(CensusEncoder):
    """The polar kind's encoder: the ring is the settings' mask, or estimated from the
    run's first frame (one ring for the whole run: a ring estimated per frame would
    wobble, and the map must record the one its codes used)."""

    kind = "polar"
    CELLS = ("sectors", "bands")
    DEFAULTS = DEFAULTS

    def __init__(self, settings):
        super().__init__(settings)
        self.mask = settings.mask

    @property
    def wants_frames(self) -> int:
        return 0 if self.mask is not None else 1

    def prepare(self, images: list) -> None:
        if self.mask is not None:
            return
        from ..mask import estimate_ring

        if not images:
            raise ValueError(f"the polar code needs a mirror ring, and there is no frame to find it in; {RING_WAY_OUT}")
        try:
            self.mask = estimate_ring(images)
        except ValueError as exc:
            raise ValueError(f"could not find the mirror ring ({exc}); {RING_WAY_OUT}, "
                             "or give the ring (mask=hct.RingMask(...), hct: --mask cx,cy,inner,outer)") from None

    def learned(self) -> dict:
        return {"mask": self.mask}

    def encode(self, image):
        try:
            return encode(image, mask=self.mask, **self.options), None
        except ValueError as exc:
            if "covers no pixel" not in str(exc):
                raise
            raise ValueError(f"{exc} (ring centre ({self.mask.center[0]:.1f}, {self.mask.center[1]:.1f}), radii "
                             f"{self.mask.inner:.1f}..{self.mask.outer:.1f} px); {RING_WAY_OUT}") from None

    @classmethod
    def encode_one(cls, image, *, mask=None, **options):
        return encode(image, mask=mask, **cls.merged(options))

    @classmethod
    def cells_drawn(cls, shape, options: dict, mask=None) -> dict:
        return {"ring": mask}

    def describe(self) -> str:
        o, m = self.options, self.mask
        ring = ("ring estimated from the first frame" if m is None else
                f"ring centre ({m.center[0]:.1f}, {m.center[1]:.1f}), radii {m.inner:.1f}..{m.outer:.1f} px")
        return f"polar census {o['sectors']} sectors x {o['bands']} bands, stat {o['stat']}, {ring}"
