"""Issue 17, polar codes: does matching each query frame at several sub-sector
rotations (phases) make the demo's sequence localisation robust?

The polar code's distance minimises over whole-sector turns only; a turn by half a
sector changes ~20 % of the bits (a whole one ~2 %). A query frame encoded at phases
0, 1/P, ..., (P-1)/P of a sector (the image turned about the map's ring centre) and
the minimum distance to each mapping frame taken over the phases is what this script
measures, through the sequence search of ``hct localize``'s defaults (length 10), on
the 20 demo cases (seeds 0-4 x night / night + spins / day / day + spins). Phase 1 is
today's pipeline (checked against ``Localizer(filter="sequence")``).

    PYTHONPATH=python python3 docs/experiments/polar_phase.py [seeds...]

``HCT_DEMO_CACHE=folder``: read the tours from ``s{seed}_{which}.npy`` /
``s{seed}.pkl`` files written by an earlier run (rendering 5 tours takes minutes).
"""

from __future__ import annotations

import os
import pickle
import sys

import cv2
import numpy as np

from hct.eval.sequence import matrix_sequence
from hct.localize import Localizer
from hct.pipeline import FrameCode, encode_frames
from hct.sequence import DEFAULT_LENGTH, UnitDistances
from hct.synth.render import SynthFrame
from hct.topomap import build_map

LIGHTS = ("night", "night+spin", "day", "day+spin")
WHICH = ("mapping",) + LIGHTS
PHASES = (1, 2, 4)


def tours(seed: int) -> dict:
    """``{which: [SynthFrame]}``, as ``hct.eval.datasets.demo`` renders them."""
    cache = os.environ.get("HCT_DEMO_CACHE")
    if cache and os.path.exists(f"{cache}/s{seed}.pkl"):
        meta = pickle.load(open(f"{cache}/s{seed}.pkl", "rb"))["meta"]
        out = {}
        for w in WHICH:
            imgs = np.load(f"{cache}/s{seed}_{w}.npy", mmap_mode="r")
            out[w] = [SynthFrame(i, np.ascontiguousarray(imgs[k]), lab, pose, ts)
                      for k, (i, lab, pose, ts) in enumerate(meta[w])]
        return out
    from hct.eval.datasets import demo_tours

    d = demo_tours(seed=seed, frames=300, lightings=("night", "day"), spin_lightings=("night", "day"))
    return {w: d.frames(w) for w in WHICH}


def turned(image: np.ndarray, center, degrees: float) -> np.ndarray:
    if degrees == 0:
        return image
    M = cv2.getRotationMatrix2D(tuple(center), degrees, 1.0)
    return cv2.warpAffine(image, M, (image.shape[1], image.shape[0]), flags=cv2.INTER_LINEAR)


def rates(seed: int) -> dict:
    t = tours(seed)
    m = build_map(t["mapping"])  # hct map's defaults (auto -> polar, the ring from the first frames)
    ring, sectors = m.settings.mask, m.settings.options["sectors"]
    units = UnitDistances(m.frame_codes)
    out = {}
    for light in LIGHTS:
        fr = t[light]
        qs = [FrameCode(fc.index, fc.code, label=fr[fc.index].label)
              for fc in encode_frames([f.image for f in fr], m.settings)]
        today = Localizer(m, filter="sequence").localize_codes(qs, settings=m.settings)
        out[(light, "Localizer")] = 100 * float(np.mean([r.correct for r in today]))
        for P in PHASES:
            D = None
            for k in range(P):
                imgs = [turned(f.image, ring.center, 360.0 / sectors * k / P) for f in fr]
                d = np.stack([units(fc.code) for fc in encode_frames(imgs, m.settings)])
                D = d if D is None else np.minimum(D, d)
            best = matrix_sequence(D, m, DEFAULT_LENGTH)
            ok = [m.nodes[m.assignment[j]].label == f.label for j, f in zip(best, fr)]
            out[(light, f"phases {P}")] = 100 * float(np.mean(ok))
    return out


if __name__ == "__main__":
    seeds = [int(s) for s in sys.argv[1:]] or [0, 1, 2, 3, 4]
    cols = ["Localizer"] + [f"phases {P}" for P in PHASES]
    print("seed light " + " | ".join(cols), flush=True)
    for s in seeds:
        r = rates(s)
        for light in LIGHTS:
            print(s, light, " | ".join(f"{r[(light, c)]:.1f}" for c in cols), flush=True)
