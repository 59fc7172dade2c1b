"""Loop closure while mapping, maps that grow, and "known place or new place" (issue 17).

- Loop closure on the demo mapping tours (the run's seed and three held-out seeds),
  against the rendered poses: recall and precision as issue 17 defines them, next to
  the same maps without loop closure; node-label purity; what it does to recognition.
- False closures on real runs that hct has no poses for: how many closures the
  default detector makes on Pepper, Corridor and Nordland, and where.
- Map growth on the demo: map the first half of a tour, extend it with the rest.
- Known place: precision-recall and recall at 100 % precision of the localiser's
  ``confidence`` for "this frame is at a place of the map", on the demo, Pepper and
  Nordland.
"""

from __future__ import annotations

import numpy as np

import hct

from .common import Context, Timer
from .report import Section, pct

#: Issue 17's definitions: a frame revisits a place when it is within REVISIT m of a
#: frame at least GAP frames earlier; a closure is right within NEAR m.
GAP, REVISIT, NEAR = 30, 0.5, 1.5
#: A node of a grown map is "where the old map had not been" at this distance (m).
NEW_PLACE_M = 1.0
#: The maps of the real runs in the known-place test: the defaults (which make one-node
#: grid maps of some runs, issue 18), and every frame a node.
MAPS = (("", {}), (", every frame a node", {"min_similarity": 1.1, "min_gap": 1}))
#: Localisation filters of the known-place test.
FILTERS = (None, "sequence")
#: Held-out demo seeds, after the run's own.
HELD_OUT = 3


def _dist(poses) -> np.ndarray:
    p = np.asarray(poses, float)[:, :2]
    return np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])


def closure_recall_precision(assignment, poses, *, gap: int = GAP, revisit: float = REVISIT,
                             near: float = NEAR) -> dict:
    """Issue 17's loop-closure recall and precision of a map's frame assignment.

    Recall: of the frames within ``revisit`` m of a frame at least ``gap`` frames
    earlier, those on a node that holds a frame at least ``gap`` frames earlier within
    ``near`` m. Precision: of the frames put back onto a node that they had left at
    least ``gap`` frames before, those within ``near`` m of one of its earlier frames.

    >>> r = closure_recall_precision([0, 0, 1, 1, 0], [(0, 0), (1, 0), (5, 0), (6, 0), (0.1, 0)], gap=2)
    >>> r["revisits"], r["recall"], r["entries"], r["precision"]
    (1, 1.0, 1, 1.0)
    """
    a = np.asarray(assignment, int)
    D = _dist(poses)
    n = len(a)
    revisits = [i for i in range(gap, n) if D[i, :i - gap + 1].min() < revisit]
    hit = sum(1 for i in revisits if np.any((a[:i - gap + 1] == a[i]) & (D[i, :i - gap + 1] < near)))
    entries, right = 0, 0
    for i in range(1, n):
        before = np.flatnonzero(a[:i] == a[i])
        if before.size and i - before.max() >= gap:
            entries += 1
            right += bool(D[i, before].min() < near)
    return {"revisits": len(revisits), "recall": hit / len(revisits) if revisits else float("nan"),
            "entries": entries, "precision": right / entries if entries else float("nan")}


def label_purity(m) -> float:
    """Fraction of mapping frames whose label is their node's label (labelled frames)."""
    pairs = [(m.nodes[a].label, f.label) for a, f in zip(m.assignment, m.frames) if f.label is not None]
    return float(np.mean([x == y for x, y in pairs])) if pairs else float("nan")


def average_precision(score, positive) -> float:
    """Average precision of ranking by ``score``, ties taken together (a group of equal
    scores counts at its own precision, as a threshold cannot split it).

    >>> average_precision([0.9, 0.8, 0.7], [True, False, True])
    0.8333333333333333
    >>> average_precision([0.5, 0.5, 0.5, 0.5], [True, False, True, False])
    0.5
    """
    s, p = np.asarray(score, float), np.asarray(positive, bool)
    if not p.any():
        return float("nan")
    ap = 0.0
    for t in np.unique(s)[::-1]:
        at = s == t
        called = s >= t
        ap += np.sum(p & at) / p.sum() * np.sum(p & called) / np.sum(called)
    return float(ap)


def recall_at_full_precision(score, positive) -> float:
    """The largest recall of a threshold on ``score`` that makes no false positive:
    the positives scored above every negative.

    >>> recall_at_full_precision([0.9, 0.8, 0.7, 0.6], [True, True, False, True])
    0.6666666666666666
    """
    s, p = np.asarray(score, float), np.asarray(positive, bool)
    if not p.any():
        return float("nan")
    top = s[~p].max() if (~p).any() else -np.inf
    return float(np.sum(p & (s > top)) / p.sum())


# ------------------------------------------------------------------------ demo tours
def _demo_runs(ctx: Context):
    """[(seed, settings, mapping FrameCodes)] for the run's seed and the held-out ones."""
    from hct.pipeline import FrameCode, Settings
    from hct.synth import FloorPlan, Lighting, Tour, render_tour

    from .datasets import demo, demo_frames, ring_mask

    def encode(frames, mask):
        st = Settings(code="polar", mask=mask, image_size=(512, 384))
        return st, [FrameCode(f.index, hct.encode_image(f.image, kind="polar", mask=mask, **st.options),
                              timestamp=f.timestamp, pose=tuple(f.pose), label=f.label) for f in frames]

    def make():
        d = demo(ctx)
        out = [(ctx.seed, *encode(d.mapping, d.mask))]
        for seed in range(ctx.seed + 1, ctx.seed + 1 + (0 if ctx.quick else HELD_OUT)):
            plan = FloorPlan.generate(seed=seed)
            rt = render_tour(plan, Tour.mapping(plan, frames=demo_frames(ctx)), size=(512, 384),
                             lighting=Lighting.day(), seed=seed)
            frames = list(rt)
            out.append((seed, *encode(frames, ring_mask(rt.ring))))
        return out

    return ctx.memo(("loops", "demo"), make)


def _closure_part(ctx: Context, sec: Section, runs) -> None:
    from hct.mapping import reentries
    from hct.topomap import build_map

    rows = []
    worst = {"recall": float("nan"), "precision": float("nan")}
    for seed, st, fcs in runs:
        poses = [f.pose for f in fcs]
        chain = build_map(fcs, settings=st, loop_closure=False)
        with Timer() as t:
            m = build_map(fcs, settings=st)
        rc, r0 = closure_recall_precision(m.assignment, poses), closure_recall_precision(chain.assignment, poses)
        for k in worst:
            if not np.isnan(rc[k]):
                worst[k] = rc[k] if np.isnan(worst[k]) else min(worst[k], rc[k])
        held = "" if seed == ctx.seed else " (held out)"
        rows.append([f"{seed}{held}", len(fcs), rc["revisits"], f"{r0['recall']:.2f} -> {rc['recall']:.2f}",
                     f"{rc['precision']:.2f} ({rc['entries']})", len(reentries(m)), len(m.loop_edges),
                     f"{len(chain)} -> {len(m)}", f"{label_purity(chain):.3f} -> {label_purity(m):.3f}",
                     f"{1000 * t.seconds / len(fcs):.1f}"])
    sec.data["closure_worst"] = worst
    sec.text(
        f"Each demo mapping tour (day light, the seed of this run and {0 if ctx.quick else HELD_OUT} held-out "
        f"seeds), mapped with the polar census, with and without loop closure (`build_map`'s default, "
        f"`loop_closure=False`). Revisits: frames within {REVISIT} m of a frame at least {GAP} frames earlier. "
        f"Recall: of those, the frames on a node holding a frame at least {GAP} frames earlier within {NEAR} m "
        f"(without closure -> with it). Precision: of the frames put back onto a node they had left at least "
        f"{GAP} frames before (their number in brackets), those within {NEAR} m of one of its earlier frames. "
        f"Closures: returns onto nodes mapped before (`hct.mapping.reentries`: a stretch on such nodes counts "
        f"once). Purity: mapping frames whose "
        f"label is their node's label. Issue 17's target: recall >= 0.6 and precision >= 0.95; the worst "
        f"seed here has recall {worst['recall']:.2f} and precision {worst['precision']:.2f}."
    )
    sec.table(["seed", "frames", "revisits", "recall", "precision (entries)", "closures", "loop edges",
               "nodes", "purity", "ms / frame"], rows)


def _recognition_part(ctx: Context, sec: Section, runs) -> None:
    from hct.localize import Localizer
    from hct.pipeline import FrameCode
    from hct.topomap import build_map

    from .datasets import demo

    d = demo(ctx)
    seed, st, fcs = runs[0]
    maps = {"chain (no loop closure)": build_map(fcs, settings=st, loop_closure=False),
            "loop closure (default)": build_map(fcs, settings=st)}
    rows = []
    for which in ("night", "day", "night+spin"):
        q = [FrameCode(f.index, hct.encode_image(f.image, kind="polar", mask=d.mask, **st.options),
                       pose=tuple(f.pose), label=f.label) for f in d.frames(which)]
        for name, m in maps.items():
            rates = []
            for filt in (None, "hmm"):
                recs = Localizer(m, filter=filt).localize(q, settings=st)
                rates.append(pct(float(np.mean([r.correct for r in recs]))))
            rows.append([which, name, len(m), *rates])
    sec.text(
        f"What loop closure does to recognition (demo seed {seed}, map from the mapping tour, every frame of "
        "the second tour localised, area label right): a map with loop closure has fewer nodes, since "
        "revisits no longer add nodes, and its edges join the places that the run went between."
    )
    sec.table(["second tour", "map", "nodes", "single frame", "HMM filter"], rows)


def _growth_part(ctx: Context, sec: Section, runs) -> None:
    from hct.plot import plot_map
    from hct.topomap import build_map

    rows = []
    fracs, far_all = [], []
    for seed, st, fcs in runs:
        half = len(fcs) // 2
        old = build_map(fcs[:half], settings=st)
        new = build_map(fcs[half:], extend=old)
        same = build_map(fcs[:half], extend=old)
        exact = new.nodes[:len(old)] == old.nodes and all(
            bytes(a.code) == bytes(b.code) for a, b in zip(new.nodes, old.nodes))
        old_xy = np.array([f.pose[:2] for f in old.frames], float)
        added = new.nodes[len(old):]
        far = [np.hypot(*(old_xy - np.asarray(n.pose[:2])).T).min() >= NEW_PLACE_M for n in added]
        frac = float(np.mean(far)) if far else float("nan")
        if far:
            fracs.append(frac)
            far_all += far
        on_old = sum(1 for a in new.assignment[len(old.frames):] if a < len(old))
        rows.append([seed, f"{half} + {len(fcs) - half}", len(old), len(added), f"{frac:.2f}" if far else "n/a",
                     f"{on_old} / {len(fcs) - half}", "yes" if exact else "NO", len(same) - len(old)])
        if seed == ctx.seed:
            plot_map(new, None, ctx.img_dir / "loops_growth.png",
                     title=f"demo seed {seed}: half a tour, extended with the rest")
            plot_map(build_map(fcs, settings=st), None, ctx.img_dir / "loops_closure.png",
                     title=f"demo seed {seed}: mapping tour with loop closure")
    sec.data["growth_far"] = min(fracs) if fracs else float("nan")
    pooled = f"{np.mean(far_all):.2f} of {len(far_all)}" if far_all else "n/a"
    sec.text(
        f"Map growth: the first half of each demo mapping tour is mapped, then `build_map(rest, extend=old)` "
        f"adds the second half as session 1. Far: the share of the new nodes whose start frame is at least "
        f"{NEW_PLACE_M} m from every old mapping frame (target >= 0.90; worst seed "
        f"{sec.data['growth_far']:.2f}, all seeds together {pooled}). On old nodes: session-1 frames that attached to old nodes. Kept: every "
        f"old node (id, code bytes, label, pose) unchanged. Self: nodes added when the old map is extended "
        f"with its own mapping frames (must be 0)."
    )
    sec.table(["seed", "frames (old + new)", "old nodes", "new nodes", "far", "on old nodes", "kept", "self"], rows)
    sec.figure("loops_closure.png", "Demo mapping tour with loop closure: map edges between node poses, "
                                    "loop-closure edges dashed")
    sec.figure("loops_growth.png", "Half a demo tour extended with the other half: nodes and frames coloured "
                                   "by session")


# ------------------------------------------------------------------------- real runs
def _real_runs(ctx: Context) -> list[tuple[str, list]]:
    """(name, images) of real runs without revisit ground truth."""
    import cv2

    from .datasets import load_corridor, load_nordland, pepper_routes

    out = []
    root = ctx.data_dir
    if root is None:
        return out
    limit = 40 if ctx.quick else None
    folder = root / "pepper" / "offlinetest" / "imgs"
    if folder.is_dir():
        files = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".png")[:limit]
        out.append(("Pepper offlinetest (one run)", [cv2.imread(str(p)) for p in files]))
    routes = pepper_routes(ctx)
    if routes is not None:
        out.append(("Pepper tmap loop, forward", [i.image for i in routes[3]]))
        out.append(("Pepper tmap loop, reverse", [i.image for i in routes[4]]))
    if (root / "corridor" / "ref").is_dir():
        c = load_corridor(root, limit=limit)
        out.append(("Corridor ref", [i.image for i in c.refs]))
        out.append(("Corridor query", [i.image for i in c.queries]))
    if (root / "nordland" / "summer").is_dir():
        nl = load_nordland(root, limit=limit)
        out.append(("Nordland summer", nl.summer))
        out.append(("Nordland winter", nl.winter))
    return out


def _false_closure_part(ctx: Context, sec: Section) -> None:
    from hct.closure import LoopCloser

    rows = []
    for name, images in _real_runs(ctx):
        codes = [hct.encode_image(im, kind="grid") for im in images]
        loop = LoopCloser()
        hits = [loop.step(c) for c in codes]
        new = [h for h in hits if h is not None and not h.tracked]
        closed = sum(h is not None for h in hits)
        where = ", ".join(
            f"{h.frame}->{h.match} (gap {h.frame - h.match}, step sim {hct.similarity(codes[h.frame], codes[h.frame - 1]):.3f})"
            for h in new[:6])
        rows.append([name, len(codes), len(new), closed, where or "-"])
    if not rows:
        sec.text("False closures on real runs: skipped, the data folder was not found.")
        return
    sec.text(
        "Closures on real runs (grid census, the default detector), for runs that hct has no poses for. None "
        "of them drives a loop, so a closure there is false unless the camera stood still for more than the "
        f"window ({GAP} frames): 'gap' is how many frames back the match is, 'step sim' the similarity of the "
        "closing frame to the frame before it (near 1 when the camera stands still). The Pepper tmap routes "
        "are every 10th frame of a loop through the building, which ends where it started."
    )
    sec.table(["run", "frames", "closures", "frames closed", "where (first 6)"], rows)


# ------------------------------------------------------------------------ known place
def _known_place_rows(ctx: Context, runs) -> list[list]:
    from hct.localize import Localizer
    from hct.pipeline import FrameCode, Settings
    from hct.topomap import build_map

    from .datasets import demo, load_nordland, pepper_routes

    rows = []

    def row(name, m, queries, positive, settings):
        pos = np.asarray(positive, bool)
        for filt in FILTERS:
            recs = Localizer(m, filter=filt).localize(queries, settings=settings)
            conf = [r.confidence if getattr(r, "confidence", None) is not None else r.score for r in recs]
            used = "confidence" if getattr(recs[0], "confidence", None) is not None else "score"
            rows.append([name, len(m), filt or "single frame", int(pos.sum()), int((~pos).sum()),
                         f"{average_precision(conf, pos):.3f}", f"{recall_at_full_precision(conf, pos):.3f}", used])

    # Demo: the first half of the mapping tour is the map; the second tour at night queries it.
    d = demo(ctx)
    seed, st, fcs = runs[0]
    old = build_map(fcs[:len(fcs) // 2], settings=st)
    old_xy = np.array([f.pose[:2] for f in old.frames], float)
    for which in ("night", "day"):
        q = [FrameCode(f.index, hct.encode_image(f.image, kind="polar", mask=d.mask, **st.options),
                       pose=tuple(f.pose), label=f.label) for f in d.frames(which)]
        near = [np.hypot(*(old_xy - np.asarray(f.pose[:2])).T).min() < NEW_PLACE_M for f in q]
        row(f"demo seed {seed}, half map (day) -> second tour ({which})", old, q, near, st)
    if ctx.data_dir is None:
        return rows
    grid = Settings(code="grid")
    routes = pepper_routes(ctx)
    if routes is not None:
        fwd, rev = routes[3], routes[4]
        groups = list(dict.fromkeys(i.group for i in fwd))
        mapped = groups[:len(groups) // 2]
        known = {i.label for i in fwd if i.group in mapped}
        mf = [FrameCode(k, hct.encode_image(i.image, kind="grid")) for k, i in enumerate(fwd) if i.group in mapped]
        q = [FrameCode(k, hct.encode_image(i.image, kind="grid")) for k, i in enumerate(rev)]
        for how, kw in MAPS:
            row(f"Pepper: half the forward loop -> reverse loop{how}", build_map(mf, settings=grid, **kw), q,
                [i.label in known for i in rev], grid)
    if (ctx.data_dir / "nordland" / "summer").is_dir():
        nl = load_nordland(ctx.data_dir, limit=40 if ctx.quick else None)
        half = len(nl.summer) // 2
        mf = [FrameCode(k, hct.encode_image(im, kind="grid")) for k, im in enumerate(nl.summer[:half])]
        keep = [k for k in range(len(nl.winter)) if abs(k - half) > 2]  # the +-2 tolerance at the edge: neither
        q = [FrameCode(k, hct.encode_image(nl.winter[k], kind="grid")) for k in keep]
        for how, kw in MAPS:
            row(f"Nordland: summer first half -> winter{how}", build_map(mf, settings=grid, **kw), q,
                [k < half for k in keep], grid)
    return rows


def _known_place_part(ctx: Context, sec: Section, runs) -> None:
    rows = _known_place_rows(ctx, runs)
    sec.text(
        "Known place or new place: a map covers half of a run's places, and every frame of another run is "
        "localised against it (`hct.Localizer`, single frames and the sequence filter). Unlike the sequence "
        "section's known-place table, which accepts answers by their confidence when every place is mapped, "
        "half of the frames here are at places the map has never seen. A frame is at a known place when it is within "
        f"{NEW_PLACE_M} m of a mapping frame (demo), on a route segment the map drove (Pepper), or within the "
        "mapped stretch (Nordland; the 5 frames at its end count as neither). The decision is a threshold on "
        "the recognition's `confidence` (column 'score': `confidence` was not available and the best "
        "similarity was used). AP: average precision; R@100P: the recall of the best threshold with no "
        "new place called known (the loop-closure metric)."
    )
    sec.table(["case", "map nodes", "filter", "known", "new", "AP", "R@100P", "score"], rows)


def run(ctx: Context) -> Section:
    sec = Section("Loop closure and maps that grow")
    runs = _demo_runs(ctx)
    ctx.log("  loop closure on the demo tours")
    _closure_part(ctx, sec, runs)
    _recognition_part(ctx, sec, runs)
    ctx.log("  map growth")
    _growth_part(ctx, sec, runs)
    ctx.log("  closures on real runs")
    _false_closure_part(ctx, sec)
    ctx.log("  known place")
    _known_place_part(ctx, sec, runs)
    return sec
