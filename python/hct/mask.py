"""The annular field of view of a catadioptric (mirror) omnidirectional camera.

A camera looking at a convex mirror sees the scene in a bright disc (the
mirror) with a dark centre (the reflection of the camera and robot) and
nothing useful outside the rim. :class:`RingMask` describes that annulus and
:func:`estimate_ring` finds it from frames.

Only numpy, OpenCV and the standard library are used.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["RingMask", "estimate_ring", "mirror_ring"]


def _finite_float(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"RingMask.{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"RingMask.{name} must be finite, got {v}")
    return v


@dataclass(frozen=True)
class RingMask:
    """An annulus ``inner <= r <= outer`` around ``center``, in pixels.

    Parameters
    ----------
    center : (float, float)
        ``(cx, cy)``: ``x`` to the right, ``y`` down, pixel centres at integer
        coordinates (the OpenCV / keypoint convention).
    inner : float
        Radius of the central blind disc (camera and robot reflection); 0 if none.
    outer : float
        Radius of the mirror rim.

    Raises
    ------
    ValueError
        Unless all values are finite, ``0 <= inner < outer``.

    Examples
    --------
    >>> import numpy as np
    >>> m = RingMask(center=(320.0, 240.0), inner=40.0, outer=200.0)
    >>> m.contains(np.array([[320.0, 240.0], [400.0, 240.0], [520.0, 240.0]]))
    array([False,  True,  True])
    >>> m.to_image((480, 640)).shape
    (480, 640)
    >>> RingMask.from_dict(m.to_dict()) == m
    True
    """

    center: tuple[float, float]
    inner: float
    outer: float

    def __post_init__(self) -> None:
        try:
            cx, cy = self.center
        except (TypeError, ValueError):
            raise ValueError(f"RingMask.center must be (cx, cy), got {self.center!r}") from None
        center = (_finite_float("center[0]", cx), _finite_float("center[1]", cy))
        inner = _finite_float("inner", self.inner)
        outer = _finite_float("outer", self.outer)
        if inner < 0 or outer < 0:
            raise ValueError(f"RingMask radii must be >= 0, got inner={inner}, outer={outer}")
        if not inner < outer:
            raise ValueError(f"RingMask needs inner < outer, got inner={inner}, outer={outer}")
        # Normalised to plain floats so that equality, hashing and to_dict()
        # do not depend on whether numpy scalars were passed.
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "inner", inner)
        object.__setattr__(self, "outer", outer)

    def contains(self, xy) -> np.ndarray:
        """Which points lie in the ring, boundaries included.

        Parameters
        ----------
        xy : array_like, shape (N, 2)
            Points ``(x, y)``, e.g. ``[kp.pt for kp in keypoints]``.

        Returns
        -------
        numpy.ndarray of bool, shape (N,)
            ``inner <= r <= outer`` with ``r`` the distance to :attr:`center`.

        Examples
        --------
        >>> RingMask((0.0, 0.0), 3.0, 5.0).contains([[3, 0], [0, 5], [3, 4], [0, 5.000001]])
        array([ True,  True,  True, False])
        """
        pts = np.asarray(xy, dtype=np.float64)
        if pts.ndim == 1 and pts.size == 0:
            pts = pts.reshape(0, 2)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"contains() expects points of shape (N, 2), got {pts.shape}")
        dx = pts[:, 0] - self.center[0]
        dy = pts[:, 1] - self.center[1]
        # Squared distances: exact for integer and most pixel-grid inputs, so
        # boundary points are not lost to a rounding in sqrt.
        r2 = dx * dx + dy * dy
        return (r2 >= self.inner * self.inner) & (r2 <= self.outer * self.outer)

    def to_image(self, shape) -> np.ndarray:
        """The ring as a ``uint8`` mask (255 inside, 0 outside).

        Parameters
        ----------
        shape : tuple
            ``(H, W)`` or an image shape ``(H, W, C)``; only ``H, W`` are used.

        Returns
        -------
        numpy.ndarray of uint8, shape (H, W)
            Pixel ``(x, y)`` is 255 exactly when ``contains([[x, y]])``; pass it
            as ``mask=`` to OpenCV detectors.

        Examples
        --------
        >>> import cv2                                        # doctest: +SKIP
        >>> kps = cv2.SIFT_create().detect(gray, m.to_image(gray.shape))  # doctest: +SKIP
        """
        try:
            h, w = int(shape[0]), int(shape[1])
        except (TypeError, IndexError, ValueError):
            raise ValueError(f"to_image() expects a shape (H, W[, C]), got {shape!r}") from None
        if h < 0 or w < 0:
            raise ValueError(f"to_image() expects a non-negative shape, got {shape!r}")
        dy2 = (np.arange(h, dtype=np.float64) - self.center[1]) ** 2
        dx2 = (np.arange(w, dtype=np.float64) - self.center[0]) ** 2
        r2 = dy2[:, None] + dx2[None, :]
        inside = (r2 >= self.inner * self.inner) & (r2 <= self.outer * self.outer)
        return inside.astype(np.uint8) * np.uint8(255)

    def to_dict(self) -> dict:
        """Plain, JSON-serialisable form ``{"center": [cx, cy], "inner": r0, "outer": r1}``.

        Examples
        --------
        >>> RingMask((1.0, 2.0), 0.0, 3.0).to_dict()
        {'center': [1.0, 2.0], 'inner': 0.0, 'outer': 3.0}
        """
        return {"center": [self.center[0], self.center[1]], "inner": self.inner, "outer": self.outer}

    @classmethod
    def from_dict(cls, d) -> "RingMask":
        """Inverse of :meth:`to_dict` (validates the values).

        Examples
        --------
        >>> RingMask.from_dict({"center": [1, 2], "inner": 0, "outer": 3})
        RingMask(center=(1.0, 2.0), inner=0.0, outer=3.0)
        """
        try:
            center, inner, outer = d["center"], d["inner"], d["outer"]
        except (KeyError, TypeError):
            raise ValueError(
                f"RingMask.from_dict expects keys 'center', 'inner', 'outer', got {d!r}"
            ) from None
        try:
            center = tuple(center)
        except TypeError:
            raise ValueError(f"RingMask.center must be (cx, cy), got {center!r}") from None
        return cls(center=center, inner=inner, outer=outer)


# --------------------------------------------------------------------------- #
# estimation

def _as_gray_float(img, i: int) -> np.ndarray:
    if hasattr(img, "image") and not isinstance(img, np.ndarray):
        img = img.image  # a hct.io.Frame
    a = np.asarray(img)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    if a.ndim == 3 and a.shape[2] in (3, 4):
        if a.dtype != np.uint8:
            a = a.astype(np.float32)
        a = cv2.cvtColor(a, cv2.COLOR_BGR2GRAY if a.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if a.ndim != 2 or a.shape[0] < 8 or a.shape[1] < 8:
        raise ValueError(f"image {i}: expected a 2-D grey or BGR image of at least 8x8, got shape {a.shape}")
    if not np.issubdtype(a.dtype, np.number) or np.issubdtype(a.dtype, np.complexfloating):
        raise ValueError(f"image {i}: unsupported dtype {a.dtype}")
    a = a.astype(np.float32)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"image {i}: contains non-finite values")
    return a


def _fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    # Algebraic (Kasa) fit, x^2 + y^2 = 2 a x + 2 b y + c, on centred
    # coordinates for conditioning.
    mx, my = x.mean(), y.mean()
    u, v = x - mx, y - my
    A = np.column_stack([2 * u, 2 * v, np.ones_like(u)])
    sol, *_ = np.linalg.lstsq(A, u * u + v * v, rcond=None)
    a, b, c = sol
    r2 = c + a * a + b * b
    if not np.isfinite(r2) or r2 <= 0:
        raise ValueError("circle fit failed")
    return float(a + mx), float(b + my), float(math.sqrt(r2))


def _robust_circle(x: np.ndarray, y: np.ndarray, min_points: int) -> tuple[float, float, float, int]:
    # Iteratively trimmed fit: reflections of dark objects cut notches into the
    # bright disc and glints stick out of it; both are far from the circle
    # and get dropped, the clean rim keeps the fit.
    keep = np.ones(x.size, bool)
    cx, cy, r = _fit_circle(x, y)
    for _ in range(10):
        res = np.hypot(x - cx, y - cy) - r
        mad = np.median(np.abs(res[keep] - np.median(res[keep])))
        tol = max(1.5, 3.0 * 1.4826 * mad)
        new = np.abs(res) <= tol
        if new.sum() < min_points:
            break
        if np.array_equal(new, keep):
            break
        keep = new
        cx, cy, r = _fit_circle(x[keep], y[keep])
    return cx, cy, r, int(keep.sum())


def _radial_profile(img: np.ndarray, cx: float, cy: float, rmax: float, n_angles: int = 720):
    nr = max(int(math.ceil(rmax)) + 1, 2)
    radii = np.arange(nr, dtype=np.float64)
    theta = np.linspace(0.0, 2.0 * np.pi, n_angles, endpoint=False)
    mx = (cx + np.cos(theta)[:, None] * radii[None, :]).astype(np.float32)
    my = (cy + np.sin(theta)[:, None] * radii[None, :]).astype(np.float32)
    h, w = img.shape
    samples = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    # Rays leaving the image (a clipped mirror) must not vote.
    outside = (mx < 0) | (mx > w - 1) | (my < 0) | (my > h - 1)
    samples = np.where(outside, np.nan, samples.astype(np.float64))
    # The median across angles ignores scene objects that darken only some
    # directions.
    with np.errstate(all="ignore"):
        valid = (~outside).sum(axis=0)
        prof = np.full(nr, np.nan)
        ok = valid > 0
        prof[ok] = np.nanmedian(samples[:, ok], axis=0)
    return radii, prof


def _mirror_component(bright: np.ndarray, threshold: float) -> np.ndarray:
    """Outer contour of the bright component that looks most like the mirror disc."""
    h, w = bright.shape
    n, labels, stats, _ = cv2.connectedComponentsWithStats(bright, connectivity=8)
    min_area = max(50, int(0.002 * h * w))
    best, best_score = None, 0.0
    for lab in range(1, n):
        area = int(stats[lab, cv2.CC_STAT_AREA])
        if area < min_area:
            continue
        x0, y0, bw, bh = (int(v) for v in stats[lab, :4])
        sub = (labels[y0:y0 + bh, x0:x0 + bw] == lab).astype(np.uint8)
        cs, _ = cv2.findContours(sub, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=(x0, y0))
        c = max(cs, key=len)
        hull_area = max(cv2.contourArea(cv2.convexHull(c)), 1.0)
        # area * solidity: the largest region, discounted when it is not
        # disc-like. The housing around a mirror is often as bright and as
        # big, but it is an arc or an annulus, whose hull is mostly empty.
        score = area * (area / hull_area)
        if score > best_score:
            best, best_score = c, score
    if best is None:
        raise ValueError(f"no bright mirror disc above grey level {threshold:.1f}")
    return best


def estimate_ring(
    images,
    *,
    threshold: float | None = None,
    inner: float | None = None,
    margin: float = 0.0,
    blur: float | None = None,
) -> RingMask:
    """Find the mirror's bright disc and its dark centre in one or more frames.

    Method: the per-pixel maximum over the frames (after a light blur) shows the
    mirror bright even where a single frame reflects something dark. It is
    thresholded (Otsu unless ``threshold`` is given) and lightly opened. The
    mirror is the bright connected component with the largest ``area *
    solidity`` (plain area would often pick the lens housing, an arc as bright
    and as big). A robust (iteratively trimmed) least-squares circle through
    the vertices of its convex hull, which bridges the bays cut by dark
    reflections at the rim, then through the contour pixels close to that
    circle, gives the outer circle; points on the image border are left out
    (a rim clipped by the frame is not a rim). The inner radius is where the
    radial intensity profile (median over angles around that centre), walking
    out from the centre, first rises above the threshold and stays above it.

    Parameters
    ----------
    images : array or iterable
        One image (``(H, W)`` grey or ``(H, W, 3)`` BGR) or an iterable of
        images of the same size (``hct.io.Frame`` objects are accepted). A few
        dozen frames spread over a run are plenty.
    threshold : float, optional
        Grey level separating mirror from background; default Otsu.
    inner : float, optional
        Fix the inner radius instead of estimating it (e.g. 0).
    margin : float, default 0
        Pixels to give up on both edges (``outer - margin``, and ``inner +
        margin`` when the inner radius is estimated and not 0): detectors fire
        on the rim and on the camera's edge.
    blur : float, optional
        Gaussian sigma in pixels applied to each frame; default
        ``max(1, min(H, W) / 400)``.

    Returns
    -------
    RingMask

    Raises
    ------
    ValueError
        If no bright disc can be found (e.g. a black or uniform image), the
        images differ in size, or the result is not a valid ring.

    Examples
    --------
    >>> import numpy as np, cv2
    >>> img = np.zeros((480, 640), np.uint8)
    >>> _ = cv2.circle(img, (330, 250), 200, 180, -1)
    >>> _ = cv2.circle(img, (330, 250), 50, 10, -1)
    >>> m = estimate_ring(img)
    >>> [round(v) for v in (*m.center, m.inner, m.outer)]
    [330, 250, 50, 200]
    """
    if isinstance(images, np.ndarray) or hasattr(images, "image"):
        images = [images]
    margin = float(margin)
    if not math.isfinite(margin):
        raise ValueError(f"margin must be finite, got {margin}")
    acc = None
    for i, img in enumerate(images):
        g = _as_gray_float(img, i)
        if acc is None:
            h, w = g.shape
            sigma = float(blur) if blur is not None else max(1.0, min(h, w) / 400.0)
            acc = np.full((h, w), -np.inf, np.float32)
        elif g.shape != acc.shape:
            raise ValueError(f"image {i}: shape {g.shape} differs from the first image's {acc.shape}")
        if sigma > 0:
            g = cv2.GaussianBlur(g, (0, 0), sigma)
        np.maximum(acc, g, out=acc)
    if acc is None:
        raise ValueError("estimate_ring needs at least one image")
    h, w = acc.shape

    lo, hi = float(acc.min()), float(acc.max())
    if hi - lo < 10.0 * (1.0 if hi <= 255 else hi / 255.0):
        raise ValueError(
            f"no bright mirror disc: the image has almost no contrast (grey levels {lo:.0f}..{hi:.0f})"
        )
    if threshold is None:
        # Otsu on an 8-bit rescaling, so that any input depth works.
        scaled = np.clip((acc - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)
        t8, _ = cv2.threshold(scaled, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        threshold = lo + t8 * (hi - lo) / 255.0
    threshold = float(threshold)
    bright = (acc > threshold).astype(np.uint8)

    # A small opening breaks thin bright bridges (cables, housing glints) that
    # would otherwise glue the mirror to other bright regions.
    k = max(3, int(round(min(h, w) / 200)) | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    bright = cv2.morphologyEx(bright, cv2.MORPH_OPEN, kernel)

    blob = _mirror_component(bright, threshold)
    pts = blob[:, 0, :].astype(np.float64)
    edge = 2
    off_border = (
        (pts[:, 0] > edge) & (pts[:, 0] < w - 1 - edge) & (pts[:, 1] > edge) & (pts[:, 1] < h - 1 - edge)
    )
    # Dark reflections that touch the rim cut deep bays into the bright
    # region; its convex hull bridges them, so hull vertices give a first
    # circle that only the (few) glints sticking out can disturb.
    hull = cv2.convexHull(blob)[:, 0, :].astype(np.float64)
    hx, hy = hull[:, 0], hull[:, 1]
    hull_in = (hx > edge) & (hx < w - 1 - edge) & (hy > edge) & (hy < h - 1 - edge)
    if hull_in.sum() < 8 or off_border.sum() < 20:
        raise ValueError(
            "no mirror rim: the bright region has no boundary inside the image "
            "(uniform image, or the mirror fills the frame)"
        )
    cx, cy, outer, _ = _robust_circle(hx[hull_in], hy[hull_in], min_points=6)
    # Then every contour pixel on that circle, for precision.
    pts = pts[off_border]
    near = np.abs(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - outer) <= max(3.0, 0.01 * outer)
    if near.sum() >= 20:
        cx, cy, outer, _ = _robust_circle(pts[near, 0], pts[near, 1], min_points=10)
    # Contour pixels are the outermost bright pixels; the edge itself lies
    # half a pixel further out.
    outer += 0.5

    if inner is None:
        radii, prof = _radial_profile(acc, cx, cy, outer)
        above = np.nan_to_num(prof, nan=-np.inf) > threshold
        inner_r = 0.0
        if not above[0]:
            # First radius after which the profile stays bright for a while,
            # so that a dark ring just outside the blind disc is not mistaken
            # for the mirror; interpolated between samples.
            run = max(3, int(0.05 * outer))
            for j in range(1, above.size):
                if above[j] and not above[j - 1] and above[j:j + run].all():
                    p0, p1 = prof[j - 1], prof[j]
                    frac = (threshold - p0) / (p1 - p0) if np.isfinite(p0) else 1.0
                    inner_r = float(radii[j - 1] + frac)
                    break
            else:
                raise ValueError("could not find where the dark centre ends in the radial profile")
            inner_r += margin
    else:
        inner_r = float(inner)
    outer -= margin
    try:
        return RingMask(center=(cx, cy), inner=max(inner_r, 0.0), outer=outer)
    except ValueError as exc:
        raise ValueError(f"estimated ring is not valid: {exc}") from None


# --------------------------------------------------------------------------- #
# is it a mirror camera?

#: A mirror's blind centre is at least this fraction of its radius (docs/design.md,
#: "code=auto"): a disc without one is a circular fisheye, not a mirror.
MIN_INNER_FRACTION = 0.1
#: Fraction of directions in which the ring must be brighter than the centre and than
#: the outside (measured: 1.00 on every mirror image, at most 0.92 on accidental rings).
MIN_CONSISTENCY = 0.95
#: Grey levels (of 255) by which the ring must be brighter.
_STEP = 10.0


def _max_gray(images) -> np.ndarray:
    acc = None
    for i, img in enumerate(images):
        a = np.asarray(img.image if hasattr(img, "image") and not isinstance(img, np.ndarray) else img)
        g = _as_gray_float(a, i) * (255.0 / 65535.0 if a.dtype == np.uint16 else 1.0)
        acc = g if acc is None else np.maximum(acc, g)
    return acc


def _ring_means(g: np.ndarray, m: RingMask, r0: float, r1: float, theta: np.ndarray) -> np.ndarray:
    """Mean grey per direction between radii r0 and r1 (NaN where no sample is in the image)."""
    h, w = g.shape
    rr = np.linspace(r0, r1, 8)
    x = m.center[0] + np.cos(theta)[:, None] * rr[None, :]
    y = m.center[1] + np.sin(theta)[:, None] * rr[None, :]
    inside = (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)
    v = cv2.remap(g, x.astype(np.float32), y.astype(np.float32), cv2.INTER_LINEAR)
    v = np.where(inside, v, np.nan)
    out = np.full(len(theta), np.nan)
    ok = inside.any(axis=1)
    out[ok] = np.nanmean(v[ok], axis=1)
    return out


def mirror_ring(images) -> RingMask:
    """The mirror ring of a catadioptric camera, or ``ValueError`` saying why there is none.

    Stricter than :func:`estimate_ring`, which finds a "ring" in many ordinary frames:
    the ring's centre must lie in the image, it must have a blind centre (at least
    :data:`MIN_INNER_FRACTION` of its radius: a disc without one is a circular
    fisheye), and in nearly every direction (:data:`MIN_CONSISTENCY`) the ring must
    be brighter than both the centre and the outside, in the maximum over the frames.
    :func:`hct.codes.choose_kind` uses it to pick the polar kind.

    Examples
    --------
    >>> import numpy as np, cv2
    >>> img = np.zeros((480, 640), np.uint8)
    >>> _ = cv2.circle(img, (330, 250), 200, 180, -1)
    >>> _ = cv2.circle(img, (330, 250), 50, 10, -1)
    >>> round(mirror_ring(img).inner)
    50
    >>> _ = cv2.circle(img, (330, 250), 50, 180, -1)        # a bright disc: a fisheye, not a mirror
    >>> mirror_ring(img)
    Traceback (most recent call last):
    ...
    ValueError: no dark centre (inner radius 0 of 200 px)
    """
    if isinstance(images, np.ndarray) or hasattr(images, "image"):
        images = [images]
    images = list(images)
    m = estimate_ring(images)
    g = _max_gray(images)
    h, w = g.shape
    (cx, cy), r0, r1 = m.center, m.inner, m.outer
    if not (0 <= cx <= w - 1 and 0 <= cy <= h - 1):
        raise ValueError(f"the ring's centre ({cx:.0f}, {cy:.0f}) lies outside the {w}x{h} image")
    if r0 < MIN_INNER_FRACTION * r1:
        raise ValueError(f"no dark centre (inner radius {r0:.0f} of {r1:.0f} px)")
    theta = np.linspace(0.0, 2.0 * np.pi, 180, endpoint=False)
    pad = 0.15 * (r1 - r0)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # directions without samples are NaN
        ring = _ring_means(g, m, r0 + pad, r1 - pad, theta)
        centre = _ring_means(g, m, 0.0, 0.8 * r0, theta)
        outside = _ring_means(g, m, 1.05 * r1, 1.25 * r1, theta)
    for what, other in (("centre", centre), ("outside", outside)):
        ok = np.isfinite(ring) & np.isfinite(other)
        if ok.any():
            share = float(np.mean(ring[ok] > other[ok] + _STEP))
            if share < MIN_CONSISTENCY:
                raise ValueError(f"the ring is brighter than its {what} in only {share:.0%} of the directions")
    return m
