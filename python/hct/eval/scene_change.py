"""Experiment 6: scene-change detection scored against known transitions.

Truth: the room changes along the demo mapping tour (the renderer knows the room of
every pose), and the folder boundaries of the Pepper route (Edge_ folders concatenated
in route order). A detected node start (``hct.scene.SceneChangeDetector``, the detector
``hct.build_map`` uses; frame 0 always starts node 0 and is not counted) is a hit when
it lies within ``tol`` frames of a true transition, one-to-one. Alternatives with the
same number of nodes: a node every N frames, and random positions."""

from __future__ import annotations

import numpy as np

import hct
from hct.scene import DEFAULT_MIN_GAP, SceneChangeDetector
from hct.scene import DEFAULT_MIN_SIMILARITY as _MIN_SIM

DEFAULT_MIN_SIMILARITY = _MIN_SIM["hull"]

from . import metrics as M
from .common import Context, codes_of, savefig
from .datasets import demo, demo_features, pepper_features, pepper_routes
from .report import Section

SWEEP = tuple(np.round(np.arange(0.30, 0.951, 0.05), 2))


def detect(codes, **kw) -> list[int]:
    det = SceneChangeDetector(**kw)
    for c in codes:
        det.update(c)
    return [c for c in det.changes if c > 0]


def _score(name, det, truth, n, tol, seed):
    p, r, hits = M.event_precision_recall(det, truth, tol)
    ev = M.every_n_events(n, len(det))
    pe, re, _ = M.event_precision_recall(ev, truth, tol)
    pr_, rr_ = M.random_events_pr(n, len(det), truth, tol, seed=seed)
    return dict(method=name, nodes=len(det) + 1, P=p, R=r, hits=hits, P_every=pe, R_every=re, P_rand=pr_, R_rand=rr_)


def run(ctx: Context) -> Section:
    sec = Section("Scene-change detection against known transitions")
    det_name = hct.DEFAULT_DETECTOR
    sets = []
    d = demo(ctx)
    labels = [f.label for f in d.mapping]
    sets.append(("demo mapping tour (day)", demo_features(ctx, "mapping", det_name), M.transitions(labels), 5))
    routes = pepper_routes(ctx)
    if routes is not None:
        for which, items in (("forward", routes[3]), ("reverse", routes[4])):
            groups = [i.group for i in items]
            sets.append((f"Pepper {which} route (Edge_ folders)", pepper_features(ctx, which, det_name),
                         M.transitions(groups), 2))
    rows = []
    curves = {}
    for set_name, feats, truth, tol in sets:
        n = len(feats)
        for L in (1, 2, 3):
            codes, _ = codes_of(feats, layers=L, strength="response")
            chg = detect(codes, criterion="paper")
            rows.append(dict(set=set_name, layers=L, tol=tol, n=n, true=len(truth),
                             **_score("paper Eq. 10 (eta1 0.75, eta2 0.25)", chg, truth, n, tol, ctx.seed)))
            chg = detect(codes, criterion="distance")
            rows.append(dict(set=set_name, layers=L, tol=tol, n=n, true=len(truth),
                             **_score(f"distance < {DEFAULT_MIN_SIMILARITY}", chg, truth, n, tol, ctx.seed)))
            cur = []
            for th in SWEEP:
                chg = detect(codes, criterion="distance", min_similarity=float(th))
                p, r, _ = M.event_precision_recall(chg, truth, tol)
                cur.append((float(th), len(chg), p, r))
            curves[(set_name, L)] = cur
    # census codes: the kind of the camera, the library's default criterion, and a threshold sweep
    from .common import census_codes
    from .recognition import SWEEP_T

    census_rows, census_curves = [], {}
    csets = []
    from hct.mask import estimate_ring

    est = ctx.memo(("demo-estimated-ring",), lambda: estimate_ring(d.mapping[0].image))
    mimgs = lambda: [f.image for f in d.mapping]  # noqa: E731
    for code, mask, mname in (("polar (true ring)", d.mask, "true"), ("polar (estimated ring)", est, "estimated")):
        codes, _ = census_codes(ctx, "demo/mapping", mimgs, "polar", mask, mname)
        csets.append((sets[0][0], code, "polar", codes, sets[0][2], sets[0][3]))
    if routes is not None:
        for which, items in (("forward", routes[3]), ("reverse", routes[4])):
            codes, _ = census_codes(ctx, f"pepper/{which}", lambda items=items: [i.image for i in items], "grid")
            csets.append((f"Pepper {which} route (Edge_ folders)", "grid", "grid", codes, M.transitions([i.group for i in items]), 2))
    for set_name, code, kind, codes, truth, tol in csets:
        n = len(codes)
        th0 = _MIN_SIM[kind]
        chg = detect(codes, criterion="distance")
        census_rows.append(dict(set=set_name, code=code, kind=kind, layers="-", tol=tol, n=n, true=len(truth),
                                threshold=th0, **_score(f"distance < {th0} (default)", chg, truth, n, tol, ctx.seed)))
        cur = []
        for th in SWEEP_T:
            chg = detect(codes, criterion="distance", min_similarity=float(th))
            p, r, _ = M.event_precision_recall(chg, truth, tol)
            cur.append((float(th), len(chg), p, r))
        census_curves[(set_name, code)] = cur
    for r in rows:
        r.update(code="hull", kind="hull")
    sec.data.update(rows=rows, curves=curves, census_rows=census_rows, census_curves=census_curves)

    sec.text(f"""
Detector: `hct.scene.SceneChangeDetector` with the library's default detector
(`{det_name}`), strength `response`, minimum gap {DEFAULT_MIN_GAP} frames; two criteria:
the paper's Eq. 10 between consecutive frames (Omega >= 0.75 and Phi >= 0.25), and the
library's `distance` criterion (similarity to the current node's code below
{DEFAULT_MIN_SIMILARITY}). A detection is a hit within +/-tol frames of a true transition
(one-to-one). Truth: demo -- every change of the room label along the mapping tour;
Pepper -- every boundary between two Edge_ folders in the concatenated route (a
boundary is a named place). Pepper folders are keyframes (4-48 per path), so its
tolerance is 2 frames. "every N" puts the same number of node starts evenly; "random"
is the mean over 200 draws of as many random positions (seed {ctx.seed}).
""")
    head = ["data", "layers", "criterion", "frames", "true changes", "nodes", "P", "R",
            "P every-N", "R every-N", "P random", "R random"]
    sec.table(head, [[r["set"], r["layers"], r["method"], r["n"], r["true"], r["nodes"], r["P"], r["R"],
                      r["P_every"], r["R_every"], r["P_rand"], r["R_rand"]] for r in rows], digits=2)

    # census codes and the F1 summary
    def f1(p, r):
        return 0.0 if p + r == 0 else 2 * p * r / (p + r)

    L0 = hct.DEFAULT_LAYERS
    summ = []
    for r in census_rows + [r for r in rows if r["layers"] == L0]:
        summ.append([r["set"], r["code"], r["method"], r["nodes"], r["P"], r["R"], f1(r["P"], r["R"]),
                     f1(r["P_every"], r["R_every"]), f1(r["P_rand"], r["R_rand"])])
    demo_f1 = {r["code"]: f1(r["P"], r["R"]) for r in census_rows if r["set"] == sets[0][0]}
    sec.text(f"""
**Census codes** (the code kind of the camera: polar on the demo's mirror images, with the
true and with the estimated ring; grid on Pepper), with the library's default map
criterion for that kind (`distance`, `hct.scene.DEFAULT_MIN_SIMILARITY`, gap {DEFAULT_MIN_GAP}),
next to HCT (hull, {L0} layers) with its default criterion and with Eq. 10. F1 = 2PR/(P+R) of the node starts.
Issue target on the demo: F1 >= 0.6 -- """ + "; ".join(f"{k}: {v:.2f} ({'met' if v >= 0.6 else 'missed'})"
                                                     for k, v in demo_f1.items()) + ".")
    sec.table(["data", "code", "criterion", "nodes", "P", "R", "F1", "F1 every-N", "F1 random"], summ, digits=2,
              title="Scene-change F1 per code kind, default criteria")
    srows = []
    for (set_name, code), cur in census_curves.items():
        srows.append([set_name, code] + [f"{f1(p, r):.2f} ({k + 1})" for th, k, p, r in cur])
    sec.table(["data", "code"] + [f"{t:.2f}" for t in SWEEP_T], srows,
              title="Census codes: F1 (nodes) by min_similarity of the distance criterion, gap "
                    f"{DEFAULT_MIN_GAP}")
    sec.data["demo_f1"] = demo_f1

    # generated summary
    lines = []
    for r in rows:
        if r["nodes"] <= 1:
            continue
        better_p = r["P"] > max(r["P_every"], r["P_rand"])
        better_r = r["R"] > max(r["R_every"], r["R_rand"])
        verdict = ("beats both alternatives in precision and recall" if better_p and better_r else
                   "beats the alternatives in precision only" if better_p else
                   "beats the alternatives in recall only" if better_r else
                   "does not beat the alternatives")
        lines.append(f"- {r['set']}, L={r['layers']}, {r['method']}: {r['nodes']} nodes, "
                     f"P {r['P']:.2f} / R {r['R']:.2f} vs every-N {r['P_every']:.2f} / {r['R_every']:.2f} "
                     f"and random {r['P_rand']:.2f} / {r['R_rand']:.2f}: {verdict}.")
    zero = sorted({(r["set"], r["layers"]) for r in rows if r["nodes"] <= 1 and r["method"].startswith("paper")})
    txt = "Reading the table:\n\n" + "\n".join(lines)
    if zero:
        txt += ("\n\nThe paper's thresholds gave **no scene change at all** (a one-node map) on: "
                + "; ".join(f"{s} L={L}" for s, L in zero)
                + ". Omega (Eq. 7) of consecutive frames stays far below 0.75 here (see the Omega "
                "quantiles below), so Eq. 10 with the published thresholds cannot fire.")
    sec.text(txt)

    # Omega / Phi quantiles between consecutive frames (why Eq. 10 does not fire)
    qrows = []
    for set_name, feats, truth, tol in sets:
        for L in (1, 2):
            codes, _ = codes_of(feats, layers=L)
            om = [hct.omega(codes[i - 1], codes[i]) for i in range(1, len(codes))]
            ph = [hct.phi(codes[i - 1], codes[i]) for i in range(1, len(codes))]
            qrows.append([set_name, L, *np.quantile(om, [0.5, 0.9, 1.0]).tolist(),
                          *np.quantile(ph, [0.5, 0.9]).tolist(),
                          float(np.mean([(o >= 0.75) for o in om]))])
    sec.table(["data", "layers", "Omega median", "Omega p90", "Omega max", "Phi median", "Phi p90",
               "share Omega >= 0.75"], qrows, digits=3)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(sets), figsize=(4.2 * len(sets), 3.8), squeeze=False)
    for ax, (set_name, feats, truth, tol) in zip(axes[0], sets):
        for L in (1, 2, 3):
            cur = curves[(set_name, L)]
            ax.plot([c[3] for c in cur], [c[2] for c in cur], "o-", ms=3, label=f"HCT L={L}")
        # alternatives along the same node counts
        n = len(feats)
        counts = sorted({c[1] for L in (1, 2, 3) for c in curves[(set_name, L)] if c[1] > 0})
        ev = [M.event_precision_recall(M.every_n_events(n, k), truth, tol)[:2] for k in counts]
        rn = [M.random_events_pr(n, k, truth, tol, trials=50, seed=ctx.seed) for k in counts]
        ax.plot([e[1] for e in ev], [e[0] for e in ev], "k:", label="every N")
        ax.plot([e[1] for e in rn], [e[0] for e in rn], "k--", label="random")
        ax.set_xlabel("recall")
        ax.set_ylabel("precision")
        ax.set_title(f"{set_name}\n(tol +/-{tol})", fontsize=8)
        ax.set_xlim(0, 1.02)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    savefig(fig, ctx.img_dir / "scene_change_pr.png")
    sec.figure("scene_change_pr.png",
               f"Scene change: precision/recall of the distance criterion for min_similarity "
               f"{SWEEP[0]}..{SWEEP[-1]}, against a node every N frames and random nodes of the same count")
    return sec
