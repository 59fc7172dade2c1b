"""Loaders for the evaluation data: the real Corridor and Pepper sets under the data
folder (see its README and PROVENANCE files) and the built-in demo tours (hct.synth).

Nothing is kept between runs: every run reads or renders from scratch (within a run, the
demo tours and keypoints are shared by its processes through ``Context.shared``)."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from .._datadir import checkout_root, default_data_dir  # one finder for the tests and hct eval

__all__ = [
    "Item",
    "checkout_root",
    "default_data_dir",
    "load_corridor",
    "Corridor",
    "Nordland",
    "load_nordland",
    "PepperConf",
    "read_pepper_conf",
    "load_pepper_route",
    "DemoTours",
    "demo_tours",
]


@dataclass
class Item:
    """One image with what is known about it."""

    name: str
    image: np.ndarray = field(repr=False)
    label: str | None = None
    index: int = 0
    pose: tuple | None = None
    group: str | None = None  # folder / segment the image came from


def _read(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise OSError(f"cannot decode {path}")
    return img


# ------------------------------------------------------------------------------ Corridor
@dataclass
class Corridor:
    refs: list[Item]
    queries: list[Item]
    positives: list[set[int]]  # per query, the matching reference indices


def load_corridor(data_dir: Path, *, limit: int | None = None) -> Corridor:
    """Corridor ref/query pair with its ±2-frame ground truth (ground_truth_derived.csv).

    ``limit`` keeps the first ``limit`` queries and references (ground truth clipped)."""
    root = Path(data_dir) / "corridor"
    positives: dict[int, set[int]] = {}
    with open(root / "ground_truth_derived.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            positives[int(row["query_index"])] = {int(x) for x in row["positive_ref_indices"].split()}
    n = len(positives)
    if limit is not None:
        n = min(n, int(limit))
    refs = [Item(f"ref/{i:07d}.jpg", _read(root / "ref" / f"{i:07d}.jpg"), index=i) for i in range(n)]
    queries = [Item(f"query/{i:07d}.jpg", _read(root / "query" / f"{i:07d}.jpg"), index=i) for i in range(n)]
    pos = [{r for r in positives[i] if r < n} for i in range(n)]
    return Corridor(refs, queries, pos)


# ------------------------------------------------------------------------------ Nordland
@dataclass
class Nordland:
    """Frame-aligned summer/winter thumbnails (64x32 BGR): ``summer[i]`` and ``winter[i]``
    show the same place. ``blank[i]`` marks frames that are blank or in a tunnel (summer
    gray mean < 40 or std < 15, as PROVENANCE.txt says): leave them out of scores."""

    names: list[str]
    summer: list[np.ndarray] = field(repr=False)
    winter: list[np.ndarray] = field(repr=False)
    blank: np.ndarray = field(repr=False)
    tolerance: int = 2  # frames either side that count as the same place

    def positives(self, i: int) -> set[int]:
        """Summer frames that are right for winter query ``i``."""
        n = len(self.names)
        return set(range(max(0, i - self.tolerance), min(n, i + self.tolerance + 1)))


def load_nordland(data_dir: Path, *, limit: int | None = None, step: int = 1) -> Nordland:
    """The Nordland dev slice under ``data_dir/nordland`` (see its PROVENANCE.txt).

    ``limit`` keeps the first ``limit`` pairs; ``step`` keeps every ``step``-th pair of
    those (the +-2 tolerance stays in kept frames, so use ``step=1`` for the real score).

    Examples
    --------
    >>> from hct.eval.datasets import default_data_dir, load_nordland
    >>> nl = load_nordland(default_data_dir(), limit=20)   # doctest: +SKIP
    >>> nl.summer[0].shape, sorted(nl.positives(0))        # doctest: +SKIP
    ((32, 64, 3), [0, 1, 2])
    """
    root = Path(data_dir) / "nordland"
    if not (root / "summer").is_dir() or not (root / "winter").is_dir():
        raise FileNotFoundError(f"no Nordland slice under {root} (expected summer/ and winter/)")
    names = sorted(p.name for p in (root / "summer").glob("images-*.png"))
    names = [n for n in names if (root / "winter" / n).is_file()][:limit][::max(1, int(step))]
    if not names:
        raise FileNotFoundError(f"no summer/winter image pairs under {root}")
    summer = [_read(root / "summer" / n) for n in names]
    winter = [_read(root / "winter" / n) for n in names]
    gray = [cv2.cvtColor(im, cv2.COLOR_BGR2GRAY) for im in summer]
    blank = np.array([g.mean() < 40 or g.std() < 15 for g in gray])
    return Nordland(names, summer, winter, blank)


# -------------------------------------------------------------------------------- Pepper
@dataclass
class PepperConf:
    nodes: dict[int, str]  # id -> place name
    edges: list[tuple[str, int, int]]  # (folder, from, to) in file order
    branches: list[tuple[str, int, int]]


def read_pepper_conf(path: Path) -> PepperConf:
    """Parse tmap/conf.txt (sections Nodes, Edges, Branches)."""
    nodes: dict[int, str] = {}
    edges, branches = [], []
    section = None
    for line in Path(path).read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if len(parts) == 1 and parts[0] in ("Nodes", "Edges", "Branches"):
            section = parts[0]
            continue
        if section == "Nodes" and len(parts) >= 2:
            nodes[int(parts[1])] = parts[0]
        elif section == "Edges" and len(parts) >= 3:
            edges.append((parts[0], int(parts[1]), int(parts[2])))
        elif section == "Branches" and len(parts) >= 3:
            branches.append((parts[0], int(parts[1]), int(parts[2])))
    return PepperConf(nodes, edges, branches)


def route_order(edges: list[tuple[str, int, int]], start: int = 0) -> list[tuple[str, int, int]]:
    """Chain edges into a route: start at place ``start``, always take the unused edge
    leaving the current place (first in file order). Edges that cannot be chained are
    appended in file order."""
    left = list(edges)
    out = []
    cur = start
    while left:
        nxt = next((e for e in left if e[1] == cur), None)
        if nxt is None:
            break
        out.append(nxt)
        left.remove(nxt)
        cur = nxt[2]
    return out + left


def segment_label(a: int, b: int) -> str:
    """Undirected segment label, e.g. (1, 0) -> '0-1'."""
    lo, hi = sorted((a, b))
    return f"{lo}-{hi}"


def load_pepper_route(data_dir: Path, edges: list[tuple[str, int, int]], *, limit_per_folder: int | None = None) -> list[Item]:
    """Images of the given tmap folders, concatenated in the given order, each labelled with
    its undirected segment ('0-1' for both Edge_01 and Edge_10); ``group`` is the folder."""
    root = Path(data_dir) / "pepper" / "tmap"
    items: list[Item] = []
    for folder, a, b in edges:
        files = sorted(p for p in (root / folder).iterdir() if p.suffix.lower() == ".png")
        if limit_per_folder is not None:
            files = files[:limit_per_folder]
        for p in files:
            items.append(Item(f"{folder}/{p.name}", _read(p), label=segment_label(a, b),
                              index=len(items), group=folder))
    return items


# ----------------------------------------------------------------------------- demo tours
@dataclass
class DemoTours:
    plan: object
    mapping: list  # SynthFrame, day
    second: dict  # lighting name -> list of SynthFrame along the second tour
    ring: object  # hct.synth.RingGeometry
    mask: object  # hct.mask.RingMask
    render_seconds: float
    spins: int = 0  # full turns on the spot in the spin variants of the second tour

    def frames(self, which: str) -> list:
        """'mapping', a lighting name ('night', 'day'), or 'night+spin' / 'day+spin'."""
        if which == "mapping":
            return self.mapping
        return self.second[which]


def ring_mask(ring):
    from hct.mask import RingMask

    return RingMask(center=tuple(ring.center), inner=float(ring.inner), outer=float(ring.outer))


def demo_tours(*, seed: int = 0, frames: int = 300, second_frames: int | None = None,
               lightings=("night", "day"), size=(512, 384), spin_lightings=()) -> DemoTours:
    """Render the mapping tour (day) and the second tour under each named lighting.

    ``spin_lightings``: lightings under which the second tour is also rendered with
    on-the-spot full turns (one in every room but the corridor: ``spin = rooms - 1``),
    stored as ``second["<lighting>+spin"]``; same frame count, so the spins take frames
    from the driving."""
    import time

    from hct.synth import FloorPlan, Lighting, Tour, render_tour

    t0 = time.perf_counter()
    plan = FloorPlan.generate(seed=seed)
    mtour = Tour.mapping(plan, frames=frames)
    rt = render_tour(plan, mtour, size=size, lighting=Lighting.day(), seed=seed)
    ring = rt.ring
    mapping = list(rt)
    stour = Tour.second(plan, frames=second_frames or frames)
    second = {}
    for k, name in enumerate(lightings):
        light = getattr(Lighting, name)()
        second[name] = list(render_tour(plan, stour, size=size, lighting=light, seed=seed + 1 + k))
    spins = max(1, len(plan.rooms) - 1)
    if spin_lightings:
        sptour = Tour.second(plan, frames=second_frames or frames, spin=spins)
        for k, name in enumerate(spin_lightings):
            light = getattr(Lighting, name)()
            second[f"{name}+spin"] = list(render_tour(plan, sptour, size=size, lighting=light, seed=seed + 11 + k))
    return DemoTours(plan, mapping, second, ring, ring_mask(ring), time.perf_counter() - t0, spins)


# ------------------------------------------------------------------- shared, memoised sets
def demo_frames(ctx) -> int:
    return 40 if ctx.quick else 300


def demo(ctx) -> DemoTours:
    """The demo tours of this run (rendered once): mapping tour in day light, second
    tour under night and day light, and the second tour with spins under both."""

    def make():
        d = demo_tours(seed=ctx.seed, frames=demo_frames(ctx), lightings=("night", "day"),
                       spin_lightings=("night", "day"))
        ctx.log(f"  rendered demo tours ({len(d.mapping)} + {len(d.second)} x {len(d.second['night'])} frames) "
                f"in {d.render_seconds:.1f} s")
        return d

    return ctx.shared(("demo",), make)


def demo_features(ctx, which: str, detector: str):
    """Features of 'mapping', 'night', 'day', 'night+spin' or 'day+spin' (second tour)
    with the ring mask."""
    d = demo(ctx)
    frames = d.frames(which)
    return ctx.features(f"demo/{which}", lambda: [f.image for f in frames], detector, d.mask, "ring")


def pepper_routes(ctx):
    """(conf, forward items, reverse items): the loop PepperHome -> Harvey -> ... -> Belinda
    -> PepperHome through the Edge_ folders of conf.txt, and the same loop driven the other
    way (the reverse Edge_ folders), both in route order. None when the data is missing."""

    def make():
        root = ctx.data_dir / "pepper" / "tmap" if ctx.data_dir is not None else None
        if root is None or not (root / "conf.txt").is_file():
            return None
        conf = read_pepper_conf(root / "conf.txt")
        chain = route_order(conf.edges, start=0)
        back = next((i for i, e in enumerate(chain) if e[2] == 0), len(chain) - 1)
        fwd, rev = chain[:back + 1], chain[back + 1:]
        limit = 6 if ctx.quick else None
        return conf, fwd, rev, load_pepper_route(ctx.data_dir, fwd, limit_per_folder=limit), \
            load_pepper_route(ctx.data_dir, rev, limit_per_folder=limit)

    return ctx.memo(("pepper",), make)


def pepper_features(ctx, which: str, detector: str):
    routes = pepper_routes(ctx)
    items = routes[3] if which == "forward" else routes[4]
    return ctx.features(f"pepper/{which}", lambda: [i.image for i in items], detector)
