"""Experiment 4: Table II analogue -- how similar are the codes of one place under
changed conditions, compared with the codes of different places? As distributions.

Demo: the same pose rendered in day light (reference) and under night light, cloudy
light, a second day image with fresh sensor noise, strong noise, and turned on the spot
by 90 degrees; "different places" pairs a reference with the changed image of a pose at
least 2.5 m away. Corridor: query i vs reference i (the other traversal) against query i
vs references more than 5 frames away."""

from __future__ import annotations

import time

import numpy as np

import hct

from . import baselines as B
from . import metrics as M
from .common import Context, encode_features, extract_one, savefig
from .datasets import demo, load_corridor
from .report import Section

CONDITIONS = ("night", "cloudy", "day, new noise", "day, noise sigma 8", "day, turned 90 deg")
MIN_APART = 2.5  # metres between 'different' places


def _lighting(name):
    from hct.synth import Lighting

    if name == "night":
        return Lighting.night()
    if name == "cloudy":
        return Lighting.cloudy()
    if name == "day, noise sigma 8":
        return Lighting(gain=1.0, noise_sigma=8.0)
    return Lighting.day()


def _render_sets(ctx, n_poses):
    from hct.synth import Renderer

    d = demo(ctx)
    step = max(1, len(d.mapping) // n_poses)
    poses = [d.mapping[i].pose for i in range(0, len(d.mapping), step)][:n_poses]
    ref_r = Renderer(d.plan, size=(d.mapping[0].image.shape[1], d.mapping[0].image.shape[0]))
    ref = [ref_r.render(p, rng=np.random.default_rng(ctx.seed + 100 + i)) for i, p in enumerate(poses)]
    out = {}
    for k, c in enumerate(CONDITIONS):
        r = Renderer(d.plan, size=ref_r.size, lighting=_lighting(c))
        ps = [(x, y, h + np.pi / 2) for x, y, h in poses] if c.endswith("90 deg") else poses
        out[c] = [r.render(p, rng=np.random.default_rng(ctx.seed + 1000 * (k + 1) + i)) for i, p in enumerate(ps)]
    return poses, ref, out, d.mask, d


def _pairs(poses, rng, limit=400):
    xy = np.array([p[:2] for p in poses])
    diff = [(i, j) for i in range(len(poses)) for j in range(len(poses))
            if i != j and np.hypot(*(xy[i] - xy[j])) >= MIN_APART]
    if len(diff) > limit:
        idx = rng.choice(len(diff), size=limit, replace=False)
        diff = [diff[k] for k in sorted(idx)]
    return diff


#: Census codes compared here: (method name, feature key, kind). "polar" needs a ring, so
#: it is not run on Corridor (a fisheye camera, not a mirror).
CENSUS = (("polar code, true ring (similarity)", "polar-true", "polar"),
          ("polar code, estimated ring (similarity)", "polar-est", "polar"),
          ("grid code (similarity)", "grid", "grid"))


def _methods(ctx):
    L0 = hct.DEFAULT_LAYERS
    m = [(name, "census", key) for name, key, _ in CENSUS]
    m += [(f"HCT {hct.DEFAULT_DETECTOR} L={L0} (similarity)", "hct", L0), (f"HCT {hct.DEFAULT_DETECTOR} L=3 (similarity)", "hct", 3),
         ("SIFT ratio-test matches", "match", "sift"), ("pHash similarity (1 - Hamming/64)", "phash", False),
         ("pHash similarity, cyclic", "phash", True)]
    if not ctx.quick:
        m.insert(3, ("KAZE ratio-test matches", "match", "kaze"))
    return m


def _score_fn(kind, arg, fa, fb, ha, hb):
    if kind == "census":
        return hct.query_similarity(fa[arg], fb[arg])  # a grid query weighs its own bits
    if kind == "hct":
        return hct.similarity(encode_features(fa[hct.DEFAULT_DETECTOR], layers=arg),
                              encode_features(fb[hct.DEFAULT_DETECTOR], layers=arg))
    if kind == "match":
        return float(B.ratio_matches(fa[arg].desc, fb[arg].desc))
    bits_a, bits_b = ha[None, :], hb[None, :]
    d = (B.cyclic_hamming_matrix if arg else B.hamming_matrix)(bits_a, bits_b)[0, 0]
    return 1.0 - d / 64.0


def run(ctx: Context) -> Section:
    sec = Section("Same place under changed conditions vs different places (Table II analogue)")
    n_poses = 8 if ctx.quick else 40
    poses, ref, changed, mask, d = ctx.memo(("conditions-render",), lambda: _render_sets(ctx, n_poses))
    dets = sorted({hct.DEFAULT_DETECTOR, "sift"} | ({"kaze"} if not ctx.quick else set()))

    from hct.mask import estimate_ring

    est = ctx.memo(("demo-estimated-ring",), lambda: estimate_ring(d.mapping[0].image))

    def feats(images):
        out = [{det: extract_one(im, det, mask) for det in dets} for im in images]
        for f, im in zip(out, images):
            f["polar-true"] = hct.encode_image(im, kind="polar", mask=mask)
            f["polar-est"] = hct.encode_image(im, kind="polar", mask=est)
            f["grid"] = hct.encode_image(im, kind="grid")
        return out

    fref = feats(ref)
    fchg = {c: feats(changed[c]) for c in CONDITIONS}
    href = [B.phash_bits(im) for im in ref]
    hchg = {c: [B.phash_bits(im) for im in changed[c]] for c in CONDITIONS}
    rng = np.random.default_rng(ctx.seed)
    diff = _pairs(poses, rng)
    methods = _methods(ctx)
    rows = []
    dist = {}
    for c in CONDITIONS:
        for name, kind, arg in methods:
            same = [_score_fn(kind, arg, fref[i], fchg[c][i], href[i], hchg[c][i]) for i in range(len(poses))]
            other = [_score_fn(kind, arg, fref[i], fchg[c][j], href[i], hchg[c][j]) for i, j in diff]
            dist[(c, name)] = (same, other)
            rows.append([c, name, float(np.median(same)), float(np.median(other)), M.roc_auc(same, other)])
    # Corridor
    cor_rows = []
    if ctx.data_dir is not None and (ctx.data_dir / "corridor").is_dir():
        limit = 40 if ctx.quick else None
        cor = ctx.memo(("corridor", limit), lambda: load_corridor(ctx.data_dir, limit=limit))
        n = len(cor.queries)
        fq = {det: ctx.features("corridor/query", lambda: [i.image for i in cor.queries], det) for det in dets}
        fr = {det: ctx.features("corridor/ref", lambda: [i.image for i in cor.refs], det) for det in dets}
        fq["grid"] = [hct.encode_image(i.image, kind="grid") for i in cor.queries]
        fr["grid"] = [hct.encode_image(i.image, kind="grid") for i in cor.refs]
        keys = list(dets) + ["grid"]
        hq = [B.phash_bits(i.image) for i in cor.queries]
        hr = [B.phash_bits(i.image) for i in cor.refs]
        cdiff = [(i, j) for i in range(n) for j in range(n) if abs(i - j) > 5]
        if len(cdiff) > 2000:
            idx = rng.choice(len(cdiff), size=2000, replace=False)
            cdiff = [cdiff[k] for k in sorted(idx)]
        for name, kind, arg in methods:
            if kind == "census" and arg.startswith("polar"):
                continue

            def sc(i, j):
                return _score_fn(kind, arg, {k: fq[k][i] for k in keys}, {k: fr[k][j] for k in keys}, hq[i], hr[j])
            same = [sc(i, i) for i in range(n)]
            other = [sc(i, j) for i, j in cdiff]
            dist[("Corridor", name)] = (same, other)
            cor_rows.append(["Corridor query i vs ref i", name, float(np.median(same)), float(np.median(other)),
                             M.roc_auc(same, other)])
    sec.data.update(rows=rows + cor_rows)

    sec.text(f"""
Demo: {len(poses)} poses along the mapping tour, each rendered as a day reference and under
each changed condition (same pose; "turned 90 deg" = same position, heading + 90 degrees,
day light). Same place = reference vs changed image of the same pose; different places =
reference vs changed image of a pose at least {MIN_APART} m away ({len(diff)} pairs). Keypoints
inside the mirror ring. Census codes with the library defaults of their kind: the polar code
with the renderer's true ring and with the ring `hct.estimate_ring` finds in the first
mapping frame; the grid code on the whole image (on the demo it sees the mirror image as
an ordinary picture, so a turn on the spot changes it). **AUC** = probability that a same-place pair scores higher than a
different-place pair (0.5 = no separation, 1 = perfect). Corridor: query i vs ref i
against query i vs refs more than 5 frames away.
""")
    sec.table(["condition", "method", "median same place", "median different places", "AUC"],
              rows + cor_rows, digits=3)
    lines = []
    hname = next(m[0] for m in methods if m[1] == "hct")
    pname = CENSUS[0][0]
    for c in list(CONDITIONS) + (["Corridor"] if cor_rows else []):
        r = [x for x in rows + cor_rows if (x[0] == c or (c == "Corridor" and x[0].startswith("Corridor")))]
        h = next(x for x in r if x[1] == hname)
        ph = next(x for x in r if x[1].startswith("pHash similarity (1"))
        pol = next((x for x in r if x[1] == pname), None)
        grd = next((x for x in r if x[1] == CENSUS[2][0]), None)
        best = max(r, key=lambda x: x[4])
        lines.append(f"- {c}: " + (f"polar code (true ring) AUC {pol[4]:.2f} (medians {pol[2]:.2f} same vs {pol[3]:.2f} "
                                   "different); " if pol else "")
                     + (f"grid code AUC {grd[4]:.2f}; " if grd else "")
                     + f"HCT (defaults) AUC {h[4]:.2f} (medians {h[2]:.2f} same vs {h[3]:.2f} different); "
                     f"pHash AUC {ph[4]:.2f}; best: {best[1]} AUC {best[4]:.2f}.")
    # AUC at a glance
    mnames = [m[0] for m in methods]
    conds = list(CONDITIONS) + (["Corridor"] if cor_rows else [])
    auc = {(x[0] if not x[0].startswith("Corridor") else "Corridor", x[1]): x[4] for x in rows + cor_rows}
    sec.table(["condition"] + mnames, [[c] + [auc.get((c, m)) for m in mnames] for c in conds], digits=2,
              title="AUC (same place vs different places) at a glance; '-' = not run (polar needs a mirror ring)")
    sec.data["auc"] = auc
    sec.text("Reading the table (generated):\n\n" + "\n".join(lines))

    # Table II-style example: one pose, day / cloudy / night
    sec.text(f"**Table II layout at one pose** (pose {len(ref) // 2} of the sample, at "
             f"({poses[len(ref) // 2][0]:.2f} m, {poses[len(ref) // 2][1]:.2f} m); day = the reference render, "
             "cloudy and night = the changed renders; times on one core).")
    ex = {"day": ref[len(ref) // 2], "cloudy": changed["cloudy"][len(ref) // 2], "night": changed["night"][len(ref) // 2]}
    exf, ext, exc, exe = {}, {}, {}, {}
    for k, im in ex.items():
        for det in ("sift", "kaze") if not ctx.quick else ("sift",):
            t0 = time.perf_counter()
            exf[(k, det)] = extract_one(im, det, mask)
            ext[(k, det)] = time.perf_counter() - t0
        f = exf[(k, hct.DEFAULT_DETECTOR)]
        t0 = time.perf_counter()
        exc[k] = encode_features(f)
        exe[k] = time.perf_counter() - t0
    names = list(ex)
    trows = []
    for det in ("sift", "kaze") if not ctx.quick else ("sift",):
        trows.append([f"{det.upper()} features"] + [len(exf[(k, det)]) for k in names])
        trows.append([f"{det.upper()} extraction (ms)"] + [1000 * ext[(k, det)] for k in names])
        trows.append([f"{det.upper()} matches with the other two"] + [
            " / ".join(f"{o}: {B.ratio_matches(exf[(k, det)].desc, exf[(o, det)].desc)}" for o in names if o != k)
            for k in names])
    trows.append(["HCT code (layers separated by a space)"] + ["`" + " ".join(exc[k].bits) + "`" for k in names])
    trows.append(["total HCT bits"] + [exc[k].total_bits for k in names])
    trows.append(["rank product (Eq. 6)"] + [hct.rank_product(exc[k]) for k in names])
    trows.append(["rank / bits (row k)"] + [sum(exc[k].ranks) / max(1, exc[k].total_bits) for k in names])
    trows.append(["similarity, Omega, Phi with the other two"] + [
        " / ".join(f"{o}: {hct.similarity(exc[k], exc[o]):.2f}, {hct.omega(exc[k], exc[o]):.3f}, {hct.phi(exc[k], exc[o]):.3g}"
                   for o in names if o != k) for k in names])
    trows.append(["HCT encode from keypoints (ms)"] + [1000 * exe[k] for k in names])
    sec.table(["row"] + names, trows, digits=2)

    # plots
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [m[0] for m in methods if "cyclic" not in m[0] and "L=3" not in m[0] and "estimated" not in m[0]]
    rows_k = [[("night", n) for n in shown]] + ([[("Corridor", n) for n in shown if ("Corridor", n) in dist]]
                                                 if cor_rows else [])
    ncol = max(len(r) for r in rows_k)
    nrow = len(rows_k)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.0 * ncol, 2.7 * nrow), squeeze=False)
    for ax in axes.ravel():
        ax.set_visible(False)
    for ri, rk in enumerate(rows_k):
        for ci, key in enumerate(rk):
            _hist(axes[ri, ci], key, dist[key])
    axes[0, 0].legend(fontsize=6)
    savefig(fig, ctx.img_dir / "conditions_histograms.png")
    sec.figure("conditions_histograms.png", "Score distributions, same place vs different places: demo day vs "
               "night (top) and Corridor query vs reference (bottom)")

    from hct.plot import plot_similarity_distributions

    for name, fname, cap in ((pname, "conditions_polar.png", "Polar code (defaults, true ring)"),
                             (hname, "conditions_hct.png", "HCT similarity (defaults)")):
        groups = [("different places (night)", dist[("night", name)][1])] + [
            (f"same pose, {c}", dist[(c, name)][0]) for c in CONDITIONS]
        plot_similarity_distributions(groups, ctx.img_dir / fname,
                                      title=f"{name}: same pose under changed conditions vs different places")
        sec.figure(fname, f"{cap} of the same pose under each condition, and of different places")
    return sec


def _hist(ax, key, sd) -> None:
    same, other = sd
    ax.set_visible(True)
    lo, hi = min(min(same), min(other)), max(max(same), max(other))
    bins = np.linspace(lo, hi if hi > lo else lo + 1, 25)
    ax.hist(other, bins=bins, alpha=0.6, density=True, label="different places")
    ax.hist(same, bins=bins, alpha=0.6, density=True, label="same place")
    ax.set_title(f"{key[0]}: {key[1]}", fontsize=7)
    ax.tick_params(labelsize=6)
