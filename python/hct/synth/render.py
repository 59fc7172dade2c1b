"""Ray-cast a floor plan into a cylindrical panorama and warp it to a mirror ring.

Per frame: one ray per panorama column from the camera, nearest front-facing
hit among all faces (vectorised), then per panorama pixel the atlas coordinate
of the wall / floor / ceiling point it sees, one ``cv2.remap`` from the atlas
into the panorama and one from the panorama into the ring image.

Image convention: the pixel at image angle ``phi = atan2(y - cy, x - cx)``
(OpenCV coordinates, y down) sees the plan direction ``heading + phi``. The
robot's forward direction is therefore on the right of the image and its left
at the bottom: mirrored with respect to a map, as a real upward-looking camera
sees a mirror. Turning the robot by ``theta`` on the spot rotates the image about
its centre by ``theta`` -- ``cv2.getRotationMatrix2D(center, degrees(theta), 1)``.
Radius grows with elevation: the floor near the robot is just outside the
camera disc, the walls and ceiling towards the rim.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .floorplan import FloorPlan
from .lighting import Lighting
from .ring import RingGeometry, ring_geometry
from .textures import Atlas, build_atlas
from .tour import Tour

__all__ = ["SynthFrame", "Renderer", "RenderedTour", "render_tour"]

_ELEV_MIN = math.radians(-50.0)  # at the inner radius
_ELEV_MAX = math.radians(28.0)  # at the outer radius
_PARTIAL_LAYERS = 3  # lintels / furniture faces that can overlap in one column


@dataclass(frozen=True, eq=False)
class SynthFrame:
    """One rendered frame.

    Attributes
    ----------
    index : int
        Position in the tour.
    image : numpy.ndarray
        ``(H, W, 3)`` uint8 BGR.
    label : str
        Name of the room containing the pose (ground truth place label).
    pose : tuple of float
        ``(x, y, heading_rad)`` in plan metres.
    timestamp : float
        Seconds.
    """

    index: int
    image: np.ndarray
    label: str
    pose: tuple[float, float, float]
    timestamp: float


class Renderer:
    """Renders omnidirectional views of one plan at any pose.

    Building it draws the plan's textures (a fraction of a second); rendering a
    512x384 frame then takes some milliseconds.

    Parameters
    ----------
    plan : FloorPlan
    size : tuple of int
        ``(width, height)`` of the images.
    lighting : Lighting
        Applied to every frame; ``None`` means :meth:`Lighting.day`.

    Examples
    --------
    >>> from hct.synth import FloorPlan
    >>> plan = FloorPlan.generate(seed=0)
    >>> r = Renderer(plan, size=(256, 192))
    >>> x, y = plan.center("corridor")
    >>> r.render((x, y, 0.0)).shape
    (192, 256, 3)
    """

    def __init__(self, plan: FloorPlan, *, size: tuple[int, int] = (512, 384),
                 lighting: Lighting | None = None):
        self.plan = plan
        self.size = (int(size[0]), int(size[1]))
        self.lighting = Lighting.day() if lighting is None else lighting
        self.ring: RingGeometry = ring_geometry(self.size)
        self.atlas: Atlas = build_atlas(plan)
        self._setup_segments()
        self._setup_panorama()

    # -- fixed per plan -------------------------------------------------------
    def _setup_segments(self):
        segs = self.plan.segments
        a = np.array([s.a for s in segs], np.float64)
        b = np.array([s.b for s in segs], np.float64)
        self._a, self._e = a, b - a
        self._len = np.hypot(self._e[:, 0], self._e[:, 1])
        self._normal = np.array([s.normal if s.normal is not None else (0.0, 0.0) for s in segs])
        self._two_sided = np.array([s.normal is None for s in segs])
        self._z0 = np.array([s.z0 for s in segs])
        self._z1 = np.array([s.z1 for s in segs])
        full = np.array([s.kind == "wall" for s in segs])
        self._full_idx = np.flatnonzero(full)
        self._part_idx = np.flatnonzero(~full)

    def _setup_panorama(self):
        g = self.ring
        w, h = self.size
        rows = max(8, int(math.ceil(g.outer - g.inner)) + 1)
        cols = max(64, int(math.ceil(2 * math.pi * g.outer * 1.2 / 8.0)) * 8)
        self._rows, self._cols = rows, cols
        elev = np.linspace(_ELEV_MIN, _ELEV_MAX, rows)
        self._tan = np.tan(elev)
        hc, H = self.plan.camera_height, self.plan.wall_height
        with np.errstate(divide="ignore"):
            # Horizontal distance at which each row's ray meets the floor / ceiling.
            self._fdist = np.where(self._tan < 0, hc / -self._tan, (H - hc) / self._tan)
        self._fdist = np.minimum(self._fdist, 1e4)
        self._tan32 = self._tan[:, None].astype(np.float32)
        self._fdist32 = self._fdist[:, None].astype(np.float32)
        self._fdp = (self._fdist32 * np.float32(self.atlas.floor_ppm))
        self._row_v = np.where(self._tan < 0, self.atlas.floor_v0, self.atlas.ceil_v0)[:, None].astype(np.float32)
        self._rel = np.arange(cols) * (2 * math.pi / cols)
        # Ring -> panorama maps (fixed: heading only changes which rays are cast).
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        dx, dy = xx - np.float32(g.center[0]), yy - np.float32(g.center[1])
        r = np.sqrt(dx * dx + dy * dy)
        phi = np.mod(np.arctan2(dy, dx), 2 * np.pi)
        mx = (phi * (cols / (2 * np.pi))).astype(np.float32)
        my = ((r - g.inner) / (g.outer - g.inner) * (rows - 1)).astype(np.float32)
        outside = (r < g.inner - 1) | (r > g.outer + 1)
        mx[outside] = -10
        my[outside] = -10
        self._ring_maps = cv2.convertMaps(mx, my, cv2.CV_16SC2)
        # Mirror vignetting: darker towards the rim, fixed per row.
        t = np.linspace(0.0, 1.0, rows)
        self._row_gain = (1.0 - 0.25 * np.clip((t - 0.85) / 0.15, 0, 1) ** 2).astype(np.float32)

    # -- per frame ------------------------------------------------------------
    def _cast(self, x, y, heading):
        """Distances (C, S) along every column's ray to every face; inf if missed
        or seen from behind."""
        ang = heading + self._rel
        v = np.stack([np.cos(ang), np.sin(ang)], 1)  # (C, 2)
        wx, wy = self._a[:, 0] - x, self._a[:, 1] - y  # (S,)
        ex, ey = self._e[:, 0], self._e[:, 1]
        vx, vy = v[:, 0:1], v[:, 1:2]
        den = vx * ey - vy * ex  # cross(v, e)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (wx * ey - wy * ex) / den
            t = (wx * vy - wy * vx) / den
        facing = (vx * self._normal[:, 0] + vy * self._normal[:, 1] < 0) | self._two_sided
        ok = facing & (s > 1e-6) & (t >= 0) & (t <= 1) & np.isfinite(s)
        return np.where(ok, s, np.inf), t, v

    def _panorama_maps(self, x, y, heading):
        """Atlas coordinates ``(mu, mv)`` and distance seen by every panorama pixel."""
        dist, t, v = self._cast(x, y, heading)
        C = self._cols
        cols = np.arange(C)
        atl = self.atlas
        ppm, H, hc = atl.ppm, self.plan.wall_height, self.plan.camera_height
        tan = self._tan32
        vx, vy = v[:, 0].astype(np.float32), v[:, 1].astype(np.float32)

        # Floor / ceiling everywhere first (the point each row's ray meets).
        fpp = atl.floor_ppm
        mu = self._fdp * vx[None, :]
        mu += np.float32((x - atl.origin[0]) * fpp + atl.floor_u0)
        mv = self._fdp * -vy[None, :]
        mv += self._row_v + np.float32((atl.origin[1] - y) * fpp)

        # Nearest full-height wall per column; it hides everything beyond.
        fi = self._full_idx
        k = fi[np.argmin(dist[:, fi], axis=1)]
        d_w = dist[cols, k]
        d_w = np.where(np.isfinite(d_w), d_w, 1e3).astype(np.float32)  # inf only outside the plan
        u_w = (atl.seg_u0[k] + t[cols, k] * self._len[k] * ppm).astype(np.float32)
        m = self._fdist32 >= d_w[None, :]
        v_w = (atl.seg_v0[k] + (H - hc) * ppm).astype(np.float32)[None, :] - (d_w * np.float32(ppm))[None, :] * tan
        np.copyto(mu, np.broadcast_to(u_w[None, :], mu.shape), where=m)
        np.copyto(mv, v_w, where=m)
        depth = np.where(m, d_w[None, :], self._fdist32)

        # Partial-height faces (lintels, furniture) in front of the wall,
        # painted far to near; only the columns where one is in front.
        pi = self._part_idx
        if len(pi):
            dp = dist[:, pi]
            nl = min(_PARTIAL_LAYERS, len(pi))
            order = np.argsort(dp, axis=1)[:, :nl]
            for layer in range(nl - 1, -1, -1):
                kk = pi[order[:, layer]]
                d_p = dist[cols, kk]
                cf = np.flatnonzero(d_p < d_w)
                if not len(cf):
                    continue
                kk, dpf = kk[cf], d_p[cf].astype(np.float32)
                zp = np.float32(hc) + dpf[None, :] * tan
                mp = (zp >= self._z0[kk][None, :]) & (zp <= self._z1[kk][None, :])
                u_p = (atl.seg_u0[kk] + t[cf, kk] * self._len[kk] * ppm).astype(np.float32)
                v_p = (atl.seg_v0[kk] + H * ppm).astype(np.float32)[None, :] - zp * np.float32(ppm)
                mu[:, cf] = np.where(mp, u_p[None, :], mu[:, cf])
                mv[:, cf] = np.where(mp, v_p, mv[:, cf])
                depth[:, cf] = np.where(mp, dpf[None, :], depth[:, cf])
        return mu, mv, depth

    def panorama(self, pose) -> np.ndarray:
        """Cylindrical panorama ``(rows, cols, 3)`` uint8 before lighting;
        row 0 is the lowest elevation, column ``j`` looks at ``heading + 2*pi*j/cols``."""
        x, y, heading = (float(p) for p in pose)
        mu, mv, depth = self._panorama_maps(x, y, heading)
        pano = cv2.remap(self.atlas.image, mu, mv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        # Light falls off with distance; the rim of the mirror is darker.
        shade = self._row_gain[:, None] / (1.0 + 0.06 * depth)
        shade *= np.float32(1.06)
        return cv2.multiply(pano, cv2.merge([shade, shade, shade]), dtype=cv2.CV_8U)

    def render(self, pose, *, rng: np.random.Generator | None = None) -> np.ndarray:
        """Ring image ``(H, W, 3)`` uint8 BGR of the view from ``pose=(x, y, heading)``.

        ``rng`` draws the sensor noise; without it the frame is noise-free.
        """
        pano = self.panorama(pose)
        pano = np.concatenate([pano, pano[:, :1]], axis=1)  # wrap-around column
        img = cv2.remap(pano, self._ring_maps[0], self._ring_maps[1], cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0))
        return self.lighting.apply(img, rng)


class RenderedTour:
    """Lazy iterator of :class:`SynthFrame` over a tour; frames are rendered on demand.

    Attributes
    ----------
    ring : RingGeometry
        Geometry of every image.
    plan, tour, size, lighting, seed
        What the frames are rendered from.
    """

    def __init__(self, renderer: Renderer, tour: Tour, seed: int):
        if int(seed) < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        self._r = renderer
        self.plan, self.tour, self.seed = renderer.plan, tour, int(seed)
        self.size, self.lighting, self.ring = renderer.size, renderer.lighting, renderer.ring
        self._next = 0

    def __iter__(self):
        return self

    def __len__(self) -> int:
        return len(self.tour)

    def __next__(self) -> SynthFrame:
        i = self._next
        if i >= len(self.tour):
            raise StopIteration
        self._next += 1
        return self.frame(i)

    def frame(self, i: int) -> SynthFrame:
        """Frame ``i`` (random access; the same frame as iteration gives)."""
        x, y, h = (float(v) for v in self.tour.poses[i])
        rng = np.random.default_rng([self.seed, 0xF4A3, i])
        img = self._r.render((x, y, h), rng=rng)
        label = self.plan.room_at(x, y)
        return SynthFrame(index=int(i), image=img, label=label if label is not None else "outside",
                          pose=(x, y, h), timestamp=float(self.tour.timestamps[i]))


def render_tour(plan: FloorPlan, tour: Tour, *, size: tuple[int, int] = (512, 384),
                lighting: Lighting | None = None, seed: int = 0) -> RenderedTour:
    """Render a tour lazily.

    Parameters
    ----------
    plan : FloorPlan
    tour : Tour
    size : tuple of int
        ``(width, height)`` of the images.
    lighting : Lighting, optional
        Default :meth:`Lighting.day`.
    seed : int
        Seeds the sensor noise (frame ``i`` uses its own stream, so frames can
        be rendered in any order with identical results).

    Returns
    -------
    RenderedTour
        Iterator of :class:`SynthFrame`, with ``len()`` and ``.ring``.

    Examples
    --------
    >>> from hct.synth import FloorPlan, Tour, Lighting
    >>> plan = FloorPlan.generate(seed=0)
    >>> frames = render_tour(plan, Tour.mapping(plan, frames=3), size=(256, 192),
    ...                      lighting=Lighting.night())
    >>> [f.label for f in frames][0]
    'corridor'
    """
    return RenderedTour(Renderer(plan, size=size, lighting=lighting), tour, seed)
