"""Issue 17 round 6: masks of weak census bits for the polar code (docs/design.md,
"Reliable bits: a mask of weak comparisons"). The polar bits are rebuilt in NumPy from
the core's exact cell values; a candidate changes only the localisation distances
(query frame against every mapping frame), which go through the same search as
``hct localize``'s defaults (``sequence_search.run_online``, length 20, speed prior).

Run from the repo root; prints one JSON line per demo set (percent right, sequence /
single frame, per candidate)::

    HCT_SEQSEARCH_CACHE=/tmp/hct-seqspin PYTHONPATH=python:tests:docs/experiments \\
        python3 docs/experiments/reliable_bits.py 0 1 2 3

Not part of the package: a record of the experiment.
"""
import json
import sys
from pathlib import Path

import numpy as np

from hct import _core
from hct.eval.common import Context
from hct.eval.sequence import cases

import sequence_search as S

BANDS, SECTORS = 4, 64


def bits_and_contrast(cells):
    """cells (2 channels x 4 bands, 64 sectors) -> bits and contrasts (14, 64) and the
    group of each row (channel, plane)."""
    rows, cons, groups = [], [], []
    for ch in range(2):
        c = cells[ch * BANDS:(ch + 1) * BANDS]
        az = c - np.roll(c, -1, axis=1)   # each cell against the next sector
        ra = c[:-1] - c[1:]               # against the next band outward
        for g, d in ((2 * ch, az), (2 * ch + 1, ra)):
            rows.append(d >= 0)
            cons.append(np.abs(d))
            groups += [g] * len(d)
    return np.concatenate(rows), np.concatenate(cons), np.array(groups)


def weights(con, groups, how):
    w = np.ones_like(con)
    for g in np.unique(groups):
        sel = groups == g
        v = con[sel]
        if how == "none":
            continue
        if how == "soft":
            med = np.median(v)
            w[sel] = np.minimum(1.0, v / med) if med > 0 else 1.0
        else:  # a fraction q of the weakest bits of the group masked
            q = float(how)
            cut = np.quantile(v, q)
            w[sel] = (v > cut).astype(float)  # ties at the cut count as weak
    return w


def distances(Bq, Wq, Bm, Wm):
    """Rotation-minimised weighted fractional Hamming distance, (queries x map)."""
    nq, nm = len(Bq), len(Bm)
    best = np.full((nq, nm), np.inf)
    a1 = (Wq * Bq).reshape(nq, -1)
    a0 = Wq.reshape(nq, -1)
    for s in range(SECTORS):
        bm = np.roll(Bm, s, axis=2)
        wm = np.roll(Wm, s, axis=2)
        b1 = (wm * bm).reshape(nm, -1)
        b0 = wm.reshape(nm, -1)
        num = a1 @ b0.T + a0 @ b1.T - 2 * (a1 @ b1.T)
        den = a0 @ b0.T
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.where(den > 0, num / den, 0.0)
        np.minimum(best, d, out=best)
    return best


def codes(images, lay, how):
    B, W = [], []
    for img in images:
        b, con, groups = bits_and_contrast(_core.census_cells(lay, img, "mean+rg"))
        B.append(b.astype(float))
        W.append(weights(con, groups, how))
    return np.array(B), np.array(W)


CANDIDATES = {"today": "none", "M25": "0.25", "M50": "0.5", "W": "soft"}


def main(seeds):
    for seed in seeds:
        ctx = Context(data_dir=None, img_dir=S.CACHE / "img", quick=False, seed=seed, log=lambda *_: None)
        demo_cases = cases(ctx)
        cached = [c for c in S.cached(seed) if c["set"].startswith("demo")]
        for case, c in zip(demo_cases, cached):
            m = case.map
            ring = m.settings.mask
            h, w = case.map_images[0].shape[:2]
            lay = _core.polar_layout(w, h, tuple(ring.center), ring.inner, ring.outer, BANDS, SECTORS)
            row = dict(set=c["set"])
            for name, how in CANDIDATES.items():
                Bm, Wm = codes(case.map_images, lay, how)
                Bq, Wq = codes(case.query_images, lay, how)
                D = distances(Bq, Wq, Bm, Wm)
                if name == "today":
                    err = float(np.max(np.abs(D - c["D"])))
                    assert err < 1e-9, f"prototype does not reproduce hct's distances ({err})"
                cc = dict(c, D=D)
                p = S.prep(cc)
                seq = S.run_online(cc, p, 20, prior=True)[0]
                ok = c["ok"]
                single = np.array([float(ok[t, j]) if ok[t, j] >= 0 else np.nan
                                   for t, j in enumerate(np.argmin(D, axis=1))])
                row[name] = [round(100 * float(np.nanmean(seq)), 2), round(100 * float(np.nanmean(single)), 2)]
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or range(4))
