"""TSUNAMI street panoramas (real, 100 places at two times, large structural change):
place recognition with every query turned by a random heading, for every code kind
that applies, next to descriptor matching, pHash with cyclic shift and the hull code."""

from __future__ import annotations

import numpy as np

import hct

from . import baselines as B
from . import metrics as M
from .common import Context, Timer
from .report import Section


def _load(ctx: Context, limit: int | None):
    import cv2

    root = ctx.data_dir / "tsunami"
    names = sorted(p.name for p in (root / "t0").glob("*.jpg"))[:limit]
    db = [cv2.imread(str(root / "t0" / n)) for n in names]
    q = [cv2.imread(str(root / "t1" / n)) for n in names]
    return names, db, q


def _scores_row(name, S, n_bytes, t_enc):
    n = S.shape[0]
    pos = [[i] for i in range(n)]
    same = [S[i, i] for i in range(n)]
    diff = [S[i, j] for i in range(n) for j in range(n) if i != j]
    return [name, f"{M.recall_at_k(S, pos, 1):.2f}", f"{M.recall_at_k(S, pos, 5):.2f}",
            f"{M.roc_auc(same, diff):.3f}", f"{n_bytes:,.0f}", f"{1000 * t_enc:.1f}"]


def run(ctx: Context) -> Section:
    sec = Section("Panoramas after a disaster (TSUNAMI, random heading)")
    if ctx.data_dir is None or not (ctx.data_dir / "tsunami" / "t0").is_dir():
        sec.text("Skipped: the TSUNAMI data folder was not found.")
        return sec
    limit = 12 if ctx.quick else None
    names, db, q = ctx.memo(("tsunami", limit), lambda: _load(ctx, limit))
    rng = np.random.default_rng(ctx.seed)
    rolls = rng.integers(0, db[0].shape[1], len(q))
    # A revisit faces any direction: each query is turned by a random whole-pixel heading.
    q = [np.ascontiguousarray(np.roll(im, int(r), axis=1)) for im, r in zip(q, rolls)]
    n = len(names)
    rows = []

    def census(kind, label, **opts):
        with Timer() as t:
            cd = [hct.encode_image(im, kind=kind, **opts) for im in db]
            cq = [hct.encode_image(im, kind=kind, **opts) for im in q]
        S = np.array([[hct.similarity(a, b) for b in cd] for a in cq])
        rows.append(_scores_row(label, S, np.mean([len(bytes(c)) for c in cd]), t.seconds / (2 * n)))

    from hct.codes import panorama

    d = panorama.DEFAULTS
    census("panorama", f"panorama code (default: {d['sectors']}x{d['bands']} {d['stat']}, rows "
                       f"{d['rows'][0]:.2f}-{d['rows'][1]:.2f})")
    if (d["sectors"], d["bands"], d["stat"], d["rows"]) != (32, 5, "structure", (64 / 224, 1.0)):
        census("panorama", "panorama code, the default before issue 16 (32x5 structure, rows 0.29-1.00)",
               sectors=32, bands=5, stat="structure", rows=(64 / 224, 1.0))
    census("panorama", "panorama code, 64x6 gray means, full height", sectors=64, bands=6, stat="mean",
           rows=(0.0, 1.0))
    census("grid", "grid code (no heading invariance)")
    extracted = {}  # detector -> (db, query) keypoints and descriptors, and the seconds they took

    def extract(det):
        if det not in extracted:
            with Timer() as t:
                kd, kq = [hct.extract(im, detector=det) for im in db], [hct.extract(im, detector=det) for im in q]
            extracted[det] = kd, kq, t.seconds
        return extracted[det]

    # the hull code and SIFT matching use the same keypoints: extracted once, timed once, counted in both rows
    kd, kq, t_x = extract(hct.DEFAULT_DETECTOR)
    with Timer() as t:
        hd, hq = [hct.encode(*k) for k in kd], [hct.encode(*k) for k in kq]
    S = np.array([[hct.similarity(a, b) for b in hd] for a in hq])
    rows.append(_scores_row(f"hull census ({hct.DEFAULT_DETECTOR.upper()} keypoints, 2 layers)", S,
                            np.mean([len(bytes(c)) for c in hd]), (t_x + t.seconds) / (2 * n)))
    pd, t_hash = B.phash(db)
    pq, _ = B.phash(q)
    rows.append(_scores_row("pHash 64 bit, cyclic shift", -B.cyclic_hamming_matrix(pq, pd).astype(float), 8, t_hash))
    for det in ("sift",) if ctx.quick else ("sift", "kaze"):
        kd, kq, t_x = extract(det)
        fd, fq = [k[1] for k in kd], [k[1] for k in kq]
        S, _ = B.match_matrix(fq, fd)
        nbytes = np.mean([0 if d is None else d.nbytes for d in fd])
        rows.append(_scores_row(f"{det.upper()} ratio-test matching ({B.RATIO})", S, nbytes, t_x / (2 * n)))
    sec.text(
        f"{n} places; `t0` is the database and each `t1` image, turned by a random heading (a cyclic roll of "
        f"its columns by a whole number of pixels, seed {ctx.seed}), is a query. R@K: the true place among the "
        f"K most similar; AUC: same place against different places. Chance R@1 = {1 / n:.2f}. Bytes per "
        "image: the code, or the float descriptors for matching. Encode: milliseconds per image (for "
        "matching: extraction only; the matching itself is not counted)."
    )
    sec.table(["method", "R@1", "R@5", "AUC", "bytes / image", "encode ms"], rows)
    return sec
