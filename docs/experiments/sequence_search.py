"""Issue 17 (seq2): NumPy prototypes of sequence searches with a velocity state,
against today's DP, on every case of ``hct.eval.sequence.cases`` (docs/design.md,
"Sequence search with a velocity state: tried, not adopted").

Run from the repo root (minutes; the distance matrices are cached in
$HCT_SEQSEARCH_CACHE, default /tmp/hct-seqsearch)::

    PYTHONPATH=python:tests nice -n 5 python3 docs/experiments/sequence_search.py

Round 2 (seqprior: the online speed prior P, online column normalisation Q, P+Q;
docs/design.md, "Sequence search with an online speed prior")::

    PYTHONPATH=python:tests nice -n 5 python3 docs/experiments/sequence_search.py round2

Round 4 (seqspin: hold, a hysteresis on the answer, H1-H3; docs/design.md, "Sequence
filter on spins")::

    PYTHONPATH=python:tests nice -n 5 python3 docs/experiments/sequence_search.py round4

Not part of the package: a record of the experiment, kept to reproduce the table.
"""
import json
import os
import pickle
import sys
import types
from pathlib import Path

import numpy as np

from reference import seq_normalise, seq_transitions  # tests/reference.py

CACHE = Path(os.environ.get("HCT_SEQSEARCH_CACHE", "/tmp/hct-seqsearch"))
INF = np.inf
def prep(c):
    seg, jump = seq_transitions(c["nodes"], c["sessions"], c["edges"])
    I, J = np.nonzero(jump)
    Z = np.stack([seq_normalise(d) for d in c["D"]])
    idx = c["index"]
    gaps = np.concatenate([[1], np.maximum(1, np.diff(idx))])
    return dict(seg=seg, I=I, J=J, Z=Z, gaps=gaps, M=Z.shape[1])


def jump_in(p, best):
    out = np.full(p["M"], INF)
    if len(p["I"]):
        np.minimum.at(out, p["J"], best[p["I"]])
    return out


def shift(a, s, seg):
    """out[j] = a[j - s] if j - s is in j's segment, else inf."""
    M = len(a)
    out = np.full(M, INF)
    if s == 0:
        return a.copy()
    if abs(s) >= M:
        return out
    if s > 0:
        out[s:] = a[:-s]
        bad = np.zeros(M, bool); bad[s:] = seg[s:] != seg[:-s]
    else:
        out[:s] = a[-s:]
        bad = np.zeros(M, bool); bad[:s] = seg[:s] != seg[-s:]
    out[bad] = INF
    return out


def today(p, rows, gaps, max_step=2):
    """The current DP (docs/design.md), windowed minima by shifts."""
    seg = p["seg"]
    fwd = rows[0].copy(); bwd = rows[0].copy()
    for k in range(1, len(rows)):
        w = max_step * gaps[k]
        j = jump_in(p, np.minimum(fwd, bwd))
        f_in = np.min([shift(fwd, s, seg) for s in range(0, w + 1)], axis=0)
        b_in = np.min([shift(bwd, -s, seg) for s in range(0, w + 1)], axis=0)
        fwd = rows[k] + np.minimum(f_in, j)
        bwd = rows[k] + np.minimum(b_in, j)
    return np.minimum(fwd, bwd)


def velocity(p, rows, gaps, *, speeds=2, lam=0.5, rate=None):
    """Velocity-state DP: state (unit, v), v in -speeds..speeds mapping frames per query
    frame; a step moves v*gap frames; changing v by dv costs lam*|dv| (|dv| <= rate if
    rate); a jump lands with any velocity at no cost."""
    seg = p["seg"]
    V = range(-speeds, speeds + 1)
    C = {v: rows[0].copy() for v in V}
    for k in range(1, len(rows)):
        g = gaps[k]
        best = np.min(list(C.values()), axis=0)
        j = jump_in(p, best)
        new = {}
        for v in V:
            prev = np.min([C[u] + lam * abs(v - u) for u in V if rate is None or abs(v - u) <= rate], axis=0)
            new[v] = rows[k] + np.minimum(shift(prev, v * g, seg), j)
        C = new
    return np.min(list(C.values()), axis=0)


def run(c, p, search, L, **kw):
    Z, gaps, ok = p["Z"], p["gaps"], c["ok"]
    hits = []
    for t in range(len(Z)):
        lo = max(0, t - L + 1)
        cost = search(p, Z[lo:t + 1], gaps[lo:t + 1], **kw)
        j = int(np.argmin(cost))
        if ok[t, j] >= 0:
            hits.append(ok[t, j])
    return float(np.mean(hits))


def lines(p, rows, gaps, *, slopes):
    """SeqSLAM's search: straight lines ending at each unit, the unit of row k at
    j - round(s * query frames elapsed since row k), inside j's segment; no jumps."""
    seg = p["seg"]
    n = len(rows)
    back = np.concatenate([np.cumsum(gaps[1:][::-1])[::-1], [0]])  # frames from row k to the last
    best = np.full(p["M"], INF)
    for s in slopes:
        tot = np.zeros(p["M"])
        for k in range(n):
            tot += shift(rows[k], int(np.round(s * back[k])), seg)
        best = np.minimum(best, tot)
    return best


def smooth(p, rows, gaps, *, q=5, vmax=2, lam=0.0):
    """Fractional-velocity DP: position in 1/q mapping frames, velocity v/q with
    |v| <= vmax*q; per query frame the velocity changes by at most 1/q (cost lam);
    position advances v*gap/q; a unit's cost is its row's z-score; jumps land at a
    unit's first sub-position with any velocity."""
    seg = np.repeat(p["seg"], q)
    M = p["M"]
    V = np.arange(-vmax * q, vmax * q + 1)
    C = np.tile(np.repeat(rows[0], q), (len(V), 1))
    for k in range(1, len(rows)):
        g = gaps[k]
        unit_best = C.min(axis=0).reshape(M, q).min(axis=1)
        j = jump_in(p, unit_best)
        A = C.copy()
        A[1:] = np.minimum(A[1:], C[:-1] + lam)
        A[:-1] = np.minimum(A[:-1], C[1:] + lam)
        r = np.repeat(rows[k], q)
        new = np.empty_like(C)
        for a, v in enumerate(V):
            new[a] = shift(A[a], int(v * g), seg)
        new[:, ::q] = np.minimum(new[:, ::q], j[None, :])
        C = new + r[None, :]
    return C.min(axis=0).reshape(M, q).min(axis=1)


def cached(seed):
    """Distance matrix, map structure and a right/wrong/unscored table per case."""
    f = CACHE / f"cases{seed}.pkl"
    if f.exists():
        return pickle.loads(f.read_bytes())
    from hct.eval.common import Context
    from hct.eval.sequence import cases
    from hct.sequence import UnitDistances

    from hct._datadir import default_data_dir

    data = default_data_dir() if seed == 0 else None  # real data once; demo for every seed
    out = []
    for c in cases(Context(data_dir=data, img_dir=CACHE / "img", quick=False, seed=seed)):
        m = c.map
        ud = UnitDistances(m.frame_codes)
        D = np.stack([ud(q.code) for q in c.queries])
        nodes = np.asarray(m.assignment)
        ok = np.zeros(D.shape, dtype=np.int8)  # 1 right, 0 wrong, -1 not scored
        labels = np.array([m.nodes[n].label for n in nodes], dtype=object)
        for i, q in enumerate(c.queries):
            if c.group in ("demo", "Pepper"):
                ok[i] = labels == q.label
            elif c.judge(types.SimpleNamespace(map_frame=0), i) is None:
                ok[i] = -1
            else:
                ok[i] = [bool(c.judge(types.SimpleNamespace(map_frame=j), i)) for j in range(D.shape[1])]
        out.append(dict(set=f"{c.test} [{c.code}] s{seed}", D=D, nodes=nodes, ok=ok, edges=list(m.edges),
                        sessions=np.asarray([fr.session for fr in m.frames]),
                        index=np.asarray([q.index for q in c.queries])))
    CACHE.mkdir(parents=True, exist_ok=True)
    f.write_bytes(pickle.dumps(out))
    return out


def column_normalised(Z, pseudo=10):
    """Q: each row's z-scores standardised per unit against that unit's running mean and
    variance over the rows so far (the current one included), shrunk to (0, 1) with
    ``pseudo`` rows."""
    n = np.arange(1, len(Z) + 1)[:, None] + pseudo
    mu = np.cumsum(Z, axis=0) / n
    var = (np.cumsum(Z * Z, axis=0) + pseudo) / n - mu * mu
    return (Z - mu) / np.sqrt(var)


def speed_estimate(hist, seg, *, lag=10, need=50, agree=0.6, band=0.2, lo=0.3, hi=2.0):
    """P's estimate from the DP's last answers ``hist`` = [(query index, unit)]: the
    median local speed over ``lag`` pushes; (speed, sure)."""
    v = [(j - jk) / max(1, i - ik) for (ik, jk), (i, j) in zip(hist[:-lag], hist[lag:]) if seg[j] == seg[jk]]
    if len(v) < need:
        return None, False
    v = np.asarray(v)
    s = float(np.median(v))
    sure = np.mean(np.abs(v - s) <= band * abs(s)) >= agree and lo <= abs(s) <= hi
    return s, bool(sure)


def run_online(c, p, L, *, prior=True, columns=False, H=100, line_len=None):
    """Stateful candidates P / Q / P+Q: per query frame, 1 / 0 right / wrong (nan unscored),
    and whether P's estimate was sure. ``line_len``: rows the prior's lines sum (default
    ``L``; round 7's candidates read more)."""
    Z = column_normalised(p["Z"]) if columns else p["Z"]
    gaps, ok, seg = p["gaps"], c["ok"], p["seg"]
    clock = np.cumsum(gaps)  # query frames elapsed: repeated or decreasing indices count as one
    hist, hits, sure_at = [], [], []
    for t in range(len(Z)):
        lo = max(0, t - L + 1)
        j = int(np.argmin(today(p, Z[lo:t + 1], gaps[lo:t + 1])))
        sure = False
        if prior:
            hist = (hist + [(int(clock[t]), j)])[-H:]
            s, sure = speed_estimate(hist, seg)
            if sure:
                la = max(0, t - (line_len or L) + 1)
                cost = lines(p, Z[la:t + 1], gaps[la:t + 1], slopes=s * np.array([0.8, 0.9, 1.0, 1.1, 1.2]))
                sure = bool(np.isfinite(cost).any())  # no line fits: the DP's answer
                j = int(np.argmin(cost)) if sure else j
        hits.append(float(ok[t, j]) if ok[t, j] >= 0 else np.nan)
        sure_at.append(sure)
    return np.array(hits), np.array(sure_at)


def run_frames(c, p, search, L, **kw):
    """Per query frame, 1 / 0 right / wrong (nan unscored), for a stateless search."""
    Z, gaps, ok = p["Z"], p["gaps"], c["ok"]
    out = []
    for t in range(len(Z)):
        lo = max(0, t - L + 1)
        j = int(np.argmin(search(p, Z[lo:t + 1], gaps[lo:t + 1], **kw)))
        out.append(float(ok[t, j]) if ok[t, j] >= 0 else np.nan)
    return np.array(out)


def hold(p, cost, g, a, gap, n, delta, max_step=2):
    """Round 4's hysteresis: the cheapest unit one DP step from the previous answer ``a``
    answers unless the cheapest end ``g`` beats it by more than ``delta`` a row."""
    if a is None:
        return g
    seg = p["seg"]
    M = p["M"]
    idx = np.arange(M)
    reach = (seg == seg[a]) & (np.abs(idx - a) <= max_step * gap)
    reach[p["J"][p["I"] == a]] = True
    local = np.where(reach, cost, INF)
    j = int(np.argmin(local))
    if np.isfinite(local[j]) and local[j] <= cost[g] + delta * n:
        return j
    return g


def run_hold(c, p, L, *, delta, dp_only=False, H=100):
    """run_online(prior=True) with round 4's hold on the answer: per query frame 1 / 0 / nan."""
    Z, gaps, ok, seg = p["Z"], p["gaps"], c["ok"], p["seg"]
    clock = np.cumsum(gaps)
    hist, hits, a = [], [], None
    for t in range(len(Z)):
        lo = max(0, t - L + 1)
        cost = today(p, Z[lo:t + 1], gaps[lo:t + 1])
        j = int(np.argmin(cost))
        hist = (hist + [(int(clock[t]), j)])[-H:]  # the estimator reads the DP's own answers
        s, sure = speed_estimate(hist, seg)
        if sure:
            lc = lines(p, Z[lo:t + 1], gaps[lo:t + 1], slopes=s * np.array([0.8, 0.9, 1.0, 1.1, 1.2]))
            sure = bool(np.isfinite(lc).any())
            if sure:
                cost, j = lc, int(np.argmin(lc))
        a = j if (sure and dp_only) else hold(p, cost, j, a, int(gaps[t]) if t else 1, t + 1 - lo, delta)
        hits.append(float(ok[t, a]) if ok[t, a] >= 0 else np.nan)
    return np.array(hits)


ROUND4 = {"H1": dict(delta=0.25), "H2": dict(delta=0.1), "H3": dict(delta=0.25, dp_only=True)}


def round4(seeds=range(4)):
    """Issue 17 round 4 (docs/design.md, "Sequence filter on spins"): one JSON line per set,
    percent right at length 20 with the speed prior."""
    for seed in seeds:
        for c in cached(seed):
            p = prep(c)
            res = {"today": run_online(c, p, 20, prior=True)[0]}
            res.update({n: run_hold(c, p, 20, **kw) for n, kw in ROUND4.items()})
            row = dict(set=c["set"])
            for n, h in res.items():
                row[n] = round(100 * float(np.nanmean(h)), 2)
                if "Nordland" in c["set"]:
                    row[n + " first/second 600"] = [round(100 * float(np.nanmean(h[:600])), 2),
                                                    round(100 * float(np.nanmean(h[600:])), 2)]
            print(json.dumps(row), flush=True)


ROUND2 = {"P": dict(prior=True), "Q": dict(prior=False, columns=True), "P+Q": dict(prior=True, columns=True)}


def round2():
    """Issue 17 round 2 (docs/design.md, "online speed prior"): one JSON line per set."""
    for seed in range(4):
        for c in cached(seed):
            p = prep(c)
            res = {"today": (run_frames(c, p, today, 10), None)}
            res.update({n: run_online(c, p, 10, **kw) for n, kw in ROUND2.items()})
            row = dict(set=c["set"])
            for n, (h, sure) in res.items():
                row[n] = float(np.nanmean(h))
                if "Nordland" in c["set"]:
                    row[n + " first/second 600"] = [float(np.nanmean(h[:600])), float(np.nanmean(h[600:]))]
                if sure is not None and "P" in n:
                    row[n + " sure"] = float(np.mean(sure))
            print(json.dumps(row), flush=True)


SEARCHES = {
    "today": (today, {}),
    **{f"A lam={lam}": (velocity, dict(lam=lam)) for lam in (0.25, 0.5, 1.0, 2.0)},
    **{f"B lam={lam}": (smooth, dict(lam=lam)) for lam in (0.0, 0.25)},
    "C lines +-0.8..1.2": (lines, dict(slopes=np.r_[np.arange(-1.2, -0.79, 0.1), np.arange(0.8, 1.201, 0.1)])),
    "lines -2..2/0.25": (lines, dict(slopes=np.arange(-2, 2.01, 0.25))),
    "lines 0.8..1.2": (lines, dict(slopes=np.arange(0.8, 1.201, 0.1))),
}

if __name__ == "__main__":
    if sys.argv[1:2] == ["round4"]:
        round4([int(a) for a in sys.argv[2:]] or range(4))
        sys.exit()
    if sys.argv[1:] == ["round2"]:
        round2()
        sys.exit()
    for seed in range(4):
        for c in cached(seed):
            p = prep(c)
            print(json.dumps(dict(set=c["set"], **{n: run(c, p, f, 10, **kw) for n, (f, kw) in SEARCHES.items()})),
                  flush=True)
