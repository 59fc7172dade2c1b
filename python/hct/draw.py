"""Codes drawn on an image: hull layers in the style of the paper's Fig. 1
(:func:`draw_hull`), and the cells of the census kinds (:func:`draw_cells`).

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
    "draw_cells",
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


#: Colour of census cell boundaries (BGR cyan) and of sector / column 0 (orange).
_CELL_COLOUR = (255, 255, 0)
_FIRST_COLOUR = (0, 140, 255)


def _upscaled(base, scale, cv2):
    s = _auto_scale(base.shape) if scale == "auto" else scale
    if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 1:
        raise ValueError(f"scale must be a positive integer or 'auto', got {scale!r}")
    s = int(s)
    h, w = base.shape[:2]
    if max(h, w) * s > MAX_DRAW_SIDE:
        raise ValueError(f"scale {s} would draw {w * s}x{h * s} pixels, more than {MAX_DRAW_SIDE} on a side")
    return (cv2.resize(base, (w * s, h * s), interpolation=cv2.INTER_LINEAR) if s > 1 else base), s


def _bit_raster(code, cols: int) -> tuple[np.ndarray, list[int]]:
    """The code's bits as a 0/1 array: each bit row wrapped at ``cols`` bits (a polar
    or panorama row is exactly ``cols`` long; the grid kind's single row wraps into
    one raster row per cell row and channel). Also the raster row each bit row starts on."""
    rows: list[np.ndarray] = []
    starts: list[int] = []
    for bits in code.bits:
        starts.append(len(rows))
        v = np.frombuffer(bits.encode("ascii"), np.uint8) == ord("1")
        for i in range(0, max(1, len(v)), cols):
            chunk = np.zeros(cols, bool)
            part = v[i:i + cols]
            chunk[:len(part)] = part
            rows.append(chunk)
    return (np.array(rows, np.uint8) if rows else np.zeros((0, cols), np.uint8)), starts


def _cells_legend(code, title: str, width: int, font_scale, thickness, cv2) -> np.ndarray:
    """A dark band: one text line, then the bits as a black (0) / white (1) raster,
    one raster row per bit row (wrapped at the cell columns), bit rows separated by
    a gray line."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    cols = int(code.params["cols"])
    raster, starts = _bit_raster(code, cols)
    (cw, ch), base = cv2.getTextSize("0", font, font_scale, thickness)
    line_h = int(round(ch * 1.9)) + base
    pad = max(6, cw)
    px = int(max(1, min(16, (width - 2 * pad) // max(cols, 1))))
    n = raster.shape[0]
    # Room for one separator pixel row above every bit row but the first.
    gap = 1 if px >= 3 else 0
    grid_h = n * px + gap * max(0, len(starts) - 1)
    band = np.full((line_h + pad + grid_h + 2 + pad, width, 3), 28, np.uint8)
    cv2.putText(band, title, (pad, line_h - base), font, font_scale, (230, 230, 230), thickness, cv2.LINE_AA)
    y = line_h + pad // 2 + 1
    x0 = max(pad, (width - cols * px) // 2)
    # A gray frame around the raster, so that a row of zeros is visible on the band.
    cv2.rectangle(band, (x0 - 1, y - 1), (x0 + cols * px, y + grid_h), (110, 110, 110), 1)
    start_set = set(starts[1:])
    for r in range(n):
        if r in start_set and gap:
            band[y:y + gap, x0:x0 + cols * px] = 110
            y += gap
        row = np.repeat(raster[r] * 255, px).astype(np.uint8)
        band[y:y + px, x0:x0 + cols * px] = row[None, :, None]
        y += px
    return band


def draw_cells(image, code, *, ring=None, field=None, legend: bool = True, scale: int | str = "auto") -> np.ndarray:
    """Draw the cells of a census code on its image, and its bits in a legend band.

    Parameters
    ----------
    image : array (H, W) grey or (H, W, 3) BGR, uint8
        The image the code was computed from.
    code : hct.Code
        A ``polar``, ``panorama`` or ``grid`` code (its ``params`` give the cells).
    ring : hct.RingMask
        ``polar`` only, required: the ring the code was computed with. The band
        circles and the sector rays are drawn (sector 0, from the +x axis, in orange).
    field : (x0, y0, x1, y1), optional
        ``panorama`` and ``grid``: the pixels the cells cover (default: the whole
        image). The cell rectangles are drawn (column 0's left edge in orange).
    legend : bool
        Append a band with the kind, cells and bit count, and the bits as a black (0)
        / white (1) raster, one row per bit row.
    scale : int or "auto"
        As in :func:`draw_hull`.

    Returns
    -------
    numpy.ndarray, uint8, (H * s + band, W * s, 3) BGR

    Examples
    --------
    >>> import numpy as np, hct, hct.draw
    >>> img = np.random.default_rng(0).integers(0, 255, (60, 80), dtype=np.uint8)
    >>> c = hct.encode_image(img, kind="grid", cols=8, rows=4)
    >>> hct.draw.draw_cells(img, c, scale=2, legend=False).shape
    (120, 160, 3)
    """
    import cv2

    kind = getattr(code, "kind", None)
    if kind not in ("polar", "panorama", "grid"):
        raise ValueError(f"draw_cells draws the census kinds (polar, panorama, grid), got a {kind!r} code"
                         + ("; use draw_hull" if kind == "hull" else ""))
    params = code.params
    cols, rows = int(params["cols"]), int(params["rows"])
    base = _as_bgr(image)
    h, w = base.shape[:2]
    if kind == "polar":
        if field is not None:
            raise ValueError("field is for the panorama and grid kinds; a polar code takes ring=")
        if not (hasattr(ring, "center") and hasattr(ring, "inner") and hasattr(ring, "outer")):
            raise ValueError("a polar code is drawn with the ring it was computed with (ring=hct.RingMask(...))")
    else:
        if ring is not None:
            raise ValueError(f"ring is for the polar kind; a {kind} code takes field=")
        if field is None:
            field = (0, 0, w, h)
        try:
            fx0, fy0, fx1, fy1 = (int(v) for v in field)
        except (TypeError, ValueError):
            raise ValueError(f"field must be (x0, y0, x1, y1) in pixels, got {field!r}") from None
        if not (0 <= fx0 < fx1 <= w and 0 <= fy0 < fy1 <= h):
            raise ValueError(f"field {field!r} is empty or outside the {w}x{h} image")

    img, s = _upscaled(base, scale, cv2)
    short = min(img.shape[0], img.shape[1])
    line = max(1, int(round(short / 500)))
    font_scale = max(0.5, short / 1100)
    font_thick = max(1, int(round(font_scale * 1.6)))
    one = 1 << _SHIFT

    def px(x, y):  # image pixel-centre coordinates -> fixed-point output coordinates
        return _fixed(((x + 0.5) * s - 0.5, (y + 0.5) * s - 0.5))

    if kind == "polar":
        (cx, cy), r0, r1 = ring.center, float(ring.inner), float(ring.outer)
        c = px(cx, cy)
        band_w = (r1 - r0) / rows
        for b in range(rows + 1):
            r = r0 + b * band_w
            if r > 0:
                cv2.circle(img, c, int(round(r * s * one)), (0, 0, 0), line + 2, cv2.LINE_AA, _SHIFT)
                cv2.circle(img, c, int(round(r * s * one)), _CELL_COLOUR, line, cv2.LINE_AA, _SHIFT)
        for k in range(cols):
            t = 2 * math.pi * k / cols
            a = px(cx + r0 * math.cos(t), cy + r0 * math.sin(t))
            e = px(cx + r1 * math.cos(t), cy + r1 * math.sin(t))
            colour = _FIRST_COLOUR if k == 0 else _CELL_COLOUR
            cv2.line(img, a, e, colour, line + (1 if k == 0 else 0), cv2.LINE_AA, _SHIFT)
        title = (f"polar code: {cols} sectors x {rows} bands, {params['stat']}, "
                 f"{len(code.bits)} bit rows, {code.total_bits} bits")
    else:
        fw, fh = fx1 - fx0, fy1 - fy0
        # Column c starts at the first pixel x with (x - x0) * cols // fw == c; its
        # edge is half a pixel before that pixel's centre (likewise for rows).
        xs = [fx0 + -(-c * fw // cols) for c in range(cols)] + [fx1]
        ys = [fy0 + -(-r * fh // rows) for r in range(rows)] + [fy1]
        top, bottom = _fixed((0, ys[0] * s - 0.5)), _fixed((0, ys[-1] * s - 0.5))
        left, right = _fixed((xs[0] * s - 0.5, 0)), _fixed((xs[-1] * s - 0.5, 0))
        for y in ys:
            yy = _fixed((0, y * s - 0.5))[1]
            cv2.line(img, (left[0], yy), (right[0], yy), _CELL_COLOUR, line, cv2.LINE_AA, _SHIFT)
        for i, x in enumerate(xs):
            xx = _fixed((x * s - 0.5, 0))[0]
            colour = _FIRST_COLOUR if i == 0 else _CELL_COLOUR
            cv2.line(img, (xx, top[1]), (xx, bottom[1]), colour, line + (1 if i == 0 else 0), cv2.LINE_AA, _SHIFT)
        what = "sectors x" if kind == "panorama" else "columns x"
        unit = "bands" if kind == "panorama" else "rows"
        title = (f"{kind} code: {cols} {what} {rows} {unit}, {params['stat']}, "
                 f"{len(code.bits)} bit row(s), {code.total_bits} bits")

    if legend:
        band = _cells_legend(code, title, img.shape[1], font_scale, font_thick, cv2)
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
