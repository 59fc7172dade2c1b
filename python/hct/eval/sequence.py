"""Experiment: sequence localisation (``Localizer(filter="sequence")``, issue 17).

For each test -- the demo tours (day map, second tour at night and by day, with and
without spins; the default polar code), Pepper (forward loop -> reverse loop, grid
code), Corridor (ref -> query, grid code) and the Nordland dev slice (summer map of
every frame -> winter, the default grid code and the ``structure`` grid with both
neighbour planes) -- every query frame is localised by ``hct.Localizer`` with single
frames, the HMM filter, and the sequence filter at several lengths. Demo and Pepper
count the node's area label; Corridor and Nordland count the matched mapping frame
within the data set's +-2 frames (Nordland leaves blank/tunnel frames out, as its
PROVENANCE.txt says).

Next to it, SeqSLAM's own matcher (patch-normalised sum of absolute differences of
64x32 gray thumbnails, 8x8 patches) through *the same* sequence search
(``hct._core.SequenceFilter`` over the same mapping frames).

The confidence of each filter is fitted here (logistic on the margin, see
:mod:`hct.confidence`) on the demo tours and Pepper, and its reliability is shown on
those and on the held-out Corridor and Nordland; then precision-recall of "known
place" (accept a recognition when its confidence is high), with the recall at 100 %
precision. The paired rule of :mod:`hct.eval.recommend` decides whether "sequence"
becomes the default filter of ``hct localize``."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from hct import _core, confidence as C
from hct.localize import Localizer
from hct.pipeline import FrameCode, Settings, encode_frames
from hct.sequence import DEFAULT_LENGTH, DEFAULT_MAX_STEP
from hct.topomap import build_map

from .recommend import decide, paired
from .report import Section, pct

#: The structure grid that issue 16 measured on Nordland (the likely new default).
STRUCTURE = dict(stat="structure", planes=((1, 0), (0, 1)))
EVERY_FRAME = dict(criterion="distance", min_similarity=2.0, min_gap=1)


@dataclass
class Case:
    test: str
    code: str
    kind: str
    map: object
    queries: list
    judge: object  # (recognition, query position) -> bool or None (not scored)
    map_images: list = field(repr=False, default_factory=list)
    query_images: list = field(repr=False, default_factory=list)
    dev: bool = False  # used to fit the confidence
    group: str = ""


def _labelled(images, labels, settings):
    return [FrameCode(fc.index, fc.code, label=labels[fc.index]) for fc in encode_frames(images, settings)]


def _by_label(r, i):
    return r.correct


def cases(ctx) -> list[Case]:
    from .datasets import demo, load_corridor, load_nordland, pepper_routes

    out = []
    d = demo(ctx)
    m = build_map(d.mapping)  # hct map's defaults
    for light in ("night", "night+spin", "day", "day+spin"):
        frames = d.frames(light)
        qs = _labelled([f.image for f in frames], [f.label for f in frames], m.settings)
        out.append(Case(f"demo day -> {light.replace('+spin', ' + spins')}", "polar (default)", "polar", m, qs,
                        _by_label, [f.image for f in d.mapping], [f.image for f in frames], dev=True, group="demo"))
    routes = pepper_routes(ctx)
    if routes is not None:
        _, _, _, fi, ri = routes
        s = Settings(code="grid")
        mf = _labelled([i.image for i in fi], [i.label for i in fi], s)
        pm = build_map(mf, settings=s)
        qs = _labelled([i.image for i in ri], [i.label for i in ri], pm.settings)
        out.append(Case("Pepper forward -> reverse", "grid (default)", "grid", pm, qs, _by_label,
                        [i.image for i in fi], [i.image for i in ri], dev=True, group="Pepper"))
    if ctx.data_dir is not None and (ctx.data_dir / "corridor").is_dir():
        cor = load_corridor(ctx.data_dir, limit=60 if ctx.quick else None)
        s = Settings(code="grid")
        cm = build_map(list(encode_frames([i.image for i in cor.refs], s)), settings=s, **EVERY_FRAME)
        qs = list(encode_frames([i.image for i in cor.queries], cm.settings))
        out.append(Case("Corridor ref -> query", "grid (default)", "grid", cm, qs,
                        lambda r, i, pos=cor.positives: r.map_frame in pos[i],
                        [i.image for i in cor.refs], [i.image for i in cor.queries], group="Corridor"))
    if ctx.data_dir is not None and (ctx.data_dir / "nordland").is_dir():
        nl = load_nordland(ctx.data_dir, limit=150 if ctx.quick else None)
        size = (nl.summer[0].shape[1], nl.summer[0].shape[0])
        for code, opts in (("grid (default)", {}), ("grid structure h+v", STRUCTURE)):
            s = Settings(code="grid", code_options=opts, image_size=size)
            nm = build_map(list(encode_frames(nl.summer, s)), settings=s, **EVERY_FRAME)
            qs = list(encode_frames(nl.winter, s))
            out.append(Case("Nordland summer -> winter", code, "grid", nm, qs,
                            lambda r, i, blank=nl.blank: None if blank[i] else abs(r.map_frame - i) <= 2,
                            nl.summer, nl.winter, group="Nordland"))
    return out


def lengths(quick: bool) -> tuple[int, ...]:
    return (1, DEFAULT_LENGTH) if quick else tuple(sorted({1, 5, 10, DEFAULT_LENGTH}))


NO_PRIOR = f"sequence {DEFAULT_LENGTH}, no speed prior"


def methods(quick: bool):
    out = [("single frame", dict(filter=None)), ("HMM", dict(filter="hmm"))]
    out += [(f"sequence {n}", dict(filter="sequence", length=n)) for n in lengths(quick)]
    # the search alone, without the online speed prior (docs/design.md, round 2)
    out.append((NO_PRIOR, dict(filter="sequence", length=DEFAULT_LENGTH, speed_prior=False)))
    return out


def run_case(case: Case, kw) -> dict:
    t = time.perf_counter()
    recs = Localizer(case.map, **kw).localize_codes(case.queries, settings=case.map.settings)
    dt = time.perf_counter() - t
    judged = [(case.judge(r, i), r) for i, r in enumerate(recs)]
    judged = [(bool(ok), r) for ok, r in judged if ok is not None]
    return dict(rate=float(np.mean([ok for ok, _ in judged])) if judged else float("nan"),
                ok=[ok for ok, _ in judged], margin=[r.margin for _, r in judged], score=[r.score for _, r in judged],
                conf=[r.confidence for _, r in judged], fps=len(recs) / dt if dt > 0 else float("inf"),
                frames=[r.map_frame for r in recs])


# ------------------------------------------------------------------ SeqSLAM baseline
def patch_normalised(image, size=(64, 32), patch=8) -> np.ndarray:
    """SeqSLAM's image: gray thumbnail, each ``patch`` x ``patch`` block to zero mean, unit std."""
    g = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    g = cv2.resize(g, size, interpolation=cv2.INTER_AREA).astype(np.float64)
    h, w = g.shape
    b = g.reshape(h // patch, patch, w // patch, patch)
    mean = b.mean(axis=(1, 3), keepdims=True)
    sd = b.std(axis=(1, 3), keepdims=True)
    return ((b - mean) / np.where(sd > 1e-9, sd, 1.0)).reshape(-1)


def sad_matrix(queries, refs) -> np.ndarray:
    R = np.stack([patch_normalised(i) for i in refs])
    return np.stack([np.abs(patch_normalised(q)[None, :] - R).mean(axis=1) for q in queries])


def matrix_sequence(D: np.ndarray, m, length: int) -> list[int]:
    """Best mapping frame per query row of a distance matrix, through the sequence search."""
    f = _core.SequenceFilter(list(m.assignment), [fr.session for fr in m.frames], list(m.edges), len(m),
                             length=length, max_step=DEFAULT_MAX_STEP)
    out = []
    for row in D:
        f.push(np.ascontiguousarray(row, dtype=np.float64), 1)
        out.append(int(np.argmin(f.costs())))
    return out


def sad_rate(case: Case, D: np.ndarray, length: int) -> float:
    from hct.localize import Recognition

    best = matrix_sequence(D, case.map, length)
    oks = []
    for i, j in enumerate(best):
        node = case.map.assignment[j]
        r = Recognition(frame=i, node=node, score=0.0, label=case.map.nodes[node].label, top_k=(),
                        true_label=case.queries[i].label, map_frame=j)
        ok = case.judge(r, i)
        if ok is not None:
            oks.append(bool(ok))
    return float(np.mean(oks)) if oks else float("nan")


# ------------------------------------------------------------------ known place
def pr_curve(conf, ok):
    """(precision, recall) after each accepted frame, most confident first; recall over all frames."""
    order = np.argsort(-np.asarray(conf, dtype=np.float64), kind="stable")
    y = np.asarray(ok, dtype=bool)[order]
    tp = np.cumsum(y)
    k = np.arange(1, len(y) + 1)
    return tp / k, tp / max(1, len(y))


def recall_at_full_precision(conf, ok) -> float:
    """Largest recall (over all frames) with no wrong answer accepted; ties in confidence
    are accepted together."""
    c = np.asarray(conf, dtype=np.float64)
    y = np.asarray(ok, dtype=bool)
    if not len(y):
        return float("nan")
    wrong = c[~y]
    if not len(wrong):
        return 1.0
    return float(np.sum(y & (c > wrong.max())) / len(y))


def average_precision(conf, ok) -> float:
    p, r = pr_curve(conf, ok)
    y = np.asarray(ok, dtype=bool)[np.argsort(-np.asarray(conf, dtype=np.float64), kind="stable")]
    return float(np.sum(p[y]) / max(1, y.sum()))


# ------------------------------------------------------------------ the section
def run(ctx) -> Section:
    sec = Section("Sequence localisation")
    try:
        cs = cases(ctx)
    except FileNotFoundError as exc:
        sec.text(f"Skipped: {exc}")
        return sec
    meths = methods(ctx.quick)
    results = {}
    for c in cs:
        ctx.log(f"  sequence: {c.test}, {c.code} ({len(c.queries)} frames, map {len(c.map.frames)} frames)")
        for name, kw in meths:
            results[(c.test, c.code, name)] = run_case(c, kw)
    seq_name = f"sequence {DEFAULT_LENGTH}"

    # consistency: the matrix route (used for SeqSLAM) equals the Localizer on our codes
    c0 = cs[-1]
    from hct.sequence import UnitDistances

    ud = UnitDistances(c0.map.frame_codes)
    D0 = np.stack([ud(q.code) for q in c0.queries])
    same = matrix_sequence(D0, c0.map, DEFAULT_LENGTH) == results[(c0.test, c0.code, seq_name)]["frames"]

    head = ["test", "code", "map frames"] + [n for n, _ in meths]
    rows = []
    for c in cs:
        rows.append([c.test, c.code, len(c.map.frames)] + [pct(results[(c.test, c.code, n)]["rate"]) for n, _ in meths])
    sad = {}
    for c in cs:
        if c.code.startswith("grid structure"):
            continue  # one SAD row per test
        D = sad_matrix(c.query_images, c.map_images)
        sad[c.test] = {n: sad_rate(c, D, n) for n in lengths(ctx.quick)}
        rows.append([c.test, "SeqSLAM SAD 64x32", len(c.map.frames), "-", "-"]
                    + [pct(sad[c.test][n]) for n in lengths(ctx.quick)] + ["-"])
    sec.text(f"""
Every query frame of each test localised by `hct.Localizer` (single frames: `filter=None`;
`HMM`: `filter="hmm"` with its defaults; `sequence N`: `filter="sequence", length=N`,
max_step {DEFAULT_MAX_STEP}, with the online speed prior (the default); `{NO_PRIOR}`: the
path search alone, `speed_prior=False`). Demo and Pepper: the node's area label is right; Corridor and
Nordland: the matched mapping frame is within +-2 frames (Nordland without its blank and
tunnel frames). The demo and Pepper maps are `hct map`'s default maps (nodes from scene
changes); Corridor and Nordland maps have a node per frame. SeqSLAM rows: patch-normalised
SAD of 64x32 thumbnails through the same sequence search (single frames: sequence 1).
Check: the distance-matrix route used for SeqSLAM gives the Localizer's matched frames on
{c0.test} ({c0.code}): {'yes' if same else 'NO'}.
""")
    sec.table(head, rows, title="Recognition rate by filter and sequence length")
    spin = next((c for c in cs if c.test.endswith("night + spins")), None)
    if spin is not None:
        from hct.matrixplot import plot_matrix

        recs = Localizer(spin.map, filter="sequence").localize_codes(spin.queries, settings=spin.map.settings)
        plot_matrix(spin.map, recs, spin.queries, ctx.img_dir / "sequence_matrix.png",
                    title=f"{spin.test}: z-scored distances, matched mapping frames ({seq_name})")
        sec.figure("sequence_matrix.png", f"{spin.test}: the distance matrix with the path the sequence filter "
                   "matched (diagonals: driving; falling diagonals: the other way; vertical runs: spins on the spot)")
    speed = [[c.test, c.code, len(c.map.frames)] + [f"{results[(c.test, c.code, n)]['fps']:.0f}" for n, _ in meths]
             for c in cs]
    sec.table(head, speed, title="Frames per second of Localizer.localize_codes (codes given; this machine, shared)")

    # paired rule: sequence (default length) against single frames, over all tests
    prow = []
    for c in cs:
        for name in ("single frame", seq_name, "HMM"):
            prow.append(dict(test=(c.test, c.code), method=name, rate=results[(c.test, c.code, name)]["rate"]))
    stats = paired(prow, "method", "rate", "single frame", ("test",))
    choice, why = decide(stats, "single frame")
    sec.data.update(results={"|".join(k): v["rate"] for k, v in results.items()}, choice=choice, why=why, sad=sad)

    # confidence: fit on the dev tests, reliability on dev and held out
    fits = {}
    for filt, name in ((None, "single frame"), ("hmm", "HMM"), ("sequence", seq_name)):
        # one fit over all dev tests: Pepper alone is too small and too hard to fit the grid kind on
        dev = [results[(c.test, c.code, name)] for c in cs if c.dev]
        if dev:
            x = np.concatenate([np.stack([np.minimum(r["margin"], 1e3), r["score"]], axis=1) for r in dev])
            y = np.concatenate([r["ok"] for r in dev])
            fits[filt] = C.fit_logistic(x, y, monotone=True)
    def fitted(filt, r):
        a, b, cc = fits[filt]
        return [1 / (1 + np.exp(-(a + b * min(mg, 1e3) + cc * sc))) for mg, sc in zip(r["margin"], r["score"])]

    rel_rows = []
    for filt, name in ((None, "single frame"), ("hmm", "HMM"), ("sequence", seq_name)):
        for part, sel in (("dev (demo, Pepper)", lambda c: c.dev), ("held out (Corridor, Nordland)", lambda c: not c.dev)):
            conf, ok = [], []
            for c in cs:
                if not sel(c):
                    continue
                r = results[(c.test, c.code, name)]
                conf += fitted(filt, r)
                ok += r["ok"]
            if not ok:
                continue
            for lo, hi, n, acc in C.reliability(conf, ok, bins=5):
                rel_rows.append([name, part, f"{lo:.1f}-{hi:.1f}", n, pct(acc) if n else "-",
                                 f"{np.mean([x for x in conf if lo <= x < hi or (hi == 1.0 and x == 1.0)]):.2f}" if n else "-"])
    fit_rows = [[str(f), f"{a:.3f}", f"{b:.3f}", f"{cc:.3f}"] for f, (a, b, cc) in fits.items()]
    stored = {k: v for k, v in C.CALIBRATION.items()}
    agree = all(k in stored and np.allclose(stored[k], v, atol=5e-3) for k, v in fits.items())
    sec.data["fits"] = fits
    sec.text(f"""
**Confidence.** `confidence = 1 / (1 + exp(-(a + b * margin + c * score)))` per filter
(margin and score: see `hct.confidence`), fitted by maximum likelihood on the dev tests (demo tours, Pepper), b and c held >= 0,
together, one fit per filter for all code kinds. `hct.confidence.CALIBRATION` holds {'this fit' if agree else
'**another fit than this run** (update it from the table)'}.
""")
    sec.table(["filter", "a", "b (margin)", "c (score)"], fit_rows, title="Fitted calibration")
    sec.table(["filter", "tests", "confidence", "frames", "right", "mean confidence"], rel_rows,
              title="Reliability: in each confidence bin, how often the answer is right")

    # known place: precision-recall of accepting an answer by its confidence
    kp = []
    for group in ("demo", "Pepper", "Corridor", "Nordland"):
        for filt, name in ((None, "single frame"), ("sequence", seq_name)):
            sel = [c for c in cs if c.group == group]
            for c in sel:
                r = results[(c.test, c.code, name)]
                if not r["ok"]:
                    continue
                conf = fitted(filt, r)
                kp.append([c.test, c.code, name, len(r["ok"]), pct(np.mean(r["ok"])),
                           pct(recall_at_full_precision(conf, r["ok"])), f"{average_precision(conf, r['ok']):.3f}"])
    sec.table(["test", "code", "filter", "frames", "right (recall at 0 threshold)", "recall at 100 % precision",
               "average precision"], kp, title="Known place: accept an answer when its confidence (this run's fit) is high enough")

    # generated reading
    lines = []
    for c in cs:
        r1 = results[(c.test, c.code, "single frame")]["rate"]
        rs = results[(c.test, c.code, seq_name)]["rate"]
        rh = results[(c.test, c.code, "HMM")]["rate"]
        lines.append(f"- {c.test} ({c.code}): single frames {pct(r1)}, HMM {pct(rh)}, {seq_name} {pct(rs)}.")
    sec.text("Reading (generated):\n\n" + "\n".join(lines) + f"\n\nPaired rule (hct.eval.recommend) for the default "
             f"filter of `hct localize`, {seq_name} and HMM against single frames over the {len(cs)} tests: "
             f"{why} -> **{choice}**.")
    return sec
