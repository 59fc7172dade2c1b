"""Procedural textures of a floor plan, packed into one atlas image.

Everything the renderer can see (every wall face, the floor, the ceiling) is a
region of a single BGR image, so one ``cv2.remap`` per frame looks up all of it.
Textures are drawn with high-contrast corners (posters, tiles, book spines,
door frames) because the demo has to give feature detectors something to find.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .floorplan import FloorPlan, RoomStyle, Segment

__all__ = ["Atlas", "build_atlas"]

PAD = 3  # pixels of replicated border around each region, for bilinear lookups


@dataclass(frozen=True, eq=False)
class Atlas:
    """Texture atlas of a plan.

    ``seg_u0[i]``, ``seg_v0[i]`` are the atlas pixel coordinates of metre
    ``(0, wall_height)`` of segment ``i`` (distance 0 along it, at the top);
    texel coordinates grow by ``ppm`` per metre along the segment and downwards.
    The floor (ceiling) map's pixel ``(floor_u0, floor_v0)`` (``ceil_*``) is plan
    point ``(x_min, y_max)``, growing by ``floor_ppm`` per metre east / south.
    """

    image: np.ndarray
    ppm: float
    seg_u0: np.ndarray
    seg_v0: np.ndarray
    floor_ppm: float
    origin: tuple[float, float]  # (x_min, y_max) of the floor and ceiling maps
    floor_u0: float
    floor_v0: float
    ceil_u0: float
    ceil_v0: float


# -- small drawing helpers ----------------------------------------------------

def _smooth_noise(rng, shape, cell, amp):
    """Band-limited noise: random values on a coarse grid, upsampled."""
    h, w = shape
    gh, gw = max(2, int(np.ceil(h / cell)) + 1), max(2, int(np.ceil(w / cell)) + 1)
    g = rng.standard_normal((gh, gw)).astype(np.float32)
    return cv2.resize(g, (w, h), interpolation=cv2.INTER_CUBIC) * amp


def _shade(colour, f):
    return tuple(int(np.clip(c * f, 0, 255)) for c in colour)


def _rand_colour(rng, sat=(0.4, 0.9), val=(0.3, 0.95)):
    hsv = np.array([[[rng.uniform(0, 180), rng.uniform(*sat) * 255, rng.uniform(*val) * 255]]], np.uint8)
    return tuple(int(c) for c in cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0])


def _fill(img, colour, rng, noise_amp=6.0, cell=40):
    img[:] = np.array(colour, np.float32)
    n = _smooth_noise(rng, img.shape[:2], cell, noise_amp)
    img += n[..., None]


class _Wall:
    """Drawing surface of one face, in metres: ``u`` along, ``z`` up."""

    def __init__(self, img, ppm, height):
        self.img, self.ppm, self.height = img, ppm, height

    def px(self, u, z):
        return int(round(u * self.ppm)), int(round((self.height - z) * self.ppm))

    def rect(self, u0, z0, u1, z1, colour, thickness=-1):
        cv2.rectangle(self.img, self.px(u0, z1), self.px(u1, z0), colour, thickness, cv2.LINE_AA)

    def line(self, u0, z0, u1, z1, colour, thickness=2):
        cv2.line(self.img, self.px(u0, z0), self.px(u1, z1), colour, thickness, cv2.LINE_AA)

    def circle(self, u, z, r, colour, thickness=-1):
        cv2.circle(self.img, self.px(u, z), max(1, int(round(r * self.ppm))), colour, thickness, cv2.LINE_AA)


def _pattern(w: _Wall, style: RoomStyle, rng, length):
    base, acc = style.wall_colour, style.accent_colour
    H = w.height
    if style.wall_pattern == "wainscot":
        top = 1.0
        w.rect(0, 0, length, top, _shade(acc, 1.3))
        w.line(0, top, length, top, _shade(acc, 0.6), 3)
        step = float(rng.uniform(0.45, 0.7))
        u = step / 2
        while u < length:
            w.rect(u - step / 2 + 0.05, 0.15, u + step / 2 - 0.05, top - 0.1, _shade(acc, 1.05), 2)
            u += step
    elif style.wall_pattern == "stripes":
        u, k = 0.0, 0
        widths = rng.uniform(0.06, 0.25, size=8)
        while u < length:
            wd = float(widths[k % len(widths)])
            if k % 2:
                w.rect(u, 0, u + wd, H, _shade(acc, 1.4))
            u += wd
            k += 1
    elif style.wall_pattern == "tiles":
        s = float(rng.uniform(0.25, 0.35))
        top = s * int(1.6 / s)
        grout = _shade(base, 0.7)
        for i in range(int(length / s) + 1):
            for j in range(int(top / s)):
                if rng.random() < 0.07:
                    w.rect(i * s, j * s, (i + 1) * s, (j + 1) * s, _shade(acc, 1.2))
        for i in range(int(length / s) + 1):
            w.line(i * s, 0, i * s, top, grout, 2)
        for j in range(int(top / s) + 1):
            w.line(0, j * s, length, j * s, grout, 2)
    elif style.wall_pattern == "brick":
        bh, bw = 0.12, 0.36
        mortar = _shade(base, 0.72)
        for j in range(int(H / bh) + 1):
            off = (j % 2) * bw / 2
            w.line(0, j * bh, length, j * bh, mortar, 2)
            for i in range(int(length / bw) + 2):
                u = i * bw - off
                w.line(u, j * bh, u, (j + 1) * bh, mortar, 2)
                if rng.random() < 0.05:
                    w.rect(u + 0.01, j * bh + 0.01, u + bw - 0.01, (j + 1) * bh - 0.01, _shade(base, 0.8))
    elif style.wall_pattern == "blobs":
        n = _smooth_noise(rng, w.img.shape[:2], 0.3 * w.ppm, 1.0)
        mask = (n > 0.6)[..., None]
        w.img[:] = np.where(mask, np.array(_shade(acc, 1.3), np.float32), w.img)
    elif style.wall_pattern == "grid":
        s = float(rng.uniform(0.18, 0.3))
        col = _shade(acc, 1.2)
        for i in range(int(length / s) + 2):
            for j in range(int(H / s) + 1):
                u, z = i * s + (j % 2) * s / 2, j * s
                pts = np.array([w.px(u, z + s / 4), w.px(u + s / 5, z), w.px(u, z - s / 4), w.px(u - s / 5, z)],
                               np.int32)
                cv2.fillConvexPoly(w.img, pts, col, cv2.LINE_AA)


def _poster(w: _Wall, rng, u0, z0, pw, ph):
    bg = _rand_colour(rng, sat=(0.0, 0.5), val=(0.75, 1.0))
    w.rect(u0, z0, u0 + pw, z0 + ph, bg)
    for _ in range(int(rng.integers(2, 6))):
        kind = rng.random()
        c = _rand_colour(rng)
        a = float(rng.uniform(0, pw * 0.7))
        b = float(rng.uniform(0, ph * 0.7))
        if kind < 0.4:
            w.rect(u0 + a, z0 + b, u0 + a + rng.uniform(0.05, pw - a), z0 + b + rng.uniform(0.04, ph - b), c)
        elif kind < 0.65:
            w.circle(u0 + a + 0.05, z0 + b + 0.05, float(rng.uniform(0.03, 0.12)), c)
        else:
            # Lines of "text".
            for r in range(int(rng.integers(2, 5))):
                zz = z0 + b + r * 0.04
                if zz + 0.02 < z0 + ph:
                    w.rect(u0 + a, zz, u0 + a + rng.uniform(0.05, pw - a), zz + 0.02, _shade(c, 0.4))
    w.rect(u0, z0, u0 + pw, z0 + ph, (30, 30, 30), 2)


def _whiteboard(w: _Wall, rng, u0, z0, bw, bh):
    w.rect(u0, z0, u0 + bw, z0 + bh, (245, 245, 245))
    for _ in range(int(rng.integers(3, 7))):
        c = [(200, 40, 30), (30, 30, 200), (40, 140, 40), (20, 20, 20)][int(rng.integers(0, 4))]
        pts = np.stack([rng.uniform(u0 + 0.1, u0 + bw - 0.1, 5), rng.uniform(z0 + 0.1, z0 + bh - 0.1, 5)], 1)
        px = np.array([w.px(a, b) for a, b in pts], np.int32)
        cv2.polylines(w.img, [px], False, c, 2, cv2.LINE_AA)
    w.rect(u0, z0, u0 + bw, z0 + bh, (150, 150, 150), 3)


def _window(w: _Wall, rng, u0, z0, ww, wh):
    sky = _smooth_noise(rng, (int(wh * w.ppm) + 1, int(ww * w.ppm) + 1), 30, 12)
    x0, y1 = w.px(u0, z0)
    x1, y0 = w.px(u0 + ww, z0 + wh)
    region = w.img[max(0, y0):y1, max(0, x0):x1]
    sh = region.shape[:2]
    region[:] = np.array((235, 215, 190), np.float32) + sky[: sh[0], : sh[1], None]
    frame = (225, 225, 225)
    w.rect(u0, z0, u0 + ww, z0 + wh, frame, 5)
    w.line(u0 + ww / 2, z0, u0 + ww / 2, z0 + wh, frame, 4)
    w.line(u0, z0 + wh * 0.6, u0 + ww, z0 + wh * 0.6, frame, 4)
    # Radiator below the window.
    w.rect(u0 + 0.1, 0.15, u0 + ww - 0.1, 0.65, (215, 215, 215))
    for k in range(int((ww - 0.2) / 0.06)):
        uu = u0 + 0.1 + k * 0.06
        w.line(uu, 0.17, uu, 0.63, (150, 150, 150), 1)


def _closed_door(w: _Wall, rng, u0, height):
    leaf = _rand_colour(rng, sat=(0.2, 0.6), val=(0.3, 0.6))
    w.rect(u0 - 0.06, 0, u0 + 0.96, height + 0.06, (235, 235, 235))
    w.rect(u0, 0, u0 + 0.9, height, leaf)
    w.rect(u0 + 0.1, 0.2, u0 + 0.8, height - 0.2, _shade(leaf, 0.8), 2)
    w.rect(u0 + 0.72, 0.95, u0 + 0.84, 1.0, (40, 40, 40))
    w.rect(u0 + 0.25, 1.55, u0 + 0.65, 1.7, (240, 240, 240))
    w.rect(u0 + 0.28, 1.6, u0 + 0.55, 1.64, (30, 30, 30))


def _door_frame(w: _Wall, u, sign, height, colour):
    # ``sign`` points from the gap into the wall.
    a, b = (u, u + 0.07 * sign)
    w.rect(min(a, b), 0, max(a, b), height, colour)
    w.line(b, 0, b, height, _shade(colour, 0.5), 2)


def _place(rng, length, width, used, margin=0.1, tries=8):
    """Random free interval of ``width`` along a wall, or ``None``."""
    if length - 2 * margin < width:
        return None
    for _ in range(tries):
        u = float(rng.uniform(margin, length - margin - width))
        if all(u + width + margin <= a or u >= b + margin for a, b in used):
            used.append((u, u + width))
            return u
    return None


def _wall_texture(plan: FloorPlan, seg: Segment, idx: int, ppm: float) -> np.ndarray:
    rng = np.random.default_rng([plan.seed, 1, idx])
    H = plan.wall_height
    length = seg.length
    img = np.zeros((int(round(H * ppm)), max(2, int(np.ceil(length * ppm))), 3), np.float32)
    w = _Wall(img, ppm, H)
    style = plan.styles[seg.room]
    frame_col = (240, 240, 240) if seg.room % 2 == 0 else (60, 90, 120)

    if seg.kind in ("shelf", "cabinet"):
        body = _shade(_rand_colour(rng, sat=(0.1, 0.5), val=(0.45, 0.85)), 1.0)
        _fill(img, body, rng, 4)
        top = seg.z1
        if seg.kind == "shelf":
            board = 0.35
            z = 0.05
            while z + 0.25 < top:
                u = 0.04
                while u < length - 0.08:
                    bw = float(rng.uniform(0.025, 0.07))
                    bh = float(rng.uniform(0.17, 0.29))
                    if rng.random() < 0.85:
                        w.rect(u, z + 0.02, min(u + bw, length - 0.04), z + bh, _rand_colour(rng))
                    u += bw + 0.004
                w.rect(0, z - 0.02, length, z + 0.02, _shade(body, 0.6))
                z += board
            w.rect(0, 0, 0.04, top, _shade(body, 0.7))
            w.rect(length - 0.04, 0, length, top, _shade(body, 0.7))
        else:
            nd = max(1, int(round(length / 0.45)))
            dw = length / nd
            for k in range(nd):
                w.rect(k * dw + 0.01, 0.05, (k + 1) * dw - 0.01, top - 0.05, _shade(body, 0.7), 2)
                hu = k * dw + (0.08 if k % 2 else dw - 0.08)
                w.rect(hu - 0.012, top * 0.5 - 0.08, hu + 0.012, top * 0.5 + 0.08, (50, 50, 50))
            w.line(0, top * 0.62, length, top * 0.62, _shade(body, 0.55), 2)
        w.rect(0, top - 0.03, length, top, _shade(body, 0.5))
        img[: max(0, w.px(0, top)[1] - 1)] = np.array(_shade(body, 0.5), np.float32)
        return _finish(img, seg)

    if seg.kind == "lintel":
        _fill(img, plan.styles[0].wall_colour, rng, 3)
        w.rect(-0.1, plan.door_height, length + 0.1, plan.door_height + 0.07, frame_col)
        w.line(0, plan.door_height + 0.07, length, plan.door_height + 0.07, _shade(frame_col, 0.5), 2)
        return _finish(img, seg)

    _fill(img, style.wall_colour, rng)
    _pattern(w, style, rng, length)
    used: list[tuple[float, float]] = []
    if seg.door_start:
        used.append((-1.0, 0.1))
    if seg.door_end:
        used.append((length - 0.1, length + 1.0))

    if seg.room == 0:
        # Corridor: closed doors to rooms that are not part of the plan.
        for _ in range(int(length / 4.0)):
            u = _place(rng, length, 1.1, used, margin=0.3)
            if u is not None:
                _closed_door(w, rng, u + 0.1, plan.door_height)
    elif seg.exterior:
        for _ in range(int(rng.integers(1, 3))):
            ww = float(rng.uniform(0.8, 1.3))
            u = _place(rng, length, ww, used, margin=0.3)
            if u is not None:
                _window(w, rng, u, 0.95, ww, 1.2)
    name = plan.rooms[seg.room]
    if name.startswith(("office", "meeting", "lab")) and rng.random() < 0.6:
        bw = float(rng.uniform(1.0, 1.8))
        u = _place(rng, length, bw, used, margin=0.3)
        if u is not None:
            _whiteboard(w, rng, u, 0.95, bw, 1.0)
    for _ in range(int(rng.poisson(length * style.posters)) + (1 if length > 1.5 else 0)):
        pw, ph = float(rng.uniform(0.35, 0.8)), float(rng.uniform(0.45, 0.9))
        u = _place(rng, length, pw, used)
        if u is not None:
            _poster(w, rng, u, float(rng.uniform(1.0, 1.35)), pw, ph)
    # Light switch / socket: small, sharp, everywhere.
    for _ in range(int(length / 2.0) + 1):
        u = _place(rng, length, 0.1, used)
        if u is not None:
            z = 1.05 if rng.random() < 0.5 else 0.3
            w.rect(u, z, u + 0.08, z + 0.08, (235, 235, 235))
            w.rect(u + 0.025, z + 0.025, u + 0.055, z + 0.055, (90, 90, 90))
    w.rect(0, 0, length, 0.08, _shade(style.accent_colour, 0.5))  # skirting board
    w.rect(0, H - 0.04, length, H, _shade(style.wall_colour, 0.8))  # cornice
    if seg.door_start:
        _door_frame(w, 0.0, 1, plan.door_height, frame_col)
    if seg.door_end:
        _door_frame(w, length, -1, plan.door_height, frame_col)
    return _finish(img, seg)


def _finish(img, seg: Segment):
    # Faces turned towards a notional window side are a bit brighter, so that
    # corners between walls show up as edges.
    if seg.normal is not None:
        f = 0.9 + 0.1 * (0.6 * seg.normal[0] + 0.8 * seg.normal[1])
        img *= f
    return np.clip(img, 0, 255).astype(np.uint8)


def _floor_map(plan: FloorPlan, fppm: float, origin, shape, ceiling: bool) -> np.ndarray:
    x_min, y_max = origin
    img = np.zeros(shape + (3,), np.float32)

    def px(x, y):
        return int(round((x - x_min) * fppm)), int(round((y_max - y) * fppm))

    for i, (x0, y0, x1, y1) in enumerate(plan.regions):
        rng = np.random.default_rng([plan.seed, 2 if not ceiling else 3, i])
        style = plan.styles[i]
        c0, r0 = px(x0, y1)
        c1, r1 = px(x1, y0)
        sub = img[r0:r1 + 1, c0:c1 + 1]
        hh, ww = sub.shape[:2]
        if ceiling:
            _fill(sub, (228, 230, 232), rng, 3)
            s = 0.6
            for k in range(int((x1 - x0) / s) + 1):
                cv2.line(sub, (int(k * s * fppm), 0), (int(k * s * fppm), hh), (200, 200, 200), 1)
            for k in range(int((y1 - y0) / s) + 1):
                cv2.line(sub, (0, int(k * s * fppm)), (ww, int(k * s * fppm)), (200, 200, 200), 1)
            if i == 0:
                lamps = [(x, (y0 + y1) / 2) for x in np.arange(x0 + 1.5, x1 - 0.5, 2.8)]
            else:
                nx, ny = (2 if x1 - x0 > 4.2 else 1), (2 if y1 - y0 > 4.2 else 1)
                lamps = [(x0 + (x1 - x0) * (a + 0.5) / nx, y0 + (y1 - y0) * (b + 0.5) / ny)
                         for a in range(nx) for b in range(ny)]
            horizontal = bool(rng.random() < 0.5) or i == 0
            for lx, ly in lamps:
                hw, hh2 = (0.6, 0.15) if horizontal else (0.15, 0.6)
                p0, p1 = px(lx - hw, ly + hh2), px(lx + hw, ly - hh2)
                cv2.rectangle(img, p0, p1, (255, 255, 255), -1)
                cv2.rectangle(img, p0, p1, (120, 120, 120), 2)
            continue
        base = np.array(style.floor_colour, np.float32)
        pat = style.floor_pattern
        if pat == "tiles":
            s = 0.6 if i == 0 else float(rng.uniform(0.3, 0.5))
            ts = int(round(s * fppm))
            ny, nx = hh // ts + 1, ww // ts + 1
            shade = 1.0 + rng.normal(0, 0.06, (ny, nx)).astype(np.float32)
            if i == 0:
                shade[::3, ::4] *= 0.55  # dark inlay tiles along the corridor
            big = np.kron(shade, np.ones((ts, ts), np.float32))[:hh, :ww]
            sub[:] = base * big[..., None]
            sub[::ts] = base * 0.55
            sub[:, ::ts] = base * 0.55
        elif pat == "planks":
            pw = int(round(0.16 * fppm))
            sub[:] = base
            for r in range(0, hh, pw):
                c = int(rng.integers(0, int(1.2 * fppm)))
                while c < ww:
                    ln = int(rng.uniform(0.8, 1.6) * fppm)
                    sub[r:r + pw, c:c + ln] = base * float(rng.uniform(0.8, 1.15))
                    sub[r:r + pw, c:c + 1] = base * 0.5
                    c += ln
                sub[r:r + 1] = base * 0.55
        elif pat == "carpet":
            s = int(round(0.5 * fppm))
            yy, xx = np.mgrid[0:hh, 0:ww]
            alt = (((yy // s) + (xx // s)) % 2).astype(np.float32)
            sub[:] = base * (0.9 + 0.14 * alt)[..., None]
            sub += _smooth_noise(rng, (hh, ww), 10, 4.0)[..., None]
        else:  # checker
            s = int(round(0.5 * fppm))
            yy, xx = np.mgrid[0:hh, 0:ww]
            alt = (((yy // s) + (xx // s)) % 2).astype(np.float32)
            sub[:] = base * (0.45 + 0.8 * alt)[..., None]
        if i > 0 and rng.random() < 0.7:
            # A rug: large, bordered, in the room's accent colour.
            rx, ry = float(rng.uniform(1.2, 2.2)), float(rng.uniform(1.0, 1.8))
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            acc = style.accent_colour
            cv2.rectangle(img, px(cx - rx / 2, cy + ry / 2), px(cx + rx / 2, cy - ry / 2), _shade(acc, 1.3), -1)
            cv2.rectangle(img, px(cx - rx / 2 + 0.12, cy + ry / 2 - 0.12), px(cx + rx / 2 - 0.12, cy - ry / 2 + 0.12),
                          _shade(acc, 0.7), 3)
            for k in range(int(rng.integers(2, 5))):
                q = float(rng.uniform(-0.3, 0.3))
                cv2.circle(img, px(cx + q * rx, cy + q * ry * (-1) ** k), int(0.12 * fppm), _shade(acc, 1.8), -1)
    return np.clip(img, 0, 255).astype(np.uint8)


def build_atlas(plan: FloorPlan, *, ppm: float = 80.0, floor_ppm: float = 40.0, width: int = 4096) -> Atlas:
    """Draw every face, the floor and the ceiling of ``plan`` into one image.

    Deterministic: the drawing uses random generators seeded from ``plan.seed``.
    """
    tex = [_wall_texture(plan, s, i, ppm) for i, s in enumerate(plan.segments)]
    x0, y0, x1, y1 = plan.bounds
    margin = 0.5
    origin = (x0 - margin, y1 + margin)
    fshape = (int(np.ceil((y1 - y0 + 2 * margin) * floor_ppm)) + 1,
              int(np.ceil((x1 - x0 + 2 * margin) * floor_ppm)) + 1)
    width = max(width, fshape[1] + 2 * PAD)

    # Greedy row packing of the wall strips.
    sh = tex[0].shape[0] + 2 * PAD
    u0, v0 = np.zeros(len(tex)), np.zeros(len(tex))
    cu, row = 0, 0
    for i, t in enumerate(tex):
        tw = t.shape[1] + 2 * PAD
        if cu + tw > width:
            cu, row = 0, row + 1
        u0[i], v0[i] = cu + PAD, row * sh + PAD
        cu += tw
    walls_h = (row + 1) * sh
    fh = fshape[0] + 2 * PAD
    atlas = np.zeros((walls_h + 2 * fh, width, 3), np.uint8)
    for i, t in enumerate(tex):
        u, v = int(u0[i]), int(v0[i])
        atlas[v - PAD:v + t.shape[0] + PAD, u - PAD:u + t.shape[1] + PAD] = cv2.copyMakeBorder(
            t, PAD, PAD, PAD, PAD, cv2.BORDER_REPLICATE)
    floor = _floor_map(plan, floor_ppm, origin, fshape, ceiling=False)
    ceil = _floor_map(plan, floor_ppm, origin, fshape, ceiling=True)
    fv, cv_ = walls_h + PAD, walls_h + fh + PAD
    atlas[fv - PAD:fv + fshape[0] + PAD, :fshape[1] + 2 * PAD] = cv2.copyMakeBorder(
        floor, PAD, PAD, PAD, PAD, cv2.BORDER_REPLICATE)
    atlas[cv_ - PAD:cv_ + fshape[0] + PAD, :fshape[1] + 2 * PAD] = cv2.copyMakeBorder(
        ceil, PAD, PAD, PAD, PAD, cv2.BORDER_REPLICATE)
    atlas.setflags(write=False)
    u0.setflags(write=False)
    v0.setflags(write=False)
    return Atlas(image=atlas, ppm=ppm, seg_u0=u0, seg_v0=v0, floor_ppm=floor_ppm, origin=origin,
                 floor_u0=float(PAD), floor_v0=float(fv), ceil_u0=float(PAD), ceil_v0=float(cv_))
