"""Issue 17, round 7: the speed prior's lines over a longer window than the DP's
(docs/design.md, "Longer lines while the speed is sure"). Candidates E2 / E3 against
today, over the cached matrices of ``sequence_search.py``::

    HCT_SEQSEARCH_CACHE=/tmp/hct-seqspin PYTHONPATH=python:tests:docs/experiments \\
        python3 docs/experiments/long_lines.py 0 1 2 3

Not part of the package: a record of the experiment, kept to reproduce the table.
"""
import sys

import numpy as np

from sequence_search import cached, lines, prep, speed_estimate, today


def run_long(c, p, L, *, line_len, H=100):
    """Today's online search (DP over ``L`` rows, the speed prior), the prior's lines over
    the last ``line_len`` rows: per query frame 1 / 0 right / wrong (nan unscored)."""
    Z, gaps, ok, seg = p["Z"], p["gaps"], c["ok"], p["seg"]
    clock = np.cumsum(gaps)
    hist, hits = [], []
    for t in range(len(Z)):
        lo = max(0, t - L + 1)
        j = int(np.argmin(today(p, Z[lo:t + 1], gaps[lo:t + 1])))
        hist = (hist + [(int(clock[t]), j)])[-H:]
        s, sure = speed_estimate(hist, seg)
        if sure:
            la = max(0, t - line_len + 1)
            cost = lines(p, Z[la:t + 1], gaps[la:t + 1], slopes=s * np.array([0.8, 0.9, 1.0, 1.1, 1.2]))
            if np.isfinite(cost).any():
                j = int(np.argmin(cost))
        hits.append(float(ok[t, j]) if ok[t, j] >= 0 else np.nan)
    return np.array(hits)


def pct(h):
    return 100 * np.nanmean(h)


if __name__ == "__main__":
    L = 20
    rows = []
    for seed in [int(a) for a in sys.argv[1:]] or range(4):
        for c in cached(seed):
            if seed and c["set"].split(" [")[0].split(" ")[0] != "demo":
                continue
            p = prep(c)
            r = {k: run_long(c, p, L, line_len=n) for k, n in (("today", L), ("E2", 2 * L), ("E3", 3 * L))}
            out = {k: pct(h) for k, h in r.items()}
            halves = ""
            if "Nordland" in c["set"]:
                halves = "  " + "  ".join(f"{k} {pct(h[:600]):.1f}/{pct(h[600:]):.1f}" for k, h in r.items())
            rows.append((c["set"], out))
            print(f"{c['set']:55s} " + " ".join(f"{k} {v:5.1f}" for k, v in out.items()) + halves, flush=True)
    for k in ("E2", "E3"):
        d = np.array([o[k] - o["today"] for _, o in rows])
        worst = min(range(len(rows)), key=lambda i: d[i])
        print(f"{k}: mean change {d.mean():+.2f} over {len(rows)} sets, worst {d[worst]:+.2f} ({rows[worst][0]})")
