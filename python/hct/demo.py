"""``hct demo``: the whole pipeline on built-in synthetic data, in a minute or two.

:func:`run` renders an indoor floor plan seen by an omnidirectional camera
(:mod:`hct.synth`; nothing is downloaded), drives a mapping tour in day light and a
second, different tour through the same rooms at night and in day light, builds a
topological map from the mapping tour, localises every frame of the second tour, and
compares the result with baselines on the same map nodes. It writes into ``out_dir``:

- ``map.png`` -- the polar-census map and the night localisation (:func:`hct.plot.plot_map`);
- ``hull.png`` -- one mapping frame with its hull layers and census bits (:func:`hct.draw.draw_hull`);
- ``frames.png`` -- the same spot in the mapping tour (day) and in the second tour (night);
- ``map.hctmap`` -- the map of the library's default code, the polar census (load it
  with ``hct.Map.load``); ``hull.hctmap`` -- the paper's hull-census map;
- ``recognition.csv`` -- one line per test frame;
- ``summary.txt`` -- the table that :func:`run` returns.

Everything follows from ``seed``: the same seed gives the same files and numbers.

Example
-------
>>> import hct.demo
>>> print(hct.demo.run(out_dir="hct-demo", frames=300))      # doctest: +SKIP
"""

from __future__ import annotations

import csv
import io
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ._atomic import write_atomic

__all__ = ["run", "DEFAULT_FRAMES"]

#: Mapping frames rendered by default (the second tour has as many).
DEFAULT_FRAMES = 300
#: The paper's reported average recognition rate (COLD-Freiburg).
PAPER_RATE = 0.667


def _pct(x) -> str:
    return f"{100 * x:5.1f} %"


def _log(progress, t0, msg):
    if progress:
        print(f"[demo {time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)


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
        Log the steps to stderr.

    Returns
    -------
    str
        The summary table (also written to ``out_dir/summary.txt``).
    """
    import cv2

    import hct
    from hct.draw import draw_hull, save_png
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
    mapping = list(rt)
    tests = {
        "night": list(render_tour(plan, second_tour, size=size, lighting=Lighting.night(), seed=seed + 1)),
        "day": list(render_tour(plan, second_tour, size=size, lighting=Lighting.day(), seed=seed + 2)),
    }
    _log(progress, t0, f"rendered {len(mapping)} mapping + 2 x {len(second_tour)} test frames, rooms: {', '.join(plan.rooms)}")

    # 2. Keypoints inside the mirror ring (SIFT by default), kept for the baselines too.
    mask = RingMask(center=tuple(ring.center), inner=float(ring.inner), outer=float(ring.outer))
    settings = Settings(code="hull", mask=mask, image_size=size)
    times = {"extract": [], "encode": []}

    def encode_run(run_frames):
        fcs, descs = [], []
        for f in run_frames:
            ta = time.perf_counter()
            kps, desc = hct.extract(f.image, detector=settings.detector, mask=mask, max_features=settings.max_features)
            tb = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", hct.FlatStrengthWarning)
                code = hct.encode(kps, desc, layers=settings.layers, strength=settings.strength)
            times["extract"].append(tb - ta)
            times["encode"].append(time.perf_counter() - tb)
            fcs.append(FrameCode(index=f.index, code=code, n_keypoints=len(kps), timestamp=f.timestamp,
                                 pose=tuple(f.pose), label=f.label))
            descs.append(desc)
        return fcs, descs

    map_fc, map_desc = encode_run(mapping)
    test_fc = {}
    test_desc = {}
    for k, v in tests.items():
        test_fc[k], test_desc[k] = encode_run(v)
    _log(progress, t0, f"encoded all frames ({settings.detector}, {settings.layers} layers, {settings.strength})")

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
    _log(progress, t0, f"polar census of all frames ({polar.options['sectors']} sectors x {polar.options['bands']} bands)")

    # 3. The maps: the polar census with the library's defaults, the same with every
    # frame a node, and the hull census (library criterion; the paper's Eq. 10).
    pm = build_map(map_pc, settings=polar)
    pm_all = build_map(map_pc, settings=polar, min_similarity=1.1, min_gap=1)
    m = build_map(map_fc, settings=settings, criterion="distance")
    m_paper = build_map(map_fc, settings=settings, criterion="paper")
    pm.save(out / "map.hctmap")
    m.save(out / "hull.hctmap")
    _log(progress, t0, f"maps: polar census {len(pm)} nodes; HCT {len(m)} nodes (Eq. 10 with the paper's "
                       f"thresholds: {len(m_paper)})")

    # 4. Localise every test frame; baselines on the same nodes.
    from hct.eval.baselines import cyclic_hamming_matrix, match_matrix, phash  # noqa: F401  (same package)

    node_frames = [n.frame for n in m.nodes]
    node_labels = [n.label for n in m.nodes]
    node_hash, _ = phash([mapping[i].image for i in node_frames])
    results = {}
    for k in tests:
        truth = [fc.label for fc in test_fc[k]]
        ta = time.perf_counter()
        recs = Localizer(m).localize(test_fc[k], settings=settings)
        t_loc = (time.perf_counter() - ta) / len(truth)
        recs_hmm = Localizer(m, filter="hmm").localize(test_fc[k], settings=settings)
        recs_paper = Localizer(m_paper, rule="paper").localize(test_fc[k], settings=settings)
        ta = time.perf_counter()
        precs = Localizer(pm).localize(test_pc[k], settings=polar)
        t_ploc = (time.perf_counter() - ta) / len(truth)
        precs_hmm = Localizer(pm, filter="hmm").localize(test_pc[k], settings=polar)
        precs_all = Localizer(pm_all).localize(test_pc[k], settings=polar)
        q_hash, t_hash = phash([f.image for f in tests[k]])
        from hct.eval.baselines import hamming_matrix

        ph = [node_labels[int(j)] for j in np.argmin(hamming_matrix(q_hash, node_hash), axis=1)]
        S, t_pair = match_matrix(test_desc[k], [map_desc[i] for i in node_frames])
        sm = [node_labels[int(j)] for j in np.argmax(S, axis=1)]
        results[k] = {
            "polar census": np.mean([r.correct for r in precs]),
            "polar census + HMM filter": np.mean([r.correct for r in precs_hmm]),
            "polar census, every frame a node": np.mean([r.correct for r in precs_all]),
            "HCT": np.mean([r.correct for r in recs]),
            "HCT + HMM filter": np.mean([r.correct for r in recs_hmm]),
            "HCT, paper's pipeline": np.mean([r.correct for r in recs_paper]),
            "SIFT ratio-test matching": np.mean([a == b for a, b in zip(sm, truth)]),
            "pHash 64 bit": np.mean([a == b for a, b in zip(ph, truth)]),
            "majority area": _majority(truth),
            "previous true label": _previous(truth),
            "_recs": precs, "_t_loc": t_loc, "_t_ploc": t_ploc, "_t_hash": t_hash, "_t_pair": t_pair,
        }
    _log(progress, t0, "localised the second tour (night and day)")

    # 5. Pictures and files.
    plot_map(pm, results["night"]["_recs"], out / "map.png",
             title=f"hct demo (seed {seed}): polar-census map from the day tour, localisation at night")
    ex = node_frames[min(1, len(node_frames) - 1)]
    kps, desc = hct.extract(mapping[ex].image, detector=settings.detector, mask=mask)
    save_png(draw_hull(mapping[ex].image, kps, map_fc[ex].code, descriptors=desc, mask=mask), out / "hull.png")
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
    code_bytes = np.mean([len(bytes(n.code)) for n in m.nodes])
    polar_bytes = np.mean([len(bytes(n.code)) for n in pm.nodes])
    ms_polar = 1000 * (np.mean(t_polar) + results["night"]["_t_ploc"])
    sift_bytes = np.mean([0 if map_desc[i] is None else map_desc[i].nbytes for i in node_frames])
    ms_hct = 1000 * (np.mean(times["extract"]) + np.mean(times["encode"]) + results["night"]["_t_loc"])
    ms_sift = 1000 * (np.mean(times["extract"]) + results["night"]["_t_pair"] * len(node_frames))
    areas = sorted(set(f.label for f in mapping))
    lines = [
        f"hct demo, seed {seed}: {len(mapping)} mapping frames (day) and {len(second_tour)} test frames "
        f"(a different tour), {size[0]}x{size[1]}, {len(areas)} areas ({', '.join(areas)})",
        f"polar census map (the library's default): {len(pm)} nodes, {polar.options['sectors']} sectors x "
        f"{polar.options['bands']} bands, {pm.nodes[0].code.total_bits} bits",
        f"HCT map: {len(m)} nodes (criterion 'distance'; the paper's Eq. 10 thresholds give {len(m_paper)}), "
        f"{settings.detector.upper()}, {settings.layers} layers, strength '{settings.strength}'",
        "",
        f"{'area-level recognition rate':<38}{'day -> night':>14}{'day -> day':>14}",
    ]
    for key in ("polar census", "polar census + HMM filter", "polar census, every frame a node", "HCT",
                "HCT + HMM filter", "HCT, paper's pipeline", "SIFT ratio-test matching", "pHash 64 bit",
                "majority area", "previous true label"):
        note = {"HCT, paper's pipeline": "  (Eq. 10 map, min-Psi rule)",
                "polar census, every frame a node": f"  ({len(pm_all)} nodes)",
                "SIFT ratio-test matching": "  (HCT map's nodes)", "pHash 64 bit": "  (HCT map's nodes)",
                "previous true label": "  (temporal oracle)"}.get(key, "")
        lines.append(f"{key:<38}{_pct(results['night'][key]):>14}{_pct(results['day'][key]):>14}{note}")
    lines += [
        f"{'paper (COLD-Freiburg)':<38}{_pct(PAPER_RATE):>14}",
        "",
        f"bytes per node: polar census {polar_bytes:.0f}, HCT {code_bytes:.1f}, pHash 8, SIFT descriptors "
        f"{sift_bytes:,.0f}",
        f"time per test frame: polar census {ms_polar:.2f} ms (encode + localise), HCT {ms_hct:.1f} ms (extract + "
        f"encode + localise), SIFT matching {ms_sift:.1f} ms (extract + match against {len(node_frames)} nodes)",
        f"files in {out}: map.png hull.png frames.png map.hctmap hull.hctmap recognition.csv summary.txt",
        f"({time.perf_counter() - t0:.0f} s)",
    ]
    summary = "\n".join(lines)
    write_atomic(out / "summary.txt", (summary + "\n").encode("utf-8"))
    _log(progress, t0, "done")
    return summary
