"""Hull layers drawn on an image, in the style of the paper's Fig. 1.

Every detected keypoint is a small dark circle; each hull layer is a closed
polyline in its own colour; each hull vertex carries its census bit ``0``/``1``
written just outside the layer; the ring mask of an omnidirectional camera can be
shown as two circles; a legend band under the image lists the bits of every layer.

Only numpy and OpenCV are used. Images are OpenCV BGR ``uint8`` arrays.

Examples
--------
>>> import numpy as np, hct.draw
>>> img = np.full((120, 160, 3), 90, np.uint8)
>>> pts = np.array([[20., 20.], [140., 25.], [130., 100.], [30., 95.], [80., 60.]])
>>> out = hct.draw.draw_hull(img, pts, strength=[5, 1, 4, 2, 3], scale=1, legend=False)
>>> out.shape
(120, 160, 3)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._atomic import write_atomic
from .limits import MAX_DRAW_SIDE

__all__ = [
    "LAYER_COLORS",
    "BitLabel",
    "bit_labels",
    "draw_hull",
    "layer_color",
    "save_png",
]

#: BGR colours of the layers, outermost first; bright so that they read on dark
#: mirror borders as well as on bright walls.
LAYER_COLORS: tuple[tuple[int, int, int], ...] = (
    (40, 40, 255),    # red
    (255, 160, 30),   # blue
    (40, 220, 40),    # green
    (255, 60, 255),   # magenta
    (0, 200, 255),    # orange
    (255, 255, 60),   # cyan
    (160, 60, 200),   # purple
    (60, 255, 200),   # lime
)

# Subpixel precision for cv2 drawing calls (coordinates are multiplied by 2**_SHIFT).
_SHIFT = 4


def layer_color(layer: int) -> tuple[int, int, int]:
    """BGR colour of hull layer ``layer`` (0 = outermost); cycles after 8 layers.

    Examples
    --------
    >>> layer_color(0)
    (40, 40, 255)
    >>> layer_color(8) == layer_color(0)
    True
    """
    return LAYER_COLORS[layer % len(LAYER_COLORS)]


@dataclass(frozen=True)
class BitLabel:
    """One census bit as drawn: which layer, its position in code order, the bit,
    the hull vertex it belongs to and where its text is anchored (both in the
    coordinates of the image the labels were computed for)."""

    layer: int
    position: int
    bit: str
    vertex: tuple[float, float]
    anchor: tuple[float, float]


def _points_of(keypoints) -> np.ndarray:
    if isinstance(keypoints, np.ndarray):
        pts = keypoints
    else:
        kps = list(keypoints)
        if kps and hasattr(kps[0], "pt"):
            pts = np.array([k.pt for k in kps], dtype=np.float64)
        else:
            pts = np.asarray(kps, dtype=np.float64)
    pts = np.asarray(pts, dtype=np.float64)
    if pts.size == 0:
        return np.empty((0, 2))
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"keypoint positions must have shape (N, 2), got {pts.shape}")
    return pts


def _check_code(code, n_points: int) -> None:
    for layer, idx in enumerate(code.indices):
        idx = np.asarray(idx, dtype=np.int64)
        if len(idx) and (idx.min() < 0 or idx.max() >= n_points):
            raise ValueError(
                f"code layer {layer} refers to keypoint {int(idx.max())} but only {n_points} "
                "keypoints were given (was the code computed from these keypoints?)"
            )


def bit_labels(code, keypoints, *, offset: float = 10.0, scale: float = 1.0) -> list[BitLabel]:
    """Where each bit of ``code`` is written: one :class:`BitLabel` per bit.

    Each label sits ``offset`` pixels from its vertex along the line through the
    centroid of the vertex's layer: outside the outermost layer, inside the inner
    layers, so that labels of neighbouring layers do not collide.

    Parameters
    ----------
    code : hct.Code
        Code computed from ``keypoints`` (its ``indices`` point into them).
    keypoints : list of cv2.KeyPoint or array (N, 2)
    offset : float
        Distance from vertex to label anchor, in output pixels.
    scale : float
        Factor from keypoint coordinates to output pixels (pixel centres are kept
        aligned: ``out = (p + 0.5) * scale - 0.5``).

    Returns
    -------
    list of BitLabel
        ``len(result) == code.total_bits``, layer by layer, in code order.

    Examples
    --------
    >>> import numpy as np, hct
    >>> pts = np.array([[0., 0.], [10., 0.], [10., 10.], [0., 10.]])
    >>> code = hct.encode(pts, strength=[1, 2, 3, 4], layers=1)
    >>> [(lb.bit, lb.vertex) for lb in bit_labels(code, pts)]
    [('0', (0.0, 0.0)), ('1', (10.0, 0.0)), ('1', (10.0, 10.0)), ('1', (0.0, 10.0))]
    """
    pts = _points_of(keypoints)
    _check_code(code, len(pts))
    out: list[BitLabel] = []
    for layer, (bits, idx) in enumerate(zip(code.bits, code.indices)):
        idx = np.asarray(idx, dtype=np.int64)
        verts = (pts[idx] + 0.5) * scale - 0.5
        centre = verts.mean(axis=0) if len(verts) else np.zeros(2)
        for p, (bit, v) in enumerate(zip(bits, verts)):
            d = v - centre
            n = math.hypot(d[0], d[1])
            # A vertex at the centroid cannot happen on a proper hull; point up then.
            u = d / n if n > 1e-9 else np.array([0.0, -1.0])
            # The outer layer is labelled outside, inner layers inside, so that the
            # labels of neighbouring layers do not collide between the polylines.
            a = v + u * offset if layer == 0 else v - u * offset
            out.append(BitLabel(layer, p, bit, (float(v[0]), float(v[1])), (float(a[0]), float(a[1]))))
    return out


def _auto_scale(shape) -> int:
    # Small frames (160x120 fisheye, 320x240 Pepper) are upscaled so that the bit
    # text is legible; large ones are drawn at their own size.
    return max(1, math.ceil(480 / max(1, min(shape[0], shape[1]))))


def _fixed(p) -> tuple[int, int]:
    return (int(round(p[0] * (1 << _SHIFT))), int(round(p[1] * (1 << _SHIFT))))


def _text(img, text, org, font_scale, color, thickness, cv2):
    # A dark outline under the coloured text keeps it readable on any background.
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, font_scale, (0, 0, 0), thickness + 2, cv2.LINE_AA)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, font_scale, color, thickness, cv2.LINE_AA)


def _centered_text(img, text, centre, font_scale, color, thickness, cv2):
    (w, h), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, font_scale, thickness)
    org = (int(round(centre[0] - w / 2)), int(round(centre[1] + h / 2)))
    _text(img, text, org, font_scale, color, thickness, cv2)


def _as_bgr(image) -> np.ndarray:
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise TypeError(f"image must be uint8, got dtype {img.dtype}")
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if img.ndim == 3 and img.shape[2] == 1:
        return cv2.cvtColor(img[:, :, 0], cv2.COLOR_GRAY2BGR)
    if img.ndim == 3 and img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    if img.ndim == 3 and img.shape[2] == 3:
        return img.copy()
    raise ValueError(f"image must be (H, W) or (H, W, 3), got shape {img.shape}")


def _draw_mask(img, mask, scale, thickness, cv2):
    colour = (0, 255, 255)
    if hasattr(mask, "center") and hasattr(mask, "outer"):
        c = ((mask.center[0] + 0.5) * scale - 0.5, (mask.center[1] + 0.5) * scale - 0.5)
        for r in (mask.inner, mask.outer):
            if r > 0:
                cv2.circle(img, _fixed(c), int(round(r * scale * (1 << _SHIFT))), colour, thickness, cv2.LINE_AA, _SHIFT)
        return
    m = np.asarray(mask)
    if m.ndim != 2:
        raise ValueError(f"mask must be a RingMask or an (H, W) image, got shape {m.shape}")
    m = (m > 0).astype(np.uint8)
    if scale != 1:
        m = cv2.resize(m, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_NEAREST)
    contours, _ = cv2.findContours(m, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(img, contours, -1, colour, thickness, cv2.LINE_AA)


def _legend(code, n_keypoints, width, font_scale, thickness, cv2) -> np.ndarray:
    """A dark band listing the bits of each layer, wrapped to ``width``."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    (cw, ch), base = cv2.getTextSize("0", font, font_scale, thickness)
    line_h = int(round(ch * 1.9)) + base
    pad = max(6, cw)
    # Rows of (indent in pixels, text, colour).
    rows: list[tuple[int, str, tuple[int, int, int]]] = [
        (0, f"HCT: {n_keypoints} keypoints, {code.num_layers} layer(s), {code.total_bits} bits", (230, 230, 230))
    ]
    if code.num_layers == 0:
        rows.append((0, "no hull layer (fewer than 3 non-collinear keypoints)", (180, 180, 180)))
    for layer, (bits, rank) in enumerate(zip(code.bits, code.ranks)):
        prefix = f"L{layer + 1} ({len(bits)} bits, {rank} ones): "
        (pw, _), _ = cv2.getTextSize(prefix, font, font_scale, thickness)
        per_line = max(8, (width - 2 * pad - pw) // max(cw, 1))
        chunks = [bits[i:i + per_line] for i in range(0, len(bits), per_line)] or [""]
        rows.append((0, prefix + chunks[0], layer_color(layer)))
        # Continuation lines start under the first bit.
        rows.extend((pw, chunk, layer_color(layer)) for chunk in chunks[1:])
    band = np.full((len(rows) * line_h + pad, width, 3), 28, np.uint8)
    for i, (indent, text, colour) in enumerate(rows):
        cv2.putText(band, text, (pad + indent, (i + 1) * line_h - base), font, font_scale, colour, thickness, cv2.LINE_AA)
    return band


def draw_hull(
    image,
    keypoints=None,
    code=None,
    *,
    descriptors=None,
    detector: str | None = None,
    strength="response",
    layers=2,
    max_features: int | None = None,
    mask=None,
    show_mask: bool = True,
    show_keypoints: bool = True,
    legend: bool = True,
    scale: int | str = "auto",
) -> np.ndarray:
    """Draw the hull layers of an image's keypoints with each vertex's census bit.

    Parameters
    ----------
    image : array (H, W) grey or (H, W, 3) BGR, uint8
    keypoints : list of cv2.KeyPoint or array (N, 2), optional
        Detected with :func:`hct.extract` (``detector``, ``mask``, ``max_features``)
        when omitted.
    code : hct.Code, optional
        Computed with :func:`hct.encode` (``layers``, ``strength``, ``descriptors``)
        when omitted. A given code must come from ``keypoints`` (its
        ``indices`` point into them).
    descriptors : array (N, D), optional
        Only for ``strength="norm"`` with given keypoints.
    detector, strength, layers, max_features
        As in :func:`hct.extract` and :func:`hct.encode`; ``detector=None`` is the
        library default.
    mask : hct.mask.RingMask or uint8 (H, W) array, optional
        Restricts detection (when keypoints are detected here) and is drawn as
        yellow circles (or contour) when ``show_mask``.
    show_keypoints : bool
        Mark every keypoint with a small dark circle (the paper's "black circles").
    legend : bool
        Append a band under the image listing each layer's bits.
    scale : int or "auto"
        Integer upscaling of the drawing; ``"auto"`` upscales until the shorter
        side is at least 480 pixels so the bit text stays legible.

    Returns
    -------
    numpy.ndarray, uint8, (H * s + band, W * s, 3) BGR
        ``s`` the scale, ``band`` the legend height (0 without legend).
        Hull vertices with bit 1 are filled dots, with bit 0 hollow rings.

    Examples
    --------
    >>> import cv2, hct.draw                                          # doctest: +SKIP
    >>> img = cv2.imread("example.jpg")                              # doctest: +SKIP
    >>> out = hct.draw.draw_hull(img, detector="orb", layers=2)      # doctest: +SKIP
    >>> hct.draw.save_png(out, "hull.png")                           # doctest: +SKIP
    """
    import cv2

    from . import features
    from .codes import hull as _encode

    base = _as_bgr(image)
    if keypoints is None:
        if code is not None:
            raise ValueError("a code can only be drawn together with the keypoints it was computed from")
        keypoints, descriptors = features.extract(
            base, detector=detector or features.DEFAULT_DETECTOR, mask=mask, max_features=max_features
        )
    pts = _points_of(keypoints)
    if code is None:
        code = _encode.encode(keypoints, descriptors, layers=layers, strength=strength)
    else:
        _check_code(code, len(pts))

    s = _auto_scale(base.shape) if scale == "auto" else int(scale)
    if s < 1:
        raise ValueError(f"scale must be a positive integer or 'auto', got {scale!r}")
    h, w = base.shape[:2]
    if max(h, w) * s > MAX_DRAW_SIDE:
        raise ValueError(f"scale {s} would draw {w * s}x{h * s} pixels, more than {MAX_DRAW_SIDE} on a side")
    img = cv2.resize(base, (w * s, h * s), interpolation=cv2.INTER_LINEAR) if s > 1 else base

    short = min(img.shape[0], img.shape[1])
    line = max(1, int(round(short / 400)))
    radius = max(3.0, short / 160)
    font_scale = max(0.6, short / 950)
    font_thick = max(1, int(round(font_scale * 1.6)))

    if mask is not None and show_mask:
        _draw_mask(img, mask, s, line, cv2)

    spts = (pts + 0.5) * s - 0.5
    if show_keypoints:
        kp_r = int(round(max(2.0, radius * 0.55) * (1 << _SHIFT)))
        for p in spts:
            cv2.circle(img, _fixed(p), kp_r, (255, 255, 255), line + 1, cv2.LINE_AA, _SHIFT)
            cv2.circle(img, _fixed(p), kp_r, (0, 0, 0), line, cv2.LINE_AA, _SHIFT)

    for layer, idx in enumerate(code.indices):
        poly = np.array([_fixed(p) for p in spts[np.asarray(idx, dtype=np.int64)]], np.int32)
        if len(poly):
            colour = layer_color(layer)
            # Black underlay so the coloured line survives on a same-coloured wall.
            cv2.polylines(img, [poly], True, (0, 0, 0), line + 2, cv2.LINE_AA, _SHIFT)
            cv2.polylines(img, [poly], True, colour, line + 1, cv2.LINE_AA, _SHIFT)

    labels = bit_labels(code, pts, offset=radius + font_scale * 14, scale=s)
    r_fixed = int(round(radius * (1 << _SHIFT)))
    for lb in labels:
        colour = layer_color(lb.layer)
        centre = _fixed(lb.vertex)
        cv2.circle(img, centre, r_fixed, (0, 0, 0), line + 2, cv2.LINE_AA, _SHIFT)
        if lb.bit == "1":
            cv2.circle(img, centre, r_fixed, colour, -1, cv2.LINE_AA, _SHIFT)
        else:
            cv2.circle(img, centre, r_fixed, colour, line + 1, cv2.LINE_AA, _SHIFT)
        _centered_text(img, lb.bit, lb.anchor, font_scale, colour, font_thick, cv2)

    if legend:
        band = _legend(code, len(pts), img.shape[1], font_scale, font_thick, cv2)
        img = np.vstack([img, band])
    return np.ascontiguousarray(img)


def save_png(image, path) -> int:
    """Save a BGR (or grey) ``uint8`` image as PNG, atomically. Returns the byte count.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "a.png")
    >>> save_png(np.zeros((4, 4, 3), np.uint8), p) > 0
    True
    >>> open(p, "rb").read(8)
    b'\\x89PNG\\r\\n\\x1a\\n'
    """
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or img.size == 0:
        raise ValueError(f"save_png needs a non-empty uint8 image, got dtype {img.dtype}, shape {img.shape}")
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise ValueError(f"could not encode an image of shape {img.shape} as PNG")
    return write_atomic(path, buf.tobytes())
