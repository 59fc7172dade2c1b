"""The development sets that choose the census defaults (docs/design.md, "Defaults across
data sets (issue 16)"): a database, queries and each query's right answers, for
ordinary cameras (grid kind) and for panoramas (panorama kind). Each builder returns
None when its data is missing, and is memoised on the run's context."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from .datasets import load_corridor, load_nordland, pepper_routes

__all__ = ["DevSet", "grid_sets", "panorama_sets", "unwrap"]


@dataclass
class DevSet:
    """One retrieval test: ``queries[q]`` is right when it ranks one of
    ``db[positives[q]]`` first."""

    name: str
    db: list = field(repr=False)
    queries: list = field(repr=False)
    positives: list[set[int]] = field(repr=False)
    note: str = ""
    # query rotation in pixels (panoramas: a revisit faces any direction), applied at encode time
    rolls: list[int] | None = field(default=None, repr=False)


# ------------------------------------------------------------------- ordinary cameras
def corridor(ctx) -> DevSet | None:
    if ctx.data_dir is None or not (ctx.data_dir / "corridor" / "query").is_dir():
        return None
    c = load_corridor(ctx.data_dir, limit=40 if ctx.quick else None)
    return DevSet("Corridor", [i.image for i in c.refs], [i.image for i in c.queries], c.positives,
                  f"{len(c.queries)} queries, {len(c.refs)} references, right within +-2 frames")


def pepper(ctx) -> DevSet | None:
    routes = pepper_routes(ctx)
    if routes is None:
        return None
    items = routes[3]
    db, qs = items[0::2], items[1::2]
    pos = [{j for j, d in enumerate(db) if d.label == q.label} for q in qs]
    return DevSet("Pepper", [i.image for i in db], [i.image for i in qs], pos,
                  f"forward loop: {len(db)} even keyframes as the database, {len(qs)} odd ones as queries, "
                  "right on the same segment")


def nordland(ctx, *, blank: bool = False) -> DevSet | None:
    """Winter queries against every summer frame; ``blank=True`` gives the blank/tunnel
    queries (reported apart), else the others."""
    if ctx.data_dir is None or not (ctx.data_dir / "nordland" / "summer").is_dir():
        return None
    nl = ctx.memo(("nordland", ctx.quick), lambda: load_nordland(ctx.data_dir, limit=300 if ctx.quick else None))
    keep = [i for i in range(len(nl.names)) if bool(nl.blank[i]) == blank]
    name = "Nordland (blank/tunnel queries)" if blank else "Nordland"
    return DevSet(name, nl.summer, [nl.winter[i] for i in keep], [nl.positives(i) for i in keep],
                  f"{len(keep)} winter queries against {len(nl.names)} summer frames, right within +-2 frames"
                  + ("" if blank else f" ({int(nl.blank.sum())} blank/tunnel queries left out)"))


def _tour_views(plan, tour, lighting, seed: int, view):
    from hct.synth import Renderer

    r = Renderer(plan, size=(512, 384), lighting=lighting)
    out = []
    for i, pose in enumerate(tour.poses):
        rng = np.random.default_rng([seed, 0xF4A3, i])
        out.append(view(r, tuple(float(v) for v in pose), rng))
    return out


def _pose_positives(db_poses, q_poses, *, metres: float, degrees: float | None):
    db = np.asarray(db_poses, float)
    pos = []
    for x, y, h in np.asarray(q_poses, float):
        near = np.hypot(db[:, 0] - x, db[:, 1] - y) <= metres
        if degrees is not None:
            dh = np.abs((db[:, 2] - h + math.pi) % (2 * math.pi) - math.pi)
            near &= dh <= math.radians(degrees)
        pos.append(set(np.flatnonzero(near).tolist()))
    return pos


def _crop_view(r, pose, rng):
    # A 90-degree window ahead of the camera, sky up: a perspective-like camera.
    pano = np.flipud(r.panorama(pose))
    w = pano.shape[1]
    window = np.concatenate([pano[:, -w // 8:], pano[:, :w // 8]], axis=1)
    # 90 x 78 degrees: resized to a 4:3 frame of square-ish pixels
    window = cv2.resize(window, (320, 240), interpolation=cv2.INTER_LINEAR)
    return r.lighting.apply(window, rng)


def night(ctx) -> DevSet | None:
    def make():
        from hct.synth import FloorPlan, Lighting, Tour

        plan = FloorPlan.generate(seed=ctx.seed)
        frames = 60 if ctx.quick else 300
        mt, st = Tour.mapping(plan, frames=frames), Tour.second(plan, frames=frames)
        db = _tour_views(plan, mt, Lighting.day(), ctx.seed, _crop_view)
        qs = _tour_views(plan, st, Lighting.night(), ctx.seed + 1, _crop_view)
        pos = _pose_positives(mt.poses, st.poses, metres=1.0, degrees=30.0)
        keep = [i for i, p in enumerate(pos) if p]
        return DevSet("Night renders", db, [qs[i] for i in keep], [pos[i] for i in keep],
                      f"demo plan {ctx.seed}: 90-degree views, {len(db)} day (mapping tour) against "
                      f"{len(keep)} night (second tour) with a view within 1 m and 30 degrees "
                      f"({len(qs) - len(keep)} without one left out)")

    return ctx.memo(("devset", "night"), make)


def grid_sets(ctx) -> list[DevSet]:
    """The four dev sets for ordinary cameras that are present."""
    return [s for s in (corridor(ctx), pepper(ctx), nordland(ctx), night(ctx)) if s is not None]


# ------------------------------------------------------------------------- panoramas
def unwrap(image: np.ndarray, center, inner: float, outer: float, *, cols: int = 1024, rows: int = 224) -> np.ndarray:
    """A mirror-ring image unwrapped into a ``rows x cols`` panorama: column ``j`` at angle
    ``2 pi j / cols`` (clockwise in the image from +x), the outer radius at the top.

    >>> img = np.zeros((100, 100, 3), np.uint8); img[:, 50:] = 200    # right half bright
    >>> p = unwrap(img, (50, 50), 10, 40, cols=8, rows=4)
    >>> p.shape, int(p[:, 0].mean() > 100), int(p[:, 4].mean() > 100)  # +x is bright, -x dark
    ((4, 8, 3), 1, 0)
    """
    cx, cy = float(center[0]), float(center[1])
    phi = (np.arange(cols, dtype=np.float32) + 0.5) * np.float32(2 * math.pi / cols)
    rad = np.linspace(float(outer), float(inner), rows, dtype=np.float32)
    mx = (cx + rad[:, None] * np.cos(phi)[None, :]).astype(np.float32)
    my = (cy + rad[:, None] * np.sin(phi)[None, :]).astype(np.float32)
    return cv2.remap(image, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def tsunami(ctx) -> DevSet | None:
    return ctx.memo(("devset", "tsunami"), lambda: _tsunami(ctx))


def _tsunami(ctx) -> DevSet | None:
    root = ctx.data_dir / "tsunami" if ctx.data_dir is not None else None
    if root is None or not (root / "t0").is_dir():
        return None
    names = sorted(p.name for p in (root / "t0").glob("*.jpg"))[:20 if ctx.quick else None]
    db = [cv2.imread(str(root / "t0" / n)) for n in names]
    qs = [cv2.imread(str(root / "t1" / n)) for n in names]
    rolls = np.random.default_rng(ctx.seed).integers(0, db[0].shape[1], len(qs)).tolist()
    return DevSet("TSUNAMI", db, qs, [{i} for i in range(len(qs))],
                  f"{len(qs)} places, t1 queries turned by a random heading (seed {ctx.seed})", rolls)


def _ring_view(r, pose, rng):
    g = r.ring
    return unwrap(r.render(pose, rng=rng), g.center, g.inner, g.outer)


def demo_rings(ctx, lighting: str) -> DevSet:
    def make():
        from hct.synth import FloorPlan, Lighting, Tour

        plan = FloorPlan.generate(seed=ctx.seed)
        frames = 60 if ctx.quick else 300
        mt, st = Tour.mapping(plan, frames=frames), Tour.second(plan, frames=frames)
        db = ctx.memo(("devset", "ring-day"), lambda: _tour_views(plan, mt, Lighting.day(), ctx.seed, _ring_view))
        qs = _tour_views(plan, st, getattr(Lighting, lighting)(), ctx.seed + 1, _ring_view)
        pos = _pose_positives(mt.poses, st.poses, metres=1.0, degrees=None)
        keep = [i for i, p in enumerate(pos) if p]
        return DevSet(f"Demo rings, {lighting}", db, [qs[i] for i in keep], [pos[i] for i in keep],
                      f"demo plan {ctx.seed}: rings unwrapped about the true ring, {len(db)} day against "
                      f"{len(keep)} {lighting} within 1 m ({len(qs) - len(keep)} without one left out)")

    return ctx.memo(("devset", "ring", lighting), make)


def _relight(img: np.ndarray, k: int, rng) -> np.ndarray:
    from hct.synth import Lighting

    lights = [Lighting.night(), Lighting.cloudy(), Lighting(gamma=0.7, noise_sigma=2.0),
              Lighting(gamma=1.4, noise_sigma=2.0), Lighting(gain=0.6, noise_sigma=2.0),
              Lighting(gain=0.8, colour=(1.1, 1.0, 0.85), noise_sigma=3.0),
              Lighting(contrast=0.7, noise_sigma=2.0), Lighting(gain=0.45, gamma=1.2, noise_sigma=3.0)]
    return lights[k % len(lights)].apply(img, rng)


def mirror(ctx) -> DevSet | None:
    """The one real mirror image, relit 8 ways and turned, against itself among 100
    distractor panoramas (TSUNAMI t1 and demo views, resized)."""
    path = ctx.data_dir / "catadioptric" / "example.jpg" if ctx.data_dir is not None else None
    ts = tsunami(ctx)
    if path is None or not path.is_file() or ts is None:
        return None
    from hct.mask import estimate_ring

    img = cv2.imread(str(path))
    ring = estimate_ring(img)
    pano = unwrap(img, ring.center, ring.inner, ring.outer)
    h, w = pano.shape[:2]
    others = ts.queries + demo_rings(ctx, "night").db[::6]  # the day views
    db = [pano] + [cv2.resize(o, (w, h), interpolation=cv2.INTER_AREA) for o in others[:100]]
    rng = np.random.default_rng(ctx.seed)
    qs = [_relight(pano, k, rng) for k in range(8)]
    rolls = rng.integers(0, w, len(qs)).tolist()
    return DevSet("Real mirror image", db, qs, [{0}] * len(qs),
                  f"1 real ring image (ring estimated: inner {ring.inner:.0f}, outer {ring.outer:.0f} px), 8 "
                  f"relit and turned queries against it among {len(db) - 1} distractors", rolls)


def panorama_sets(ctx) -> list[DevSet]:
    """The four dev sets for panoramas that are present."""
    out = [tsunami(ctx), demo_rings(ctx, "night"), demo_rings(ctx, "cloudy"), mirror(ctx)]
    return [s for s in out if s is not None]
