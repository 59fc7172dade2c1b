"""The grid kind's scene-change threshold, by the rule of docs/design.md ("The grid kind's
scene-change threshold"): per ordinary-camera run, the midpoint between the median
similarity of consecutive frames and the median similarity of frames far apart; the
default is the mean of the runs' midpoints. Node counts follow, reported, not chosen by."""

from __future__ import annotations

import numpy as np

import hct
from hct.scene import DEFAULT_MIN_GAP, DEFAULT_MIN_SIMILARITY

from . import devsets
from .common import code_bits, hamming_matrix
from .datasets import _read, load_corridor, load_nordland, pepper_routes
from .grid2 import query_weighted
from .report import Section

__all__ = ["levels", "runs", "choose", "run"]


def levels(codes) -> tuple[float, float, int]:
    """(median similarity of consecutive codes, median of pairs ``gap`` or more apart, gap)."""
    b = np.stack([code_bits(c) for c in codes])
    n, nbits = b.shape
    if codes[0].weighted:
        # the later frame is the query, as in the scene detector: sim[i, j] weighs frame j's bits
        sim = (1.0 - query_weighted(b, np.stack([c.weights for c in codes]), b)).T
    else:
        sim = 1.0 - hamming_matrix(b, b) / nbits
    gap = 50 if n >= 60 else 25
    iu = np.triu_indices(n, k=gap)
    return float(np.median(np.diag(sim, 1))), float(np.median(sim[iu])), gap


def runs(ctx) -> list[tuple[str, list]]:
    """The ordinary-camera runs of consecutive frames that are present, as (name, images)."""
    out = []
    d = ctx.data_dir
    if d is not None and (d / "pepper" / "offlinetest" / "imgs").is_dir():
        paths = sorted(p for p in (d / "pepper" / "offlinetest" / "imgs").iterdir() if p.suffix.lower() in (".png", ".jpg"))
        out.append(("Pepper offlinetest/imgs", [_read(p) for p in paths[:80 if ctx.quick else None]]))
    routes = pepper_routes(ctx)
    if routes is not None:
        out.append(("Pepper forward route", [i.image for i in routes[3]]))
    if d is not None and (d / "corridor" / "ref").is_dir():
        out.append(("Corridor ref", [i.image for i in load_corridor(d, limit=40 if ctx.quick else None).refs]))
    if d is not None and (d / "nordland" / "summer").is_dir():
        nl = ctx.memo(("nordland", ctx.quick), lambda: load_nordland(d, limit=300 if ctx.quick else None))
        out.append(("Nordland summer", nl.summer))
    night = devsets.night(ctx)
    if night is not None:
        out.append(("demo mapping tour, 90-degree views", night.db))
    return out


def choose(ctx) -> dict:
    """Per run its levels and midpoint, and the rule's threshold (mean of the midpoints)."""
    rows = []
    for name, images in runs(ctx):
        codes = [hct.encode_image(im, kind="grid") for im in images]
        s, u, gap = levels(codes)
        rows.append(dict(run=name, frames=len(codes), s=s, u=u, gap=gap, mid=(s + u) / 2, codes=codes))
    value = round(float(np.mean([r["mid"] for r in rows])), 2) if rows else None
    return dict(rows=rows, value=value)


def _nodes(codes, threshold: float) -> int:
    det = hct.SceneChangeDetector(criterion="distance", min_similarity=threshold, min_gap=DEFAULT_MIN_GAP)
    for c in codes:
        det.update(c)
    return len(det.changes)


def _agree(value: float, now: float, quick: bool) -> str:
    if abs(value - now) < 1e-9:
        return ", the same"
    return "; a quick run uses subsets of the runs" if quick else "; they differ: re-choose"


def run(ctx) -> Section:
    sec = Section("The grid kind's scene-change threshold")
    res = ctx.memo(("map threshold",), lambda: choose(ctx))
    if not res["rows"]:
        sec.text("No ordinary-camera run found: skipped.")
        return sec
    now = DEFAULT_MIN_SIMILARITY["grid"]
    sec.text("Rule (docs/design.md): per run, `s` = median similarity of consecutive frames and `u` = median "
          "similarity of frame pairs at least `gap` frames apart (default grid code); the midpoint "
          "`(s + u) / 2` is halfway from the next frame to an unrelated one. The default is the mean of the "
          f"midpoints, rounded to 2 decimals: **{res['value']:.2f}** (the library's default: {now:.2f}"
          f"{_agree(res['value'], now, ctx.quick)}). Node counts with "
          f"`hct map`'s detector (`distance`, minimum gap {DEFAULT_MIN_GAP}) follow the choice.")
    old = 0.58
    rows = [[r["run"], r["frames"], f"{r['s']:.3f}", f"{r['u']:.3f} (gap {r['gap']})", f"{r['mid']:.3f}",
             _nodes(r["codes"], old), _nodes(r["codes"], res["value"])] for r in res["rows"]]
    sec.table(["run", "frames", "s: consecutive", "u: far apart", "midpoint",
               f"nodes at {old:.2f} (old)", f"nodes at {res['value']:.2f}"], rows)
    return sec
