"""Experiment 1: recognition with the paper's protocol.

A map is built from one run (``hct.build_map``); every frame of another run is labelled
with its best node (``hct.Localizer``); a frame is correct when the node's label (the
most common area among the mapping frames assigned to that node) equals the frame's own
area label. Reported next to the trivial baselines and to other image descriptors
matched against the *same* map nodes, and next to the paper's 66.7 %."""

from __future__ import annotations

import time

import numpy as np

import hct
from hct.localize import Localizer
from hct.pipeline import FrameCode, Settings
from hct.topomap import build_map

from . import baselines as B
from . import metrics as M
from .common import Context, encode_features, savefig
from .datasets import demo, demo_features, pepper_features, pepper_routes
from .report import Section, pct

#: The paper's recognition rates (Fig. 3/4): cloudy path 2, sunny path 1, night path 1.
PAPER_RUNS = (0.6732, 0.6867, 0.6445)
#: "The average recognition rate is about 66.7%" (Section IV-B).
PAPER_RATE = 0.667

# map-building variants: name -> build_map keyword arguments
CRITERIA = {
    "paper": dict(criterion="paper"),
    "distance": dict(criterion="distance"),
    "every frame": dict(criterion="distance", min_similarity=2.0, min_gap=1),
}


class Protocol:
    """A mapping run and a test run with area labels (features extracted lazily)."""

    def __init__(self, name, map_feats, map_labels, query_feats, query_labels, *, map_images, query_images,
                 mask=None, map_poses=None, query_poses=None, note="", short=None):
        self.name = name
        self.short = short or name
        self._mf, self._qf = map_feats, query_feats
        self.map_labels, self.query_labels = list(map_labels), list(query_labels)
        self.map_images, self.query_images = map_images, query_images
        self.mask = mask
        self.map_poses, self.query_poses = map_poses, query_poses
        self.note = note

    def feats(self, which, detector):
        return (self._mf if which == "map" else self._qf)(detector)


def frame_codes(feats, labels, settings: Settings, poses=None) -> tuple[list[FrameCode], float]:
    t0 = time.perf_counter()
    out = []
    for i, f in enumerate(feats):
        code = encode_features(f, layers=settings.layers, strength=settings.strength)
        out.append(FrameCode(index=i, code=code, n_keypoints=len(f), label=labels[i],
                             pose=None if poses is None else tuple(poses[i])))
    return out, (time.perf_counter() - t0) / max(1, len(feats))


def build(proto: Protocol, settings: Settings, criterion: str):
    mf, _ = frame_codes(proto.feats("map", settings.detector), proto.map_labels, settings, proto.map_poses)
    return build_map(mf, settings=settings, **CRITERIA[criterion])


def localize(proto: Protocol, m, settings: Settings, rule: str, filt):
    qf, t_enc = frame_codes(proto.feats("query", settings.detector), proto.query_labels, settings, proto.query_poses)
    t0 = time.perf_counter()
    recs = Localizer(m, rule=rule, filter=filt).localize(qf, settings=settings)
    t_loc = (time.perf_counter() - t0) / max(1, len(qf))
    return recs, t_enc, t_loc


def rate(recs) -> float:
    return float(np.mean([bool(r.correct) for r in recs])) if len(recs) else 0.0


def _settings(det, L, st, mask):
    return Settings(code="hull", detector=det, strength=st, layers=L, mask=mask)


def _node_baselines(ctx, proto: Protocol, m, with_kaze: bool):
    """Other descriptors against the same map nodes (the frames that start them)."""
    node_frames = [n.frame for n in m.nodes]
    node_labels = [n.label for n in m.nodes]
    truth = proto.query_labels
    out = []
    mh, _ = B.phash([proto.map_images()[i] for i in node_frames])
    qh, t_h = B.phash(proto.query_images())
    for name, D in (("pHash, Hamming", B.hamming_matrix(qh, mh)), ("pHash, cyclic Hamming", B.cyclic_hamming_matrix(qh, mh))):
        pred = [node_labels[int(j)] for j in np.argmin(D, axis=1)]
        out.append(dict(method=f"{name} vs the same nodes", rate=M.recognition_rate(pred, truth),
                        ms=1000 * t_h, bytes=8.0))
    for det in (["sift", "kaze"] if with_kaze else ["sift"]):
        mfe = proto.feats("map", det)
        qfe = proto.feats("query", det)
        S, t_pair = B.match_matrix([f.desc for f in qfe], [mfe[i].desc for i in node_frames])
        pred = [node_labels[int(j)] for j in np.argmax(S, axis=1)]
        out.append(dict(method=f"{det.upper()} ratio-test matching vs the same nodes", rate=M.recognition_rate(pred, truth),
                        ms=1000 * (float(np.mean([f.seconds for f in qfe])) + t_pair * len(node_frames)),
                        bytes=float(np.mean([mfe[i].desc_bytes for i in node_frames]))))
    return out


def protocols(ctx: Context) -> list[Protocol]:
    out = []
    d = demo(ctx)
    ml = [f.label for f in d.mapping]
    mp = [f.pose for f in d.mapping]
    for light in ("night", "day"):
        frames = d.second[light]
        out.append(Protocol(
            f"demo: mapping tour (day) -> second tour ({light})",
            lambda det: demo_features(ctx, "mapping", det), ml,
            (lambda det, light=light: demo_features(ctx, light, det)), [f.label for f in frames],
            map_images=lambda: [f.image for f in d.mapping],
            query_images=(lambda frames=frames: [f.image for f in frames]),
            mask=d.mask, map_poses=mp, query_poses=[f.pose for f in frames],
            note="room labels from the renderer", short=f"demo day -> {light}"))
    routes = pepper_routes(ctx)
    if routes is not None:
        conf, fwd, rev, fi, ri = routes
        out.append(Protocol(
            "Pepper: forward loop (Edge_ folders) -> reverse loop",
            lambda det: pepper_features(ctx, "forward", det), [i.label for i in fi],
            lambda det: pepper_features(ctx, "reverse", det), [i.label for i in ri],
            map_images=lambda: [i.image for i in fi], query_images=lambda: [i.image for i in ri],
            note="undirected segment labels (Edge_XY and Edge_YX are the same segment)",
            short="Pepper forward -> reverse"))
        even = list(range(0, len(fi), 2))
        odd = list(range(1, len(fi), 2))
        out.append(Protocol(
            "Pepper: forward loop, even keyframes -> odd keyframes",
            lambda det: [pepper_features(ctx, "forward", det)[i] for i in even], [fi[i].label for i in even],
            lambda det: [pepper_features(ctx, "forward", det)[i] for i in odd], [fi[i].label for i in odd],
            map_images=lambda: [fi[i].image for i in even], query_images=lambda: [fi[i].image for i in odd],
            note="same run and direction, interleaved keyframes: an easy control, not another run",
            short="Pepper even -> odd keyframes"))
    return out


def run(ctx: Context) -> Section:
    sec = Section("Recognition with the paper's protocol")
    protos = protocols(ctx)
    det0, L0, st0 = hct.DEFAULT_DETECTOR, hct.DEFAULT_LAYERS, hct.DEFAULT_STRENGTH
    main_rows, sweep_rows, base_rows = [], [], []
    maps = {}
    detectors = ["sift", "orb"] if ctx.quick else ["sift", "orb", "akaze"]
    layer_opts = [1, 2, 3]
    strengths = ["response", "size"] + ([] if ctx.quick else ["norm"])
    for proto in protos:
        truth = proto.query_labels
        maj_label, maj = M.majority_baseline(truth)
        prev = M.previous_label_baseline(truth)
        n_areas = len(set(proto.map_labels))
        info = dict(protocol=proto.name, map_frames=len(proto.map_labels), query_frames=len(truth),
                    areas=n_areas, majority=maj, majority_label=maj_label, previous=prev)
        # 1) library defaults, every criterion / rule / filter
        s0 = _settings(det0, L0, st0, proto.mask)
        for crit in CRITERIA:
            m = build(proto, s0, crit)
            maps[(proto.name, crit)] = m
            for rule in ("hamming", "paper"):
                for filt in (None, "hmm"):
                    recs, t_enc, t_loc = localize(proto, m, s0, rule, filt)
                    node_labels = {n.label for n in m.nodes}
                    labs = [n.label for n in m.nodes]
                    rand_node = float(np.mean([labs.count(t) / len(labs) for t in truth]))
                    main_rows.append(dict(info, criterion=crit, rule=rule, filter=filt or "none", nodes=len(m),
                                          node_areas=len(node_labels),
                                          reachable=float(np.mean([t in node_labels for t in truth])),
                                          random_node=rand_node, rate=rate(recs),
                                          ms_loc=1000 * t_loc, recs=recs))
        # 2) sweep over detectors / layers / strengths (distance criterion)
        for det in detectors:
            for L in layer_opts:
                for st in strengths:
                    if st == "norm" and det != "sift":
                        continue
                    s = _settings(det, L, st, proto.mask)
                    m = build(proto, s, "distance")
                    md = build(proto, s, "every frame")
                    r = {}
                    for filt in (None, "hmm"):
                        r[filt] = rate(localize(proto, m, s, "hamming", filt)[0])
                    rd = rate(localize(proto, md, s, "hamming", None)[0])
                    sweep_rows.append(dict(info, detector=det, layers=L, strength=st, nodes=len(m),
                                           rate=r[None], rate_hmm=r["hmm"], rate_dense=rd))
        # 3) other descriptors against the same nodes (defaults, distance criterion)
        m = maps[(proto.name, "distance")]
        for b in _node_baselines(ctx, proto, m, with_kaze=not ctx.quick):
            base_rows.append(dict(info, nodes=len(m), **b))
    sec.data.update(main=main_rows, sweep=sweep_rows, base=base_rows, protos=[p.name for p in protos])

    # ----------------------------------------------------------------------- text
    sec.text(f"""
Protocol (paper Section IV-C): `hct.build_map` on the mapping run, then
`hct.Localizer(map, rule, filter).localize` on every frame of the test run. A node's
label is the most common area among the mapping frames assigned to it (`hct.topomap`);
a test frame is **correct when its node's label equals the frame's own area**. The
paper reports "about {pct(PAPER_RATE, 1)}" (COLD-Freiburg, 12 nodes; its three runs:
{", ".join(pct(x, 2) for x in PAPER_RUNS)}); the COLD images are not available here, so that
number cannot be re-measured, only compared with.

Baselines, computed on the same test frames: **majority** = always answer the area that
is most common in the test run (the best constant answer, in hindsight); **previous
true label** = answer each frame with the previous frame's *true* area (the first frame
counts as wrong) -- a temporal oracle that is right whenever the robot stays in the same
area, so it bounds from above what knowing "where I just was" is worth; no per-frame
method is expected to reach it. **pHash / SIFT / KAZE vs the same nodes** replace the HCT
code by another descriptor of the node frames (the map's nodes are those built by HCT
with the default settings and the `distance` criterion), so only the place descriptor
differs.

Map criteria: **paper** = Eq. 10 between consecutive frames with eta1 = 0.75, eta2 = 0.25;
**distance** = the library's criterion (similarity to the current node < 0.6, minimum gap
5 frames); **every frame** = every mapping frame is a node (the densest possible map, a
frame-retrieval view of the same task). Rules: **hamming** = highest rotation-minimised
similarity; **paper** = smallest Psi (Eq. 11 as intended). Filter **hmm** = the library's
causal sequence filter (`filter="hmm"`), **none** = every frame on its own, as in the paper.

Data sets: """ + "; ".join(f"**{p.name}** ({len(p.map_labels)} mapping frames, {len(p.query_labels)} test frames, "
                           f"{len(set(p.map_labels))} areas; {p.note})" for p in protos) + """.
Pepper areas are the undirected path segments of `tmap/conf.txt` (`Edge_01` and `Edge_10`
are both segment `0-1`, between PepperHome and Harvey); Pepper's camera is a forward-looking
perspective camera, so the reverse loop sees the corridors from the other side, and the
Pepper runs are keyframes rather than video. The branch folders and the offline sequence are
not used for recognition: the branches lead to places (Manipulation, Robotics) on no
Edge_ path, and the offline sequence has no labels.
""")
    # headline table: defaults, distance and paper criteria
    head = ["test", "map criterion", "nodes", "areas with a node", "rule", "filter", "HCT rate", "reachable",
            "random node", "majority", "previous true label", "paper (COLD)"]
    rows = []
    for r in main_rows:
        rows.append([r["protocol"], r["criterion"], r["nodes"], f"{r['node_areas']}/{r['areas']}", r["rule"],
                     r["filter"], pct(r["rate"]), pct(r["reachable"]), pct(r["random_node"]), pct(r["majority"]),
                     pct(r["previous"]),
                     pct(PAPER_RATE)])
    sec.text("`reachable` is the share of test frames whose area has at least one node, the most any "
             "rule could get on that map; `random node` is the expected rate of answering a uniformly random "
             "node of that map (chance for this map).")
    sec.table(head, rows, title=f"Area-level recognition rate, library defaults (detector {det0}, "
                               f"layers {L0}, strength {st0})")

    # generated reading
    lines = []
    for p in protos:
        rr = [r for r in main_rows if r["protocol"] == p.name]
        dist = next(r for r in rr if r["criterion"] == "distance" and r["rule"] == "hamming" and r["filter"] == "none")
        hmm = next(r for r in rr if r["criterion"] == "distance" and r["rule"] == "hamming" and r["filter"] == "hmm")
        pap = next(r for r in rr if r["criterion"] == "paper" and r["rule"] == "paper" and r["filter"] == "none")
        best = max(rr, key=lambda r: r["rate"])
        bl = [b for b in base_rows if b["protocol"] == p.name]
        bb = max(bl, key=lambda b: b["rate"]) if bl else None
        cmp_maj = "above" if dist["rate"] > dist["majority"] else "not above"
        cmp_rnd = "above" if dist["rate"] > dist["random_node"] else "not above"
        lines.append(
            f"- **{p.name}**: with the defaults (distance criterion, {dist['nodes']} nodes, per-frame hamming rule) "
            f"HCT labels {pct(dist['rate'])} of the frames correctly, {cmp_maj} the majority baseline "
            f"({pct(dist['majority'])}) and {cmp_rnd} a random node ({pct(dist['random_node'])}); the HMM filter gives {pct(hmm['rate'])}; the paper's own pipeline "
            f"(Eq. 10 map: {pap['nodes']} node(s), min-Psi rule) gives {pct(pap['rate'])}. Best HCT variant of "
            f"this table: {best['criterion']} / {best['rule']} / {best['filter']} at {pct(best['rate'])}"
            + (" (a one-node map, i.e. the constant answer). " if best["nodes"] <= 1 else ". ")
            + (f"Best other descriptor on the same nodes: {bb['method']} at {pct(bb['rate'])}"
               + (" -- better than HCT." if bb["rate"] > dist["rate"] else " -- not better than HCT.") if bb else ""))
    sec.text("Reading the table (generated from the numbers):\n\n" + "\n".join(lines))

    sec.table(["test", "method", "nodes", "rate", "ms/test frame", "bytes/node"],
              [[b["protocol"], b["method"], b["nodes"], pct(b["rate"]), b["ms"], b["bytes"]] for b in base_rows]
              + [[r["protocol"], "HCT defaults, hamming, no filter", r["nodes"], pct(r["rate"]), None, None]
                 for r in main_rows if r["criterion"] == "distance" and r["rule"] == "hamming" and r["filter"] == "none"],
              title="Other descriptors against the same map nodes", digits=1)

    sec.text("Settings sweep (map criterion `distance`, rule `hamming`): recognition rate per frame "
             "(`rate`), with the HMM filter (`hmm`), and against the every-frame map (`dense`).")
    sec.table(["test", "detector", "layers", "strength", "nodes", "rate", "hmm", "dense", "majority"],
              [[r["protocol"], r["detector"], r["layers"], r["strength"], r["nodes"], pct(r["rate"]),
                pct(r["rate_hmm"]), pct(r["rate_dense"]), pct(r["majority"])] for r in sweep_rows])

    # ----------------------------------------------------------------------- plots
    import matplotlib

    matplotlib.use("Agg")
    from hct.plot import plot_map

    for p in protos[:1] + [q for q in protos if q.name.startswith("Pepper: forward loop (")]:
        crit = "distance"
        m = maps[(p.name, crit)]
        r = next(r for r in main_rows if r["protocol"] == p.name and r["criterion"] == crit
                 and r["rule"] == "hamming" and r["filter"] == "none")
        fname = "recognition_" + ("demo_night" if p.name.startswith("demo") else "pepper") + ".png"
        plot_map(m, r["recs"], ctx.img_dir / fname, title=f"{p.name}: {len(m)} nodes, {pct(r['rate'])} correct")
        sec.figure(fname, f"{p.name}: map (distance criterion, defaults) and per-frame recognition")

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.8))
    names = [p.short for p in protos]
    x = np.arange(len(protos))
    series = [
        ("HCT defaults", [next(r["rate"] for r in main_rows if r["protocol"] == p.name and r["criterion"] == "distance"
                               and r["rule"] == "hamming" and r["filter"] == "none") for p in protos]),
        ("HCT + HMM", [next(r["rate"] for r in main_rows if r["protocol"] == p.name and r["criterion"] == "distance"
                            and r["rule"] == "hamming" and r["filter"] == "hmm") for p in protos]),
        ("SIFT matching", [next((b["rate"] for b in base_rows if b["protocol"] == p.name and b["method"].startswith("SIFT")), 0) for p in protos]),
        ("pHash", [next((b["rate"] for b in base_rows if b["protocol"] == p.name and b["method"].startswith("pHash, Hamming")), 0) for p in protos]),
        ("majority", [next(r["majority"] for r in main_rows if r["protocol"] == p.name) for p in protos]),
        ("previous true label", [next(r["previous"] for r in main_rows if r["protocol"] == p.name) for p in protos]),
    ]
    w = 0.8 / len(series)
    for k, (lab, vals) in enumerate(series):
        ax.bar(x + (k - len(series) / 2 + 0.5) * w, vals, w, label=lab)
    ax.axhline(PAPER_RATE, color="k", ls="--", lw=1, label="paper (COLD)")
    ax.set_xticks(x, names, fontsize=8)
    ax.set_ylabel("area-level recognition rate")
    ax.set_ylim(0, 1.25)
    ax.set_yticks(np.arange(0, 1.01, 0.2))
    ax.legend(fontsize=6, ncol=4, loc="upper center")
    savefig(fig, ctx.img_dir / "recognition_rates.png")
    sec.figure("recognition_rates.png", "Recognition rates: HCT (defaults), other descriptors on the same nodes, baselines")
    for r in main_rows:
        r.pop("recs", None)
    return sec
