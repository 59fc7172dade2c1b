"""Ring geometry of a catadioptric image: where the mirror is."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RingGeometry", "ring_geometry"]


@dataclass(frozen=True)
class RingGeometry:
    """The annulus of an omnidirectional image that shows the scene.

    Pixels closer than ``inner`` to ``center`` show the robot and camera (dark),
    pixels farther than ``outer`` lie outside the mirror rim (dark).

    Attributes
    ----------
    center : tuple of float
        ``(cx, cy)`` in pixels, OpenCV convention (x right, y down).
    inner, outer : float
        Radii in pixels.

    Examples
    --------
    >>> g = ring_geometry((512, 384))
    >>> g.center
    (256.0, 192.0)
    >>> bool(g.mask((512, 384))[192, 256 + int(g.inner) + 5])
    True
    """

    center: tuple[float, float]
    inner: float
    outer: float

    def radius(self, size: tuple[int, int]) -> np.ndarray:
        """Distance of every pixel of a ``size=(width, height)`` image from the centre."""
        w, h = size
        yy, xx = np.mgrid[0:h, 0:w]
        return np.hypot(xx - self.center[0], yy - self.center[1])

    def mask(self, size: tuple[int, int], *, margin: float = 0.0) -> np.ndarray:
        """Boolean ``(height, width)`` mask of the ring, shrunk by ``margin`` pixels on both edges."""
        r = self.radius(size)
        return (r >= self.inner + margin) & (r <= self.outer - margin)


def ring_geometry(size: tuple[int, int] = (512, 384)) -> RingGeometry:
    """Ring geometry the renderer uses for images of ``size=(width, height)``.

    The centre is the image centre ``(w/2, h/2)``; the mirror fills 94% of the
    shorter side and the camera/robot disc 22% of the mirror radius.

    Examples
    --------
    >>> ring_geometry((512, 384)).outer
    180.48
    """
    w, h = int(size[0]), int(size[1])
    if w < 16 or h < 16:
        raise ValueError(f"image size must be at least 16x16, got {size}")
    outer = round(0.47 * min(w, h), 2)
    return RingGeometry(center=(w / 2.0, h / 2.0), inner=round(0.22 * outer, 2), outer=outer)
