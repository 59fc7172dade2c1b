"""Issue 17, round 7: the speed prior's lines over a longer window than the DP's
(docs/design.md, "Longer lines while the speed is sure"). Candidates E2 / E3 against
today, over the cached matrices of ``sequence_search.py``::

    HCT_SEQSEARCH_CACHE=/tmp/hct-seq7 PYTHONPATH=python:tests:docs/experiments \\
        python3 docs/experiments/long_lines.py 0 1 2 3

Not part of the package: a record of the experiment, kept to reproduce the table.
"""
import sys

import numpy as np

from sequence_search import cached, prep, run_online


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
            r = {k: run_online(c, p, L, line_len=n)[0] for k, n in (("today", L), ("E2", 2 * L), ("E3", 3 * L))}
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
