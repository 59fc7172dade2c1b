"""Experiment 2: frame retrieval on the real Corridor pair (query run vs reference run,
a match within +/-2 frames), as the place-recognition literature reports it:
recall@1/5/10 and PR-AUC, with the chance level, for HCT variants and baselines."""

from __future__ import annotations

import math

import numpy as np

import hct

from . import baselines as B
from . import metrics as M
from .common import Context, Timer, codes_of, savefig, similarity_matrix
from .datasets import load_corridor
from .report import Section

KS = (1, 5, 10)
#: Grid census variants run on Corridor: the default ({} = hct.codes.grid.DEFAULTS), the
#: issue's starting recipe (64x16 gray, both planes), gray-only and smaller forms.
GRID_VARIANTS = ({}, dict(cols=64, rows=16, planes=((0, 1), (1, 0)), stat="mean"), dict(stat="mean"),
                 dict(cols=40, rows=20, stat="mean"), dict(cols=16, rows=8))
#: Issue targets for the grid census on Corridor (issue 16: above CoHOG).
TARGET_R1, TARGET_R5 = 0.62, 0.90


def _paper_score(a, b) -> float:
    """The paper's Eq. 11 read as 'smallest Psi wins' (ties by distance): higher is better."""
    p = hct.psi(a, b)
    return -math.log2(p + 1) - 1e-6 * hct.distance(a, b)


def _scores_row(name, S, pos, extra):
    row = {"method": name}
    for k in KS:
        row[f"R@{k}"] = M.recall_at_k(S, pos, k)
    row["AP top-1"] = M.top1_pr_auc(S, pos)
    row["AP pairs"] = M.pairwise_pr_auc(S, pos)
    row.update(extra)
    row["_S"] = S
    return row


def _peers(sec, ctx, gdef, sift) -> None:
    """Published methods on this pair (corridor/PEERS.md) beside our default grid code."""
    from .peers import corridor_peers

    peers = corridor_peers(ctx.data_dir)
    if peers is None:
        return
    source, rows = peers
    ours = [(f"**hct {gdef['method']}** (this run)", gdef["R@1"], gdef["R@5"])]
    if sift:
        ours.append((f"{sift['method']} (this run)", sift["R@1"], sift["R@5"]))
    table = sorted(rows + ours, key=lambda r: -r[1])
    sec.table(["method", "R@1", "R@5"], [[m, f"{a:.3f}", f"{b:.3f}"] for m, a, b in table],
              title="Peers on this Corridor pair")
    sec.text(f"Peer rows from {source}; they are not re-run here. Ours are this run's numbers on the same "
             "111 + 111 images and +-2 ground truth."
             + (" **Quick run**: ours are on a 40-query subset, not comparable." if ctx.quick else ""))


def run(ctx: Context) -> Section:
    sec = Section("Frame retrieval on Corridor (recall@K, PR-AUC)")
    if ctx.data_dir is None or not (ctx.data_dir / "corridor").is_dir():
        sec.text("Skipped: the Corridor data folder was not found.")
        return sec
    limit = 40 if ctx.quick else None
    cor = ctx.memo(("corridor", limit), lambda: load_corridor(ctx.data_dir, limit=limit))
    nq, nr = len(cor.queries), len(cor.refs)
    pos = cor.positives
    qimgs = lambda: [i.image for i in cor.queries]  # noqa: E731
    rimgs = lambda: [i.image for i in cor.refs]  # noqa: E731

    from hct.mask import estimate_ring

    ring = ctx.memo(("corridor-ring",), lambda: estimate_ring([i.image for i in cor.refs[::4]], margin=3.0))

    detectors = ["sift", "orb"] if ctx.quick else ["sift", "orb", "akaze", "kaze", "brisk"]
    layer_opts = [1, 2, 3] if ctx.quick else [1, 2, 3, 4, "all"]
    strengths = ["response", "size", "norm"]
    rows = []
    for det in detectors:
        for mask_name, mask in (("none", None), ("ring", ring)):
            if mask_name == "ring" and det not in ("sift", "orb"):
                continue
            fq = ctx.features("corridor/query", qimgs, det, mask, mask_name)
            fr = ctx.features("corridor/ref", rimgs, det, mask, mask_name)
            t_extract = float(np.mean([f.seconds for f in fq + fr]))
            for L in layer_opts:
                for st in strengths:
                    if mask_name == "ring" and st != "response":
                        continue
                    qc, tq = codes_of(fq, layers=L, strength=st)
                    rc, tr = codes_of(fr, layers=L, strength=st)
                    with Timer() as t:
                        S = similarity_matrix(qc, rc)
                    rows.append(_scores_row(
                        f"HCT {det} L={L} {st}" + (" ring" if mask_name == "ring" else ""),
                        S, pos,
                        dict(kind="hct", detector=det, layers=L, strength=st, mask=mask_name, rule="hamming",
                             bits=float(np.mean([c.total_bits for c in qc + rc])),
                             bytes=float(np.mean([len(bytes(c)) for c in qc + rc])),
                             ms_image=1000 * (t_extract + (tq + tr) / 2),
                             us_pair=1e6 * t.seconds / (nq * nr),
                             keypoints=float(np.mean([len(f) for f in fq + fr])))))
    # the paper's rule (smallest Psi), default-ish settings
    fq = ctx.features("corridor/query", qimgs, "sift")
    fr = ctx.features("corridor/ref", rimgs, "sift")
    for L in (1, 2, 3):
        qc, _ = codes_of(fq, layers=L)
        rc, _ = codes_of(fr, layers=L)
        with Timer() as t:
            S = similarity_matrix(qc, rc, _paper_score)
        rows.append(_scores_row(f"HCT sift L={L} response, paper rule (min Psi)", S, pos,
                                dict(kind="hct", detector="sift", layers=L, strength="response", mask="none",
                                     rule="paper", bits=float(np.mean([c.total_bits for c in qc + rc])),
                                     bytes=float(np.mean([len(bytes(c)) for c in qc + rc])),
                                     ms_image=1000 * float(np.mean([f.seconds for f in fq + fr])),
                                     us_pair=1e6 * t.seconds / (nq * nr), keypoints=None)))

    # baselines
    base = []
    qh, tq = B.phash(qimgs())
    rh, tr = B.phash(rimgs())
    with Timer() as t:
        D = B.hamming_matrix(qh, rh)
    base.append(_scores_row("pHash 64-bit, Hamming", -D.astype(float), pos,
                            dict(kind="baseline", bytes=8.0, ms_image=1000 * (tq + tr) / 2,
                                 us_pair=1e6 * t.seconds / (nq * nr), bits=64.0)))
    with Timer() as t:
        D = B.cyclic_hamming_matrix(qh, rh)
    base.append(_scores_row("pHash 64-bit, cyclic Hamming", -D.astype(float), pos,
                            dict(kind="baseline", bytes=8.0, ms_image=1000 * (tq + tr) / 2,
                                 us_pair=1e6 * t.seconds / (nq * nr), bits=64.0)))
    for det in (["sift"] if ctx.quick else ["sift", "kaze"]):
        fq = ctx.features("corridor/query", qimgs, det)
        fr = ctx.features("corridor/ref", rimgs, det)
        S, tpair = B.match_matrix([f.desc for f in fq], [f.desc for f in fr])
        base.append(_scores_row(f"{det.upper()} ratio-test matches", S, pos,
                                dict(kind="baseline", bytes=float(np.mean([f.desc_bytes for f in fq + fr])),
                                     ms_image=1000 * float(np.mean([f.seconds for f in fq + fr])),
                                     us_pair=1e6 * tpair, bits=None)))

    # census codes (grid kind: an ordinary camera, no rotation)
    census = []
    for opts in GRID_VARIANTS:
        from .common import census_codes, census_name

        qc, tq = census_codes(ctx, "corridor/query", qimgs, "grid", **opts)
        rc, tr = census_codes(ctx, "corridor/ref", rimgs, "grid", **opts)
        with Timer() as t:
            S = similarity_matrix(qc, rc)
        census.append(_scores_row(census_name("grid", None, opts) + (" (default)" if not opts else ""), S, pos,
                                  dict(kind="census", code="grid", options=opts, default=not opts,
                                       bits=float(qc[0].total_bits), bytes=float(len(bytes(qc[0]))),
                                       ms_image=1000 * (tq + tr) / 2, us_pair=1e6 * t.seconds / (nq * nr))))

    # chance
    chance = {f"R@{k}": M.chance_recall_at_k(nr, pos, k) for k in KS}
    trials = 50 if ctx.quick else 300
    ap_t, ap_p = M.chance_pr_auc((nq, nr), pos, trials=trials, seed=ctx.seed)
    rng = np.random.default_rng(ctx.seed)
    r1 = [M.recall_at_k(rng.random((nq, nr)), pos, 1) for _ in range(trials)]
    r1_hi = float(np.quantile(r1, 0.95))
    chance.update({"AP top-1": ap_t, "AP pairs": ap_p})

    hct_rows = [r for r in rows if r["kind"] == "hct"]
    best = max(hct_rows, key=lambda r: (r["R@1"], r["R@5"], r["AP pairs"]))
    best5 = max(hct_rows, key=lambda r: (r["R@5"], r["R@1"], r["AP pairs"]))
    best_base = max(base, key=lambda r: (r["R@1"], r["R@5"]))
    n_above = sum(1 for r in hct_rows if r["R@1"] > r1_hi)
    dflt = next((r for r in hct_rows if r["detector"] == hct.DEFAULT_DETECTOR and r["layers"] == hct.DEFAULT_LAYERS
                 and r["strength"] == hct.DEFAULT_STRENGTH and r["mask"] == "none" and r["rule"] == "hamming"),
                {"R@1": float("nan"), "R@5": float("nan")})
    gdef = next(r for r in census if r["default"])
    sec.data.update(rows=rows, base=base, chance=chance, r1_hi=r1_hi, best=best, best5=best5,
                    best_base=best_base, nq=nq, nr=nr, census=census, grid_default=gdef, positives=pos)

    sec.text(f"""
Data: `corridor/query` ({nq} images) against `corridor/ref` ({nr} images), 160x120 fisheye;
a retrieved reference is correct when it is within the ground-truth tolerance of
`ground_truth_derived.csv` (+/-2 frames, {np.mean([len(p) for p in pos]):.1f} positives per query on
average). Every query is ranked against every reference by the method's similarity
(HCT: `hct.similarity`, i.e. 1 - rotation-minimised Hamming distance / bits; pHash:
minus the Hamming distance; descriptor matching: number of matches passing Lowe's ratio
test at {B.RATIO}). Ties are broken by the lower reference index. **R@K** is the fraction of
queries with a correct reference among the K best. **AP top-1** is the VPR-Bench-style
PR-AUC: each query's best reference is one prediction with its similarity as
confidence, recall over all queries. **AP pairs** is the average precision over all
{nq}x{nr} query-reference pairs (positive = within tolerance). Chance levels: R@K exact
for a random ranking; AP by {trials} random score matrices (seed {ctx.seed}). With {nq}
queries one query is {1 / nq:.3f} of R@1; the 95th percentile of R@1 under random ranking
is **{r1_hi:.3f}**, so an R@1 below that is indistinguishable from chance
(and the best of {len(hct_rows)} HCT variants will exceed it now and then by luck alone).
"ring" = keypoints restricted to the fisheye disc estimated by `hct.mask.estimate_ring`
(margin 3 px).
""")
    sec.text(f"""
Result: the best HCT variant by R@1 is **{best['method']}** with R@1 {best['R@1']:.3f}
(R@5 {best['R@5']:.3f}, R@10 {best['R@10']:.3f}) against chance R@1 {chance['R@1']:.3f}
(95 % band up to {r1_hi:.3f}); {n_above} of {len(hct_rows)} HCT variants are above that band at R@1
(about {0.05 * len(hct_rows):.0f} would be by luck alone if the variants were independent). The library
defaults (`{hct.DEFAULT_DETECTOR}`, L={hct.DEFAULT_LAYERS}, `{hct.DEFAULT_STRENGTH}`) give R@1 {dflt['R@1']:.3f}, R@5 {dflt['R@5']:.3f}.
The best baseline, **{best_base['method']}**, reaches R@1 {best_base['R@1']:.3f}
(R@5 {best_base['R@5']:.3f}). {"HCT loses to it." if best_base['R@1'] > best['R@1'] else "HCT is not worse than it at R@1."}
""")

    head = ["method", "R@1", "R@5", "R@10", "AP top-1", "AP pairs", "bits", "bytes/img", "ms/img", "us/pair"]

    def trow(r):
        return [r["method"], r["R@1"], r["R@5"], r["R@10"], r["AP top-1"], r["AP pairs"],
                r.get("bits"), r.get("bytes"), r.get("ms_image"), r.get("us_pair")]

    sift = next((r for r in base if r["method"].startswith("SIFT")), None)
    kaze = next((r for r in base if r["method"].startswith("KAZE")), None)
    sec.text(f"""
**Grid census** (`hct.encode_image(kind="grid")`, `hct.query_similarity`: Hamming distance weighted by the query's
own bit weights where the code has them, plain otherwise): the
library default ({gdef['method']}, {gdef['bits']:.0f} bits, {gdef['bytes']:.0f} bytes) gives
R@1 **{gdef['R@1']:.3f}**, R@5 **{gdef['R@5']:.3f}**, R@10 {gdef['R@10']:.3f}, AP pairs {gdef['AP pairs']:.3f},
against the hull code's {dflt['R@1']:.3f} / {dflt['R@5']:.3f} (defaults)""" + (f", SIFT matching {sift['R@1']:.3f} / {sift['R@5']:.3f}" if sift else "")
             + (f", KAZE matching {kaze['R@1']:.3f} / {kaze['R@5']:.3f}" if kaze else "") + f""".
Issue targets R@1 >= {TARGET_R1:.2f}: {'**met**' if gdef['R@1'] >= TARGET_R1 else '**missed**'}; R@5 >= {TARGET_R5:.2f}:
{'**met**' if gdef['R@5'] >= TARGET_R5 else '**missed**'}. The other grid rows are variants measured
alongside (the issue's 64x16 gray starting recipe with both planes; gray only; smaller).
""")
    sec.table(head, [["chance (random ranking)", chance["R@1"], chance["R@5"], chance["R@10"],
                      chance["AP top-1"], chance["AP pairs"], None, None, None, None]]
              + [trow(r) for r in census]
              + [trow(r) for r in base]
              + [trow(r) for r in sorted(hct_rows, key=lambda r: -r["R@1"])[:12]],
              title="Grid census codes, baselines and the 12 best HCT (hull) variants by R@1", digits=3)
    _peers(sec, ctx, gdef, sift)
    sec.text("All HCT variants (detector, mask, layers, strength; similarity rule 'hamming' unless marked):")
    sec.table(head, [trow(r) for r in hct_rows], digits=3)
    sec.text("`ms/img` is detection + description (+ encoding or hashing) per image on one core; "
             "`us/pair` is one comparison; `bytes/img` is the stored size (HCT: `len(bytes(code))`; "
             "descriptors: N x D x itemsize; pHash: 8).")

    # plots
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ks = np.arange(1, 21)
    ax.plot(ks, [M.chance_recall_at_k(nr, pos, int(k)) for k in ks],
            "k--", label="chance")
    plotted = [gdef] + [best] + ([best5] if best5 is not best else []) + base
    for r in plotted:
        ax.plot(ks, [M.recall_at_k(r["_S"], pos, int(k)) for k in ks], label=r["method"])
    ax.set_xlabel("K")
    ax.set_ylabel("recall@K")
    ax.set_title(f"Corridor: {nq} queries vs {nr} references, +/-2 frames")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    savefig(fig, ctx.img_dir / "corridor_recall_at_k.png")
    sec.figure("corridor_recall_at_k.png", "Recall@K on Corridor for the default grid census, the best HCT variants, "
               "the baselines and chance")
    return sec
