"""Census defaults chosen across data sets (issue 16): every candidate of the list fixed
in docs/design.md ("Defaults across data sets") scored on every dev set
(:mod:`hct.eval.devsets`), and the selection rule (:func:`select`) applied to the
per-set recall@1. The section keeps the per-set tables, so ``hct eval`` regenerates them.

Candidates marked *P* are prototypes (a pre-filter, several fields of the query, or a
code of parts from :mod:`hct.eval.grid2`, the second sweep); they are ranked but not
adoptable.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

import hct
from hct.codes import grid

from . import devsets
from . import metrics as M
from .common import code_bits, hamming_matrix
from .report import Section

__all__ = ["Candidate", "grid_candidates", "panorama_candidates", "prototypes", "round2_candidates",
           "round4b_candidates", "round4c_candidates", "score",
           "select", "run"]

V, H = (1, 0), (0, 1)
PLANES = {"V": (V,), "VH": (V, H), "VH2": (V, H, (2, 0), (0, 2))}


@dataclass(frozen=True)
class Candidate:
    """A code to score: the kind's options, and a prototype tag (None: adoptable)."""

    name: str
    kind: str
    opts: dict = field(hash=False, compare=False)
    proto: str | None = None  # "patch", "shift", "windows", "parts", "weights" (hct.eval.grid2)


# -------------------------------------------------------------------------- candidates
def _bytes_of(kind: str, opts: dict, image: np.ndarray) -> int:
    return len(bytes(hct.encode_image(image, kind=kind, **opts)))


def grid_candidates(*, budget: int = 256, quick: bool = False) -> list[Candidate]:
    """The first-pass grid list of docs/design.md, within ``budget`` bytes per code."""
    probe = np.zeros((240, 320, 3), np.uint8)
    stats = ("mean", "opponent", "structure")
    sizes = ((24, 12), (16, 8)) if quick else ((16, 8), (24, 12), (32, 16), (16, 12), (24, 18))
    out = []
    for stat in stats + ("structure+colour",):
        for cols, rows in sizes:
            for pn, planes in PLANES.items():
                if quick and pn == "VH2":
                    continue
                o = {"cols": cols, "rows": rows, "planes": planes, "stat": stat}
                if _bytes_of("grid", o, probe) <= budget:
                    out.append(Candidate(f"{stat} {cols}x{rows} {pn}", "grid", o))
    return out


def prototypes(base: Candidate) -> list[Candidate]:
    """The P variants of an adoptable grid candidate: patch normalisation, +-1 cell
    horizontal shift tolerance, three query sub-windows."""
    return [Candidate(f"{base.name} + {p}", "grid", base.opts, p) for p in ("patch", "shift", "windows")]


def panorama_candidates(*, budget: int = 256, quick: bool = False) -> list[Candidate]:
    """The panorama list of docs/design.md, within ``budget`` bytes per code."""
    probe = np.zeros((224, 1024, 3), np.uint8)
    fields = {"lower 5/7": (64 / 224, 1.0), "full": (0.0, 1.0), "middle": (0.15, 0.85)}
    out = []
    for stat in ("structure", "mean", "opponent"):
        for sectors in (32,) if quick else (32, 64):
            for bands in (5,) if quick else (4, 5, 6, 8):
                for fname, rows in fields.items():
                    if quick and fname == "middle":
                        continue
                    o = {"sectors": sectors, "bands": bands, "planes": (H, V), "stat": stat, "rows": rows}
                    if _bytes_of("panorama", o, probe) <= budget:
                        out.append(Candidate(f"{stat} {sectors}x{bands} {fname}", "panorama", o))
    return out


def round2_candidates() -> list[Candidate]:
    """The second sweep's P candidates (docs/design.md "Second sweep"): codes of parts."""
    from . import grid2

    return [Candidate(n, "grid", {"parts": parts}, "parts") for n, parts in grid2.recipes().items()]


def round4b_candidates() -> list[Candidate]:
    """Round 4b's P candidates (docs/design.md "Third sweep"): query-side weights of weak
    bits on the default recipe and on round 2's best prototype; the stored code plain."""
    from . import grid2

    recipes = {"s+c 24x12 V": (grid2.BASE, grid2.ORI),
               "s+c 24x12 V two scales blur3": grid2.recipes()["s+c 24x12 V two scales blur3"]}
    # the Wq rows are built now (round4c_candidates) and scored in their place
    return [Candidate(f"{name} Wq3", "grid", {"parts": parts, "weights": "soft3"}, "weights")
            for name, parts in recipes.items()]


def round4c_candidates() -> list[Candidate]:
    """The round-4b Wq prototypes as built in the core (docs/design.md, "Building the
    round-4b winner"): query weights in fifteenths, on the default recipe and on the
    ``two-scale`` statistic; adoptable."""
    base = {"cols": 24, "rows": 12, "planes": (V,)}
    return [Candidate("structure+colour 24x12 V weights", "grid", {**base, "stat": "structure+colour", "weights": True}),
            Candidate("two-scale 24x12 V weights", "grid", {**base, "stat": "two-scale", "weights": True})]


# ----------------------------------------------------------------------------- encoding
def patch_normalise(image: np.ndarray, cols: int, rows: int) -> np.ndarray:
    """Each channel minus its local mean over a window of 2 x 2 cells, divided by the
    local standard deviation, clipped to +-3 and scaled to uint16 (a P pre-filter)."""
    import cv2

    img = image.astype(np.float32)
    h, w = img.shape[:2]
    k = (max(3, 2 * w // cols) | 1, max(3, 2 * h // rows) | 1)
    mu = cv2.blur(img, k)
    sd = np.sqrt(np.maximum(cv2.blur(img * img, k) - mu * mu, 0.0))
    z = np.clip((img - mu) / (sd + 2.0), -3.0, 3.0)
    return np.round((z + 3.0) * (65535.0 / 6.0)).astype(np.uint16)


def _fields(proto: str | None, role: str, w: int, h: int, cols: int):
    if proto == "shift":
        m = max(1, w // cols)
        if role == "db":
            return [(m, 0, w - m, h)]
        return [(m + s, 0, w - m + s, h) for s in (-m, 0, m)]
    if proto == "windows" and role == "query":
        return [None] + [(round(w * f), round(h * f), w - round(w * f), h - round(h * f)) for f in (0.05, 0.10)]
    return [None]


def _encode(ctx, ds: devsets.DevSet, role: str, cand: Candidate) -> tuple[list[np.ndarray], float, float]:
    """Per field variant, the (n, bits) matrix of the set's images; mean bytes; seconds per image."""
    key = ("defaults", ds.name, role, cand.kind, repr(sorted(cand.opts.items())), cand.proto)

    def make():
        images = ds.db if role == "db" else ds.queries
        rolls = ds.rolls if role == "query" and ds.rolls is not None else [0] * len(images)
        t0 = time.perf_counter()
        if cand.kind == "panorama":
            codes = [hct.encode_image(np.ascontiguousarray(np.roll(im, r, axis=1)) if r else im, kind="panorama",
                                      **cand.opts) for im, r in zip(images, rolls)]
            return codes, float(np.mean([len(bytes(c)) for c in codes])), (time.perf_counter() - t0) / len(images)
        if cand.proto == "parts":
            from . import grid2

            mats = [np.array([grid2.bits(im, cand.opts["parts"], cells) for im, cells in
                              zip(images, ctx.memo(("grid2-cells", ds.name, role),
                                                   lambda: [grid2.Cells(im) for im in images]))])]
            return mats, float(grid2.n_bytes(cand.opts["parts"])), (time.perf_counter() - t0) / len(images)
        if cand.proto == "weights":  # queries: [bits, weights]; the stored (db) codes: [bits]
            from . import grid2

            parts = cand.opts["parts"]
            cells = ctx.memo(("grid2-cells", ds.name, role), lambda: [grid2.Cells(im) for im in images])
            if role == "db":
                mats = [np.array([grid2.bits(im, parts, c) for im, c in zip(images, cells)])]
            else:
                bw = [grid2.bits_and_weights(im, parts, cand.opts["weights"], c) for im, c in zip(images, cells)]
                mats = [np.array([b for b, _ in bw]), np.array([w for _, w in bw])]
            return mats, float(grid2.n_bytes(parts)), (time.perf_counter() - t0) / len(images)
        if cand.opts.get("weights") is True:  # built query weights: the codes themselves (stored ones plain)
            opts = {**cand.opts, "weights": role == "query"}
            codes = [grid.encode(im, **opts) for im in images]
            return codes, float(np.mean([len(bytes(c)) for c in codes])), (time.perf_counter() - t0) / len(images)
        out = []
        for im in images:
            if cand.proto == "patch":
                im = patch_normalise(im, cand.opts["cols"], cand.opts["rows"])
            h, w = im.shape[:2]
            out.append([code_bits(grid.encode(im, **cand.opts, field=f))
                        for f in _fields(cand.proto, role, w, h, cand.opts["cols"])])
        mats = [np.array([o[k] for o in out]) for k in range(len(out[0]))]
        nbytes = len(bytes(hct.encode_image(images[0], kind="grid", **cand.opts)))
        return mats, float(nbytes), (time.perf_counter() - t0) / len(images)

    return ctx.memo(key, make)


def distances(ctx, ds: devsets.DevSet, cand: Candidate) -> np.ndarray:
    """``(queries, db)`` distances of the candidate on the set (min over query fields)."""
    dq, _, _ = _encode(ctx, ds, "query", cand)
    dd, _, _ = _encode(ctx, ds, "db", cand)
    if cand.kind == "panorama":
        idx = hct.Index(dd)
        ids, dist = idx.search_batch(dq, k=len(dd))
        out = np.empty((len(dq), len(dd)), np.float64)
        np.put_along_axis(out, np.asarray(ids), np.asarray(dist, np.float64), axis=1)
        return out
    if cand.proto == "weights":
        from . import grid2

        return grid2.query_weighted(dq[0], dq[1], dd[0])
    if cand.opts.get("weights") is True:  # through the package: the index weighs each query's bits
        idx = hct.Index(dd)
        return np.array([idx.distances(q) / q.weight_total for q in dq], np.float64)
    return np.min([hamming_matrix(q, dd[0]) for q in dq], axis=0)


def code_bytes(ctx, ds: devsets.DevSet, cand: Candidate) -> float:
    return _encode(ctx, ds, "db", cand)[1]


def score(ctx, ds: devsets.DevSet, cand: Candidate) -> dict:
    """R@1, R@5 and top-1 PR-AUC of the candidate on the set."""
    S = -distances(ctx, ds, cand)
    return {"R@1": M.recall_at_k(S, ds.positives, 1), "R@5": M.recall_at_k(S, ds.positives, 5),
            "PR-AUC": M.top1_pr_auc(S, ds.positives)}


# ---------------------------------------------------------------------------- the rule
def select(r1: dict[str, dict[str, float]], nbytes: dict[str, float], order: list[str],
           adoptable: set[str] | None = None) -> tuple[str, dict]:
    """The selection rule of docs/design.md: per set, rank by R@1 rounded to 2 decimals
    (equal scores share the best rank); choose the best worst rank, then the best mean
    rank, then fewer bytes, then list order; only among ``adoptable`` names if given.

    Returns the winner and, per candidate, ``{"ranks": {...}, "worst": w, "mean": m}``.

    >>> r1 = {"a": {"s": 0.50, "t": 0.90}, "b": {"s": 0.70, "t": 0.80}, "c": {"s": 0.90, "t": 0.10}}
    >>> select(r1, {"a": 10, "b": 20, "c": 5}, ["a", "b", "c"])[0]   # c is best on s but last on t
    'b'
    """
    sets = sorted({s for v in r1.values() for s in v})
    info = {n: {"ranks": {}} for n in r1}
    for s in sets:
        vals = {n: round(r1[n][s], 2) for n in r1}
        for n in r1:
            info[n]["ranks"][s] = 1 + sum(v > vals[n] for v in vals.values())
    for n in r1:
        rk = list(info[n]["ranks"].values())
        info[n]["worst"], info[n]["mean"] = max(rk), float(np.mean(rk))
    pool = [n for n in order if n in r1 and (adoptable is None or n in adoptable)]
    best = min(pool, key=lambda n: (info[n]["worst"], info[n]["mean"], nbytes[n], order.index(n)))
    return best, info


# -------------------------------------------------------------------------- the section
def sweep(ctx, sets, cands) -> tuple[dict, dict]:
    """Scores ``{candidate: {set: metrics}}`` and mean bytes per code."""
    res, nb = {}, {}
    for c in cands:
        t = time.perf_counter()
        res[c.name] = {ds.name: score(ctx, ds, c) for ds in sets}
        nb[c.name] = code_bytes(ctx, sets[0], c)
        ctx.log(f"  {c.name:<34} " + " ".join(f"{v['R@1']:.3f}" for v in res[c.name].values())
                + f"  {nb[c.name]:.0f} B  {time.perf_counter() - t:.1f} s")
    return res, nb


def _table(sec, sets, cands, res, nb, info, chosen, current):
    head = ["candidate", "bytes"] + [f"{s.name} R@1 / R@5 (rank)" for s in sets] + ["worst rank", "mean rank"]
    rows = []
    for c in sorted(cands, key=lambda c: (info[c.name]["worst"], info[c.name]["mean"], nb[c.name])):
        mark = (" **(chosen)**" if c.name == chosen else "") + (" (current default)" if c.name == current else "")
        rows.append([f"{c.name}{' *P*' if c.proto else ''}{mark}", f"{nb[c.name]:.0f}"]
                    + [f"{res[c.name][s.name]['R@1']:.3f} / {res[c.name][s.name]['R@5']:.3f} "
                       f"({info[c.name]['ranks'][s.name]})" for s in sets]
                    + [str(info[c.name]["worst"]), f"{info[c.name]['mean']:.1f}"])
    sec.table(head, rows)


def choose(ctx, kind: str) -> dict | None:
    """Run the sweep and the rule for ``kind`` ("grid" or "panorama"); memoised.

    Returns the sets, candidates, scores, bytes, rank info, the chosen and the current
    default's names, or None when no dev set is present."""

    def make():
        from hct.codes import grid as grid_kind, panorama as panorama_kind

        sets = devsets.grid_sets(ctx) if kind == "grid" else devsets.panorama_sets(ctx)
        if not sets:
            return None
        cands = grid_candidates(quick=ctx.quick) if kind == "grid" else panorama_candidates(quick=ctx.quick)
        # "Second sweep", "Third sweep", "Building the round-4b winner"
        later = ([c for r in (round2_candidates(), round4b_candidates(), round4c_candidates()) for c in r]
                 if kind == "grid" and not ctx.quick else [])
        cur = dict((grid_kind if kind == "grid" else panorama_kind).DEFAULTS)
        current = next((c.name for c in cands + later if not c.proto and _same(c.opts, cur)), None)
        if current is None:
            from .common import describe_options

            current = f"{describe_options(kind, cur)}"
            cands.insert(0, Candidate(current, kind, cur))
        res, nb = sweep(ctx, sets, cands)
        if kind == "grid" and not ctx.quick:
            r1 = {n: {s: v["R@1"] for s, v in d.items()} for n, d in res.items()}
            adopt = {c.name for c in cands if not c.proto}
            top, pool = [], dict(r1)
            for _ in range(3):  # the three best adoptable of the first pass get the P variants
                w, _ = select(pool, nb, [c.name for c in cands], adopt - set(top))
                top.append(w)
            extra = [p for w in top for p in prototypes(next(c for c in cands if c.name == w))]
            r2, n2 = sweep(ctx, sets, extra)
            res.update(r2)
            nb.update(n2)
            cands = cands + extra
            r2, n2 = sweep(ctx, sets, later)
            res.update(r2)
            nb.update(n2)
            cands = cands + later
        r1 = {n: {s: v["R@1"] for s, v in d.items()} for n, d in res.items()}
        order = [c.name for c in cands]
        chosen, info = select(r1, nb, order, {c.name for c in cands if not c.proto})
        best_any, _ = select(r1, nb, order)
        return {"sets": sets, "cands": cands, "res": res, "nb": nb, "info": info, "chosen": chosen,
                "best_any": best_any, "current": current,
                "opts": next(c.opts for c in cands if c.name == chosen)}

    return ctx.memo(("defaults", kind), make)


#: Options the candidates leave at the kind's default: the grid's working scale ("auto"; it
#: is 1 for the default's 24 x 12 cells on every dev set, docs/design.md, "The grid kind's
#: working scale"), so the default is recognised among the candidates.
_UNSWEPT = {"scale"}


def _same(a: dict, b: dict) -> bool:
    """Whether candidate options ``a`` are the kind's defaults ``b`` (up to :data:`_UNSWEPT`)."""

    def norm(d: dict) -> dict:
        d = {"weights": False, **d}  # the first-pass candidates have plain queries
        if "stat" in d:
            d["weights"] = grid.check_weights(d["weights"], d["stat"])
        return {k: (tuple(map(tuple, v)) if k == "planes" else v) for k, v in d.items() if k not in _UNSWEPT}

    return norm(a) == norm(b)


def run(ctx) -> Section:
    sec = Section("Census defaults chosen across data sets")
    sec.text(
        "Every candidate of the list fixed in docs/design.md (\"Defaults across data sets\", written before "
        "the results) is scored on every dev set. The rule: per set, rank by R@1 (rounded to 2 decimals; equal "
        "scores share a rank); choose the best worst rank over the sets, then the best mean rank, then fewer "
        "bytes. *P* marks prototypes (a pre-filter, several query fields, a code of parts, or query-side "
        "weights of weak bits): ranked, not adoptable. Bytes: `len(bytes(code))` (of the stored code)."
        + (" **Quick run**: small subsets and candidate lists; the choice here is not the real one." if ctx.quick
           else "")
    )
    for kind, title in (("grid", "Ordinary cameras (grid kind)"), ("panorama", "Panoramas (panorama kind)")):
        out = choose(ctx, kind)
        if out is None:
            sec.text(f"**{title}**: skipped, no dev set found.")
            continue
        sec.text(f"**{title}.** Sets: " + "; ".join(f"{s.name}: {s.note}" for s in out["sets"]) + ".")
        _table(sec, out["sets"], out["cands"], out["res"], out["nb"], out["info"], out["chosen"], out["current"])
        line = f"Chosen by the rule: **{out['chosen']}**; the current default is {out['current']}."
        if out["best_any"] != out["chosen"]:
            line += f" Best including prototypes: {out['best_any']} (not adoptable yet)."
        sec.text(line)
    return sec


def main(argv=None) -> None:
    """The grid sweep alone, with its dev sets cached (``python -m hct.eval.defaults
    --cache FILE``): the table ``hct eval`` prints, in a few minutes."""
    import argparse
    import pickle
    import sys
    from pathlib import Path

    from .common import Context
    from .datasets import default_data_dir

    ap = argparse.ArgumentParser(prog="python -m hct.eval.defaults")
    ap.add_argument("--cache", type=Path, help="pickle of the grid dev sets (made if missing)")
    ap.add_argument("--out", type=Path, help="pickle of the sweep's result")
    a = ap.parse_args(argv)
    ctx = Context(data_dir=default_data_dir(), img_dir=Path("/tmp"), quick=False,
                  log=lambda m: print(m, file=sys.stderr, flush=True))
    if a.cache is not None and a.cache.is_file():
        sets = pickle.loads(a.cache.read_bytes())
    else:
        sets = devsets.grid_sets(ctx)
        if a.cache is not None:
            a.cache.write_bytes(pickle.dumps(sets))
    devsets.grid_sets = lambda _ctx: sets  # noqa: the cached sets for this process only
    out = choose(ctx, "grid")
    sec = Section("grid sweep")
    _table(sec, out["sets"], out["cands"], out["res"], out["nb"], out["info"], out["chosen"], out["current"])
    print(sec.markdown())
    print(f"chosen: {out['chosen']}; best including prototypes: {out['best_any']}; current: {out['current']}")
    if a.out is not None:
        keep = {k: out[k] for k in ("res", "nb", "info", "chosen", "best_any", "current")}
        keep["names"] = [(c.name, c.proto) for c in out["cands"]]
        a.out.write_bytes(pickle.dumps(keep))


if __name__ == "__main__":
    main()
