"""Issue 16 round 4: masks of weak grid bits (docs/design.md, "Third sweep: masks of weak
bits"). Bits and contrasts from ``hct.eval.grid2``'s recipes; the distance is the
fractional Hamming distance over the bits masked in neither code (or weighted). Scored
on the grid dev sets of ``python3 -m hct.eval.defaults --cache SETS --out SWEEP`` and
ranked with that sweep's candidates by the unchanged rule (``defaults.select``).

    PYTHONPATH=python python3 docs/experiments/grid_masks.py /tmp/sets.pkl /tmp/sweep.pkl
    PYTHONPATH=python python3 docs/experiments/grid_masks.py /tmp/sets.pkl /tmp/sweep.pkl --4b

Not part of the package: a record of the experiment.
"""
import json
import pickle
import sys
from pathlib import Path

import numpy as np

from hct.eval import defaults, grid2
from hct.eval import metrics as M


def weights(con, how):
    if how in ("soft", "soft3"):
        return grid2.group_weights(con, how)
    return (con > np.quantile(con, float(how))).astype(float)  # ties at the cut are weak


def encode(images, parts, how, cells=None):
    B, W = [], []
    for k, im in enumerate(images):
        cl = cells[k] if cells is not None else grid2.Cells(im)
        terms = [d.ravel() for p in parts for d in grid2.part_terms(cl, p)]
        B.append(np.concatenate([d >= 0 for d in terms]))
        W.append(np.concatenate([weights(np.abs(d), how) for d in terms]))
    return np.array(B, np.float32), np.array(W, np.float32)


def distances(Bq, Wq, Bd, Wd, query_only=False):
    if query_only:  # the stored code plain (hct.eval.grid2, round 4b)
        return grid2.query_weighted(Bq, Wq, Bd)
    a1, b1 = Wq * Bq, Wd * Bd
    num = a1 @ Wd.T + Wq @ b1.T - 2 * (a1 @ b1.T)
    den = Wq @ Wd.T
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, 0.0)


RECIPES = {"s+c 24x12 V": (grid2.BASE, grid2.ORI),
           "s+c 24x12 V two scales blur3": grid2.recipes()["s+c 24x12 V two scales blur3"]}
MASKS = {"M25": "0.25", "M50": "0.5", "W": "soft"}
ROUND4B = {"Wq": "soft", "Wq3": "soft3"}  # query-side weights (round 4b)
OVER_BUDGET = {"W", "M25", "M50"}  # need both codes' weights or masks: a second plane, over 256 B


def main(sets_file, sweep_file):
    sets = pickle.loads(Path(sets_file).read_bytes())
    sw = pickle.loads(Path(sweep_file).read_bytes())
    r1 = {n: {s: v["R@1"] for s, v in per.items()} for n, per in sw["res"].items()}
    nb = dict(sw["nb"])
    order = [n for n, _ in sw["names"]]
    adoptable = {n for n, p in sw["names"] if p is None}
    new = {}
    todo = dict(MASKS, **ROUND4B) if "--4b" in sys.argv else MASKS
    for rname, parts in RECIPES.items():
        for mname, how in todo.items():
            name = f"{rname} {mname}"
            if name in r1:  # a sweep of today's hct.eval.defaults has the round-4b rows already
                continue
            r1[name], new[name] = {}, {}
            for ds in sets:
                Bq, Wq = encode(ds.queries, parts, how)
                Bd, Wd = encode(ds.db, parts, how)
                if mname == "M25":  # the unmasked prototype must equal the sweep's own recipe scores
                    ones_q, ones_d = np.ones_like(Wq), np.ones_like(Wd)
                    S0 = -distances(Bq, ones_q, Bd, ones_d)
                    ref = r1.get(rname if rname != "s+c 24x12 V" else "structure+colour 24x12 V", {}).get(ds.name)
                    got = M.recall_at_k(S0, ds.positives, 1)
                    assert ref is None or abs(got - ref) < 1e-9, (rname, ds.name, got, ref)
                S = -distances(Bq, Wq, Bd, Wd, query_only=mname in ROUND4B)
                r1[name][ds.name] = M.recall_at_k(S, ds.positives, 1)
                new[name][ds.name] = [round(r1[name][ds.name], 3), round(M.recall_at_k(S, ds.positives, 5), 3)]
            nb[name] = grid2.n_bytes(parts)
            order.append(name)
            print(json.dumps({name: new[name]}), flush=True)
    if "--4b" in sys.argv:  # round 4b: the over-budget rows reported, not ranked
        for n in [n for n in r1 if any(n == f"{r} {m}" for r in RECIPES for m in OVER_BUDGET)]:
            del r1[n]
            order.remove(n)
            new.pop(n, None)
    best, info = defaults.select(r1, nb, order, adoptable)
    best_any, _ = defaults.select(r1, nb, order)
    rows = sorted(r1, key=lambda n: (info[n]["worst"], info[n]["mean"], nb[n]))
    for n in rows[:12] + [n for n in new if n not in rows[:12]]:
        print(f"{n:<44} {nb[n]:.0f} B  " + "  ".join(f"{s} {r1[n][s]:.3f} ({info[n]['ranks'][s]})" for s in info[n]["ranks"])
              + f"  worst {info[n]['worst']} mean {info[n]['mean']:.1f}")
    print(f"chosen among adoptable: {best}; including prototypes: {best_any}; of {len(r1)} candidates")


if __name__ == "__main__":
    main(*sys.argv[1:3])
