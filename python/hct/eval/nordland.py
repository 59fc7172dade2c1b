"""Nordland dev slice (season): single winter frames against every summer frame, right
within +-2 frames, for each code kind that applies (the grid census, the hull census)
next to SeqSLAM's single-image matcher (sum of absolute differences of the
patch-normalised 64x32 image). Blank and tunnel frames are scored apart."""

from __future__ import annotations

import numpy as np

import hct

from . import baselines as B
from . import metrics as M
from .common import Context, Timer
from .datasets import load_nordland
from .report import Section

#: Issue 16's target for the default grid code (single frame R@1).
TARGET_R1 = 0.50
#: The grid default before issue 16, kept as a row to show the change.
OLD_GRID = {"cols": 24, "rows": 12, "planes": ((1, 0),), "stat": "opponent"}


def _row(name, S, pos, nbytes, ms, blank_S=None, blank_pos=None):
    row = [name, f"{M.recall_at_k(S, pos, 1):.3f}", f"{M.recall_at_k(S, pos, 5):.3f}",
           f"{M.top1_pr_auc(S, pos):.3f}"]
    row.append("-" if blank_S is None else f"{M.recall_at_k(blank_S, blank_pos, 1):.3f}")
    return row + [f"{nbytes:,.0f}", f"{ms:.2f}"]


def run(ctx: Context) -> Section:
    sec = Section("Seasons: Nordland, winter against summer (single frames)")
    if ctx.data_dir is None or not (ctx.data_dir / "nordland" / "summer").is_dir():
        sec.text("Skipped: the Nordland data folder was not found.")
        return sec
    nl = ctx.memo(("nordland", ctx.quick), lambda: load_nordland(ctx.data_dir, limit=300 if ctx.quick else None))
    n = len(nl.names)
    keep = np.flatnonzero(~nl.blank)
    blank = np.flatnonzero(nl.blank)
    pos = [nl.positives(int(i)) for i in keep]
    bpos = [nl.positives(int(i)) for i in blank]
    rows = []

    def add(name, sim, nbytes, seconds):
        S = sim(keep)
        bS = sim(blank) if len(blank) else None
        rows.append(_row(name, S, pos, nbytes, 1000 * seconds, bS, bpos))
        sec.data[name] = {"R@1": M.recall_at_k(S, pos, 1), "R@5": M.recall_at_k(S, pos, 5)}

    def census(name, kind, opts):
        with Timer() as t:
            db = [hct.encode_image(im, kind=kind, **opts) for im in nl.summer]
            qs = [hct.encode_image(im, kind=kind, **opts) for im in nl.winter]
        idx = hct.Index(db)

        def sim(which):
            ids, d = idx.search_batch([qs[i] for i in which], k=n)
            S = np.empty((len(which), n))
            # per query's own unit (its weight total), so that confidences compare across queries
            unit = np.array([qs[i].weight_total for i in which], float)[:, None]
            np.put_along_axis(S, np.asarray(ids), -np.asarray(d, float) / unit, axis=1)
            return S

        add(name, sim, np.mean([len(bytes(c)) for c in db]), t.seconds / (2 * n))

    from hct.codes import grid

    census(f"grid code (default: {_describe(grid.DEFAULTS)})", "grid", {})
    if _describe(OLD_GRID) != _describe(grid.DEFAULTS):
        census(f"grid code, the default before issue 16 ({_describe(OLD_GRID)})", "grid", OLD_GRID)
    census("grid code, structure 24x12 both planes (the issue's recipe)", "grid",
           {"stat": "structure", "planes": ((1, 0), (0, 1))})

    for patch in (8, 16):  # 8 px: OpenSeqSLAM's default patch side
        with Timer() as t:
            pd = np.array([B.patch_normalised(im, patch=patch) for im in nl.summer])
            pq = np.array([B.patch_normalised(im, patch=patch) for im in nl.winter])
        add(f"SeqSLAM single image: SAD of the 64x32 image, patch-normalised in {patch} px patches (2,048 floats)",
            lambda which, pq=pq, pd=pd: -B.sad_matrix(pq[which], pd), pd[0].size * 4, t.seconds / (2 * n))

    with Timer() as t:
        hd = [hct.encode(*hct.extract(im)) for im in nl.summer]
        hq = [hct.encode(*hct.extract(im)) for im in nl.winter]
    add("hull census (SIFT keypoints, 2 layers)",
        lambda which: np.array([[hct.similarity(hq[i], b) for b in hd] for i in which]),
        np.mean([len(bytes(c)) for c in hd]), t.seconds / (2 * n))

    sec.text(
        f"The dev slice `nordland/` (PROVENANCE.txt): {n} frame-aligned pairs, 64x32. Each winter frame is a "
        f"query against all {n} summer frames; right when the best is within +-2 frames. {len(keep)} queries "
        f"score; the {len(blank)} whose summer frame is blank or a tunnel (gray mean < 40 or std < 15) are "
        "scored apart (last R@1 column). PR-AUC: the best match's similarity as the confidence (VPR-Bench). "
        f"Chance R@1 = {M.chance_recall_at_k(n, pos, 1):.3f}. Bytes per frame; encode ms per frame. "
        "The panorama and polar kinds do not apply (a forward camera). Sequence matching is not used here."
    )
    sec.table(["method", "R@1", "R@5", "PR-AUC", "R@1 blank/tunnel", "bytes", "encode ms"], rows)
    first = rows[0]
    ok = float(first[1]) >= TARGET_R1
    sec.text(f"Target (issue 16): default grid code R@1 >= {TARGET_R1:.2f}: **{'met' if ok else 'missed'}** "
             f"({first[1]}).")
    return sec


def _describe(o: dict) -> str:
    from .common import describe_options

    return describe_options("grid", o)
