"""Issue 16 round 4: masks of weak grid bits (docs/design.md, "Third sweep: masks of weak
bits"). Bits and contrasts from ``hct.eval.grid2``'s recipes; the distance is the
fractional Hamming distance over the bits masked in neither code (or weighted). Scored
on the grid dev sets of ``python3 -m hct.eval.defaults --cache SETS --out SWEEP`` and
ranked with that sweep's candidates by the unchanged rule (``defaults.select``).

    PYTHONPATH=python python3 docs/experiments/grid_masks.py /tmp/sets.pkl /tmp/sweep.pkl
    PYTHONPATH=python python3 docs/experiments/grid_masks.py /tmp/sets.pkl /tmp/sweep.pkl --4b

The analyses beside round 4b (not part of the rule; design.md, "Measured, round 4b"),
each ``grid_masks.py SETS SWEEP --NAME``: ``--paired`` (queries won / lost against the
default, Nordland's halves), ``--swap`` (query and reference roles swapped),
``--noblur`` (the two-scale recipe without the blur), ``--bootstrap`` (the rule on 300
resamples; re-runs the sweep in process, minutes) and ``--sequences`` (the Pepper,
Corridor and Nordland sequence cases on these distances; needs
``HCT_SEQSEARCH_CACHE`` and ``PYTHONPATH=python:tests:docs/experiments``).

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
    return np.array(B, np.float64), np.array(W, np.float64)  # float64, as hct eval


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


def hits(S, positives):
    return np.array([bool(set(M.top_k(r, 1).tolist()) & set(positives[q])) for q, r in enumerate(S)])


def weighted(parts, how, queries, db):
    """Query-side weighted distances (how None: plain Hamming fraction)."""
    Bq, Wq = encode(queries, parts, how or "soft")
    Bd = np.array([grid2.bits(im, parts) for im in db])  # the stored codes: bits only
    return distances(Bq, np.ones_like(Wq) if how is None else Wq, Bd, None, query_only=True)


VARIANTS = [("plain", None), ("Wq", "soft"), ("Wq3", "soft3")]


def paired(sets):
    base = {ds.name: hits(-weighted(RECIPES["s+c 24x12 V"], None, ds.queries, ds.db), ds.positives) for ds in sets}
    for rname, parts in RECIPES.items():
        for mname, how in VARIANTS:
            row = {}
            for ds in sets:
                h, b = hits(-weighted(parts, how, ds.queries, ds.db), ds.positives), base[ds.name]
                row[ds.name] = dict(won=int((h & ~b).sum()), lost=int((~h & b).sum()), n=len(h))
                if ds.name == "Nordland":
                    row[ds.name]["halves"] = [round(float(h[:len(h) // 2].mean()), 3),
                                              round(float(h[len(h) // 2:].mean()), 3)]
            print(f"{rname} {mname}", json.dumps(row), flush=True)


def swap(sets):
    for ds in (d for d in sets if d.name in ("Corridor", "Nordland")):
        pos = [set() for _ in ds.db]
        for q, p in enumerate(ds.positives):
            for r in p:
                pos[r].add(q)
        keep = [r for r in range(len(ds.db)) if pos[r]]
        row = {f"{rname} {mname}": round(M.recall_at_k(-weighted(parts, how, [ds.db[r] for r in keep], ds.queries),
                                                       [pos[r] for r in keep], 1), 3)
               for rname, parts in RECIPES.items() for mname, how in VARIANTS}
        print(ds.name, "swapped", len(keep), json.dumps(row), flush=True)


def noblur(sets):
    parts = grid2.recipes()["s+c 24x12 V two scales"]
    for mname, how in VARIANTS[1:]:
        print("two scales", mname, json.dumps({ds.name: round(M.recall_at_k(
            -weighted(parts, how, ds.queries, ds.db), ds.positives, 1), 3) for ds in sets}), flush=True)


def bootstrap(sets, n=300):
    from collections import Counter

    from hct._datadir import default_data_dir
    from hct.eval import devsets
    from hct.eval.common import Context

    devsets.grid_sets = lambda _ctx: sets
    ctx = Context(data_dir=default_data_dir(), img_dir=Path("/tmp"), quick=False, log=lambda *_: None)
    out = defaults.choose(ctx, "grid")
    H = {c.name: {ds.name: hits(-defaults.distances(ctx, ds, c), ds.positives) for ds in sets} for c in out["cands"]}
    nb, order = dict(out["nb"]), [c.name for c in out["cands"]]
    adopt = {c.name for c in out["cands"] if not c.proto}
    rng = np.random.default_rng(0)
    wa, wad = Counter(), Counter()
    for _ in range(n):
        idx = {ds.name: rng.integers(0, len(ds.queries), len(ds.queries)) for ds in sets}
        rb = {k: {s: float(h[idx[s]].mean()) for s, h in v.items()} for k, v in H.items()}
        wa[defaults.select(rb, nb, order)[0]] += 1
        wad[defaults.select(rb, nb, order, adopt)[0]] += 1
    print("including P:", wa.most_common(8))
    print("adoptable:", wad.most_common(5))


def sequences():
    import sequence_search as S  # docs/experiments

    from hct._datadir import default_data_dir
    from hct.eval.common import Context
    from hct.eval.sequence import cases

    ctx = Context(data_dir=default_data_dir(), img_dir=S.CACHE / "img", quick=False, seed=0, log=lambda *_: None)
    cached = {c["set"]: c for c in S.cached(0)}
    for case in (c for c in cases(ctx) if c.group in ("Pepper", "Corridor", "Nordland") and "default" in c.code):
        c = cached[f"{case.test} [{case.code}] s0"]
        row = {"set": case.test}
        for rname, parts in RECIPES.items():
            for mname, how in VARIANTS:
                D = weighted(parts, how, case.query_images, case.map_images)
                if rname == "s+c 24x12 V" and how is None:
                    assert np.max(np.abs(D - c["D"])) < 1e-6  # the package's own distances
                cc = dict(c, D=D)
                seq = S.run_online(cc, S.prep(cc), 20, prior=True)[0]
                single = np.array([float(c["ok"][t, j]) if c["ok"][t, j] >= 0 else np.nan
                                   for t, j in enumerate(np.argmin(D, axis=1))])
                row[f"{rname} {mname}"] = [round(100 * float(np.nanmean(seq)), 1),
                                           round(100 * float(np.nanmean(single)), 1)]
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    flag = next((a for a in sys.argv[3:] if a.startswith("--") and a != "--4b"), None)
    if flag is None:
        main(*sys.argv[1:3])
    elif flag == "--sequences":
        sequences()
    else:
        {"--paired": paired, "--swap": swap, "--noblur": noblur, "--bootstrap": bootstrap}[flag](
            pickle.loads(Path(sys.argv[1]).read_bytes()))
