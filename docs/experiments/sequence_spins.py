"""Issue 17 round 4: where the sequence filter's defaults (length 20, speed prior) go
wrong on the demo's tours with spins (docs/design.md, "Sequence filter on spins").

For each wrong frame of a demo case: the query's pose, the answer (mapping frame, its
pose, its node's label), the nearest mapping frame by pose, the rank and z-score of
that frame in the query's own row, and the best path cost at the answer against the
best path cost at any right mapping frame. Run from the repo root::

    PYTHONPATH=python:tests:docs/experiments python3 docs/experiments/sequence_spins.py 2 "night + spins"

Not part of the package: a record of the diagnosis.
"""
import sys

import numpy as np

from hct import _core
from hct.eval.common import Context
from hct.eval.datasets import demo
from hct.sequence import DEFAULT_LENGTH, DEFAULT_MAX_STEP

import sequence_search as S  # the harness's cached cases (HCT_SEQSEARCH_CACHE)


def spin_mask(poses, eps=1e-3):
    """Frames of a turn on the spot: no translation since the previous or to the next frame."""
    step = np.r_[np.inf, np.hypot(*np.diff(poses[:, :2], axis=0).T)]
    nxt = np.r_[step[1:], np.inf]
    return (step < eps) | (nxt < eps)


def diagnose(seed, which="night + spins", out=print):
    c = next(c for c in S.cached(seed) if c["set"].startswith(f"demo day -> {which} [") and c["set"].endswith(f"s{seed}"))
    d = demo(Context(data_dir=None, img_dir=S.CACHE / "img", quick=False, seed=seed, log=lambda *_: None))
    light = which.replace(" + spins", "+spin")
    mp = np.array([f.pose for f in d.mapping])
    qp = np.array([f.pose for f in d.frames(light)])
    qlab = [f.label for f in d.frames(light)]
    mlab = np.array([f.label for f in d.mapping])
    spin = spin_mask(qp)
    p = S.prep(c)
    f = _core.SequenceFilter([int(n) for n in c["nodes"]], [int(s) for s in c["sessions"]], c["edges"],
                             int(c["nodes"].max()) + 1, length=DEFAULT_LENGTH, max_step=DEFAULT_MAX_STEP,
                             speed_prior=True)
    wrong = []
    out(f"seed {seed} {which}: {len(qp)} frames, {spin.sum()} on the spot")
    out("t | spin | query (x, y) room | answer j (x, y) node-room, m from query | nearest j, m | nearest's z, rank "
        "| row min z | cost answer / best right")
    for t in range(len(qp)):
        f.push(np.ascontiguousarray(c["D"][t], dtype=np.float64), 1)
        cost = np.asarray(f.costs())
        j = int(np.argmin(cost))
        if c["ok"][t, j] == 1:
            continue
        wrong.append(t)
        dist = np.hypot(*(mp[:, :2] - qp[t, :2]).T)
        near = int(np.argmin(dist))
        z = p["Z"][t]
        rank = int((z < z[near]).sum())
        right = c["ok"][t] == 1
        best_right = float(cost[right].min()) if right.any() else np.inf
        out(f"{t} | {'spin' if spin[t] else '-'} | ({qp[t,0]:.2f}, {qp[t,1]:.2f}) {qlab[t]} | {j} ({mp[j,0]:.2f}, "
            f"{mp[j,1]:.2f}) {mlab[j]}, {dist[j]:.2f} | {near}, {dist[near]:.2f} | {z[near]:+.2f}, {rank} | "
            f"{z.min():+.2f} | {cost[j]:.1f} / {best_right:.1f}{' (lines)' if f.speed is not None else ''}")
    out(f"wrong {len(wrong)} of {len(qp)}; on the spot {int(spin[wrong].sum())}")
    return wrong


if __name__ == "__main__":
    diagnose(int(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else "night + spins")
