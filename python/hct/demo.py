"""``hct demo``: the whole pipeline on built-in synthetic data, in under a minute.

:func:`run` renders an indoor floor plan seen by an omnidirectional camera
(:mod:`hct.synth`; nothing is downloaded), drives a mapping tour in day light and a
second, different tour through the same rooms at night and in day light, builds a
topological map with the library's default code (the polar census) from the mapping
tour, localises every frame of the second tour, and compares the result with
baselines. It writes into ``out_dir``:

- ``map.png`` -- the polar-census map and the night localisation (:func:`hct.plot.plot_map`);
- ``hull.png`` -- one node frame with its hull layers and census bits (:func:`hct.draw.draw_hull`);
- ``frames.png`` -- the same spot in the mapping tour (day) and in the second tour (night);
- ``map.hctmap`` -- the map (load it with ``hct.Map.load``);
- ``recognition.csv`` -- one line per test frame;
- ``summary.txt`` -- the table that :func:`run` returns.

The slow baselines (the paper's hull census and SIFT ratio-test matching, both from
SIFT keypoints at about 60 ms a frame) are measured on every n-th test frame (about
:data:`BASELINE_FRAMES` per lighting) against the frames of the polar map's nodes, and
the polar census is shown on the same frames next to them; the table says how many
frames and which map each row used. ``hct eval`` has the full comparison.

Everything follows from ``seed``: the same seed gives the same files and numbers.

Example
-------
>>> import hct.demo
>>> print(hct.demo.run(out_dir="hct-demo", frames=300))      # doctest: +SKIP
"""

from __future__ import annotations

import csv
import io
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ._atomic import write_atomic

__all__ = ["run", "DEFAULT_FRAMES", "BASELINE_FRAMES"]

#: Mapping frames rendered by default (the second tour has as many).
DEFAULT_FRAMES = 300
#: Test frames per lighting the slow baselines (hull census, SIFT matching) are measured on.
BASELINE_FRAMES = 50
#: The paper's reported average recognition rate (COLD-Freiburg).
PAPER_RATE = 0.667


def _pct(x) -> str:
    return f"{100 * x:5.1f} %"


def _log(progress, t0, msg):
    if progress:
        print(f"[demo {time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)


def _bar(progress, items, desc: str, total: int | None = None):
    """``items`` with a progress bar on stderr (every stage that can take over 2 s)."""
    if not progress:
        return items
    from tqdm import tqdm

    return tqdm(items, desc=desc, total=total, unit="frame", file=sys.stderr, leave=False)


def _majority(truth):
    from collections import Counter

    c = Counter(truth)
    best = max(c.values())
    lab = next(x for x in truth if c[x] == best)
    return sum(t == lab for t in truth) / len(truth)


def _previous(truth):
    return sum(truth[i] == truth[i - 1] for i in range(1, len(truth))) / len(truth)


def run(out_dir="hct-demo", frames: int = DEFAULT_FRAMES, seed: int = 0, progress: bool = True) -> str:
    """Render, map, localise, compare; write pictures and files; return a summary table.

    Parameters
    ----------
    out_dir : path
        Output folder (created).
    frames : int
        Frames of the mapping tour and of the second tour (default 300, 512x384).
    seed : int
        Seed of the floor plan and of the sensor noise.
    progress : bool
        Log the steps to stderr, with a progress bar for the long ones.

    Returns
    -------
    str
        The summary table (also written to ``out_dir/summary.txt``).
    """
    import cv2

    import hct
    from hct.draw import draw_hull, save_png
    from hct.eval.baselines import hamming_matrix, match_matrix, phash
    from hct.localize import Localizer
    from hct.mask import RingMask
    from hct.pipeline import FrameCode, Settings
    from hct.plot import plot_map
    from hct.synth import FloorPlan, Lighting, Tour, render_tour
    from hct.topomap import build_map

    frames = int(frames)
    if frames < 2:
        raise ValueError(f"frames must be at least 2, got {frames}")
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    size = (512, 384)

    # 1. Render: a mapping tour in day light, a different tour at night and in day light.
    plan = FloorPlan.generate(seed=seed)
    mapping_tour = Tour.mapping(plan, frames=frames)
    second_tour = Tour.second(plan, frames=frames)
    rt = render_tour(plan, mapping_tour, size=size, lighting=Lighting.day(), seed=seed)
    ring = rt.ring
    mapping = list(_bar(progress, rt, "rendering the mapping tour (day)", frames))
    tests = {
        "night": list(_bar(progress, render_tour(plan, second_tour, size=size, lighting=Lighting.night(),
                                                 seed=seed + 1), "rendering the second tour (night)", frames)),
        "day": list(_bar(progress, render_tour(plan, second_tour, size=size, lighting=Lighting.day(),
                                               seed=seed + 2), "rendering the second tour (day)", frames)),
    }
    _log(progress, t0, f"rendered {len(mapping)} mapping + 2 x {len(second_tour)} test frames, rooms: {', '.join(plan.rooms)}")

    # 2. The polar census of the ring for every frame.
    mask = RingMask(center=tuple(ring.center), inner=float(ring.inner), outer=float(ring.outer))
    # What the default code="auto" picks for this mirror camera: the polar census of the ring.
    polar = Settings(code="polar", mask=mask, image_size=size)
    t_polar = []

    def polar_run(run_frames):
        fcs = []
        for f in run_frames:
            ta = time.perf_counter()
            code = hct.encode_image(f.image, kind="polar", mask=mask, **polar.options)
            t_polar.append(time.perf_counter() - ta)
            fcs.append(FrameCode(index=f.index, code=code, timestamp=f.timestamp, pose=tuple(f.pose), label=f.label))
        return fcs

    map_pc = polar_run(mapping)
    test_pc = {k: polar_run(v) for k, v in tests.items()}
    pm = build_map(map_pc, settings=polar)
    pm_all = build_map(map_pc, settings=polar, min_similarity=1.1, min_gap=1)
    pm.save(out / "map.hctmap")
    _log(progress, t0, f"polar census of all frames ({polar.options['sectors']} sectors x {polar.options['bands']} "
                       f"bands), map: {len(pm)} nodes")

    # 3. Localise every test frame with the polar map.
    results = {}
    for k in tests:
        ta = time.perf_counter()
        precs = Localizer(pm).localize(test_pc[k], settings=polar)
        t_ploc = (time.perf_counter() - ta) / len(test_pc[k])
        truth = [fc.label for fc in test_pc[k]]
        results[k] = {
            "polar census": np.mean([r.correct for r in precs]),
            "polar census + HMM filter": np.mean([r.correct for r in Localizer(pm, filter="hmm").localize(
                test_pc[k], settings=polar)]),
            "polar census + sequence filter": np.mean([r.correct for r in Localizer(pm, filter="sequence").localize(
                test_pc[k], settings=polar)]),
            "polar census, every frame a node": np.mean([r.correct for r in Localizer(pm_all).localize(
                test_pc[k], settings=polar)]),
            "majority area": _majority(truth),
            "previous true label": _previous(truth),
            "_recs": precs, "_t_ploc": t_ploc,
        }
    _log(progress, t0, "localised the second tour (night and day) with the polar map")

    # 4. The slow baselines on every step-th test frame, against the polar map's node
    # frames: the paper's hull census and SIFT ratio-test matching (both SIFT), pHash.
    hull = Settings(code="hull", mask=mask, image_size=size)
    step = max(1, math.ceil(len(second_tour) / BASELINE_FRAMES))
    picked = list(range(0, len(second_tour), step))
    node_frames = [n.frame for n in pm.nodes]
    node_labels = [n.label for n in pm.nodes]
    times = {"extract": [], "encode": []}

    def sift(images, desc):
        codes, descs = [], []
        for img in _bar(progress, images, desc):
            ta = time.perf_counter()
            kps, d = hct.extract(img, detector=hull.detector, mask=mask, max_features=hull.max_features)
            tb = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", hct.FlatStrengthWarning)
                codes.append(hct.encode(kps, d, layers=hull.layers, strength=hull.strength))
            times["extract"].append(tb - ta)
            times["encode"].append(time.perf_counter() - tb)
            descs.append(d)
        return codes, descs

    node_codes, node_desc = sift([mapping[i].image for i in node_frames], "SIFT of the node frames")
    node_hash, _ = phash([mapping[i].image for i in node_frames])
    for k in tests:
        sub = [tests[k][i] for i in picked]
        truth = [f.label for f in sub]
        codes, descs = sift([f.image for f in sub], f"SIFT of {len(sub)} {k} test frames")
        ta = time.perf_counter()
        sim = np.array([[hct.similarity(n, c) for n in node_codes] for c in codes])
        t_loc = (time.perf_counter() - ta) / len(sub)
        if progress:
            print(f"[demo {time.perf_counter() - t0:6.1f} s] SIFT matching {len(sub)} {k} frames against "
                  f"{len(node_frames)} nodes", file=sys.stderr, flush=True)
        S, t_pair = match_matrix(descs, node_desc)
        q_hash, t_hash = phash([f.image for f in sub])
        ph = np.argmin(hamming_matrix(q_hash, node_hash), axis=1)
        results[k].update({
            "polar census, baseline frames": np.mean([results[k]["_recs"][i].correct for i in picked]),
            "HCT (hull census)": np.mean([node_labels[int(j)] == t for j, t in zip(np.argmax(sim, axis=1), truth)]),
            "SIFT ratio-test matching": np.mean([node_labels[int(j)] == t for j, t in zip(np.argmax(S, axis=1), truth)]),
            "pHash 64 bit": np.mean([node_labels[int(j)] == t for j, t in zip(ph, truth)]),
            "_t_loc": t_loc, "_t_pair": t_pair, "_t_hash": t_hash,
        })
    _log(progress, t0, f"baselines on {len(picked)} of {len(second_tour)} test frames per lighting")

    # 5. Pictures and files.
    plot_map(pm, results["night"]["_recs"], out / "map.png",
             title=f"hct demo (seed {seed}): polar-census map from the day tour, localisation at night")
    which = min(1, len(node_frames) - 1)
    ex = node_frames[which]
    kps, desc = hct.extract(mapping[ex].image, detector=hull.detector, mask=mask)
    save_png(draw_hull(mapping[ex].image, kps, node_codes[which], descriptors=desc, mask=mask), out / "hull.png")
    # the second tour's frame nearest to that mapping pose, at night
    mp = np.array(mapping[ex].pose[:2])
    near = int(np.argmin([np.hypot(*(np.array(f.pose[:2]) - mp)) for f in tests["night"]]))
    both = np.hstack([mapping[ex].image, tests["night"][near].image])
    cv2.putText(both, f"mapping tour, day, frame {ex}", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.putText(both, f"second tour, night, frame {near}", (size[0] + 8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                (255, 255, 255), 1, cv2.LINE_AA)
    save_png(both, out / "frames.png")
    table = io.StringIO()
    w = csv.writer(table)
    w.writerow(["lighting", "frame", "true_label", "node", "node_label", "score", "correct"])
    for k in tests:
        for r in results[k]["_recs"]:
            w.writerow([k, r.frame, r.true_label, r.node, r.label, f"{r.score:.4f}", int(bool(r.correct))])
    write_atomic(out / "recognition.csv", table.getvalue().encode("utf-8"))

    # 6. Summary.
    code_bytes = np.mean([len(bytes(c)) for c in node_codes])
    polar_bytes = np.mean([len(bytes(n.code)) for n in pm.nodes])
    sift_bytes = np.mean([0 if d is None else d.nbytes for d in node_desc])
    ms_polar = 1000 * (np.mean(t_polar) + results["night"]["_t_ploc"])
    ms_hct = 1000 * (np.mean(times["extract"]) + np.mean(times["encode"]) + results["night"]["_t_loc"])
    ms_sift = 1000 * (np.mean(times["extract"]) + results["night"]["_t_pair"] * len(node_frames))
    areas = sorted(set(f.label for f in mapping))
    n_all, n_sub = len(second_tour), len(picked)
    polar_map = f"polar map, {len(pm)} nodes"
    lines = [
        f"hct demo, seed {seed}: {len(mapping)} mapping frames (day) and {n_all} test frames "
        f"(a different tour), {size[0]}x{size[1]}, {len(areas)} areas ({', '.join(areas)})",
        f"polar census map (the library's default): {len(pm)} nodes, {polar.options['sectors']} sectors x "
        f"{polar.options['bands']} bands, {pm.nodes[0].code.total_bits} bits",
        f"the slow baselines are measured on {'every test frame' if step == 1 else f'1 test frame in {step}'} "
        f"({n_sub} per lighting) against the frames of the polar map's {len(pm)} nodes; 'hct eval' has the "
        "full comparison",
        "",
        f"{'area-level recognition rate':<38}{'day -> night':>14}{'day -> day':>14}  {'frames':>6}  map",
    ]
    rows = (
        ("polar census", n_all, polar_map),
        ("polar census + HMM filter", n_all, polar_map),
        ("polar census + sequence filter", n_all, f"{polar_map} (hct localize's default)"),
        ("polar census, every frame a node", n_all, f"every mapping frame a node, {len(pm_all)} nodes"),
        ("polar census, baseline frames", n_sub, polar_map),
        ("HCT (hull census)", n_sub, f"polar map's node frames, SIFT, {hull.layers} layers"),
        ("SIFT ratio-test matching", n_sub, "polar map's node frames"),
        ("pHash 64 bit", n_sub, "polar map's node frames"),
        ("majority area", n_all, "-"),
        ("previous true label", n_all, "- (temporal oracle)"),
    )
    for key, n, used in rows:
        lines.append(f"{key:<38}{_pct(results['night'][key]):>14}{_pct(results['day'][key]):>14}  {n:>6}  {used}")
    lines += [
        f"{'paper (COLD-Freiburg)':<38}{_pct(PAPER_RATE):>14}",
        "",
        f"bytes per node: polar census {polar_bytes:.0f}, HCT {code_bytes:.1f}, pHash 8, SIFT descriptors "
        f"{sift_bytes:,.0f}",
        f"time per test frame: polar census {ms_polar:.2f} ms (encode + localise), HCT {ms_hct:.1f} ms (extract + "
        f"encode + localise), SIFT matching {ms_sift:.1f} ms (extract + match against {len(node_frames)} nodes)",
        f"files in {out}: map.png hull.png frames.png map.hctmap recognition.csv summary.txt",
        f"({time.perf_counter() - t0:.0f} s)",
    ]
    summary = "\n".join(lines)
    write_atomic(out / "summary.txt", (summary + "\n").encode("utf-8"))
    _log(progress, t0, "done")
    return summary
