"""Issue 17 round 5: a tone curve before the polar census (docs/design.md, "A log tone
curve for the polar code"). Each image of the demo's tours goes through the curve in
NumPy, then through hct's encoders as usual; the map is built with today's settings
(the ring from the linear images) and the scene-change threshold given.

Run from the repo root, one curve and threshold per call; prints JSON: per seed the map
(closure recall, precision, nodes, mislabelled frames) and per tour the percent right
at ``hct localize``'s defaults and single frame (``filter=None``)::

    PYTHONPATH=python python3 docs/experiments/tone_curves.py log16-16bit 0.58 0 1 2 3
    PYTHONPATH=python python3 docs/experiments/tone_curves.py log 0.58 0 1 --levels

``--levels``: only the midpoints of ``hct.eval.map_threshold.levels`` of each mapping
tour (the threshold rule of candidate T2). Not part of the package: a record.
"""
import json
import sys
from pathlib import Path

import numpy as np

import hct
from hct.eval import sequence as S
from hct.eval.common import Context
from hct.eval.datasets import demo
from hct.eval.loops import closure_recall_precision
from hct.eval.map_threshold import levels
from hct.pipeline import encode_frames

CURVES = {  # name -> (curve on 0..255 floats, output range)
    "linear": (lambda f: f, 255),
    "log": (lambda f: np.log1p(f) * (1 / np.log(256)), 255),
    "log16": (lambda f: (np.log(16 + f) - np.log(16)) / (np.log(271) - np.log(16)), 255),
    "sqrt": (lambda f: np.sqrt(f / 255), 255),
    "linear-16bit": (lambda f: f / 255, 65535),
    "log16-16bit": (lambda f: (np.log(16 + f) - np.log(16)) / (np.log(271) - np.log(16)), 65535),
    "sqrt-16bit": (lambda f: np.sqrt(f / 255), 65535),
}


def toned(img, name):
    # float32, and T1's 8-bit values truncated, T3 / T4 rounded: as the table was measured
    if name == "linear":
        return img
    fn, top = CURVES[name]
    g = fn(img.astype(np.float32)) * top
    if top == 255:
        g = np.floor(g) if name == "log" else np.rint(g)
        return np.clip(g, 0, 255).astype(np.uint8)
    return np.rint(g).astype(np.uint16)


class _Toned:
    def __init__(self, f, name):
        self.image = toned(f.image, name)
        self.index, self.timestamp, self.pose, self.label = f.index, f.timestamp, f.pose, f.label


def main(argv):
    name, thr = argv[0], float(argv[1])
    seeds = [int(a) for a in argv[2:] if not a.startswith("--")]
    out = {}
    for seed in seeds:
        ctx = Context(data_dir=None, img_dir=Path(f"/tmp/hct-tone/img{seed}"), quick=False, seed=seed,
                      log=lambda *_: None)
        d = demo(ctx)
        st = hct.build_map(d.mapping).settings
        if "--levels" in argv:
            s, u, _ = levels([fc.code for fc in encode_frames([toned(f.image, name) for f in d.mapping], st)])
            out[f"s{seed} midpoint"] = (s + u) / 2
            continue
        m = hct.build_map([_Toned(f, name) for f in d.mapping], settings=st, min_similarity=thr)
        rc = closure_recall_precision(m.assignment, [f.pose for f in d.mapping])
        out[f"s{seed} map"] = [rc["recall"], rc["precision"], len(m.nodes),
                               sum(1 for a, f in zip(m.assignment, m.frames) if m.nodes[a].label != f.label)]
        for light in ("night", "night+spin", "day", "day+spin"):
            frames = d.frames(light)
            qs = S._labelled([toned(f.image, name) for f in frames], [f.label for f in frames], m.settings)
            case = S.Case(light, "polar", "polar", m, qs, S._by_label)
            out[f"s{seed} {light}"] = [100 * S.run_case(case, dict(filter="sequence"))["rate"],
                                       100 * S.run_case(case, dict(filter=None))["rate"]]
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1:])
