"""Issue 17, polar codes: candidates (3) 32 sectors and (4) a Gaussian blur (sigma 2 px)
before encoding, against today, on the 20 demo cases with `hct map` / `hct localize`
defaults otherwise (docs/design.md, "Polar codes and the sub-pixel ring"). Both use the
ring that today's auto encoder finds, so only the code changes.

    PYTHONPATH=python python3 docs/experiments/polar_variants.py [seeds...]

``HCT_DEMO_CACHE`` as in ``polar_phase.py``.
"""

from __future__ import annotations

import dataclasses
import sys

import cv2
import numpy as np

from hct.localize import Localizer
from hct.pipeline import FrameCode, Settings, encode_frames
from hct.topomap import build_map

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from polar_phase import LIGHTS, tours  # noqa: E402


def blurred(frames, sigma=2.0):
    return [dataclasses.replace(f, image=cv2.GaussianBlur(f.image, (0, 0), sigma)) for f in frames]


def rate(mapping, queries, settings=None) -> dict:
    m = build_map(mapping, **({} if settings is None else {"settings": settings}))
    out = {}
    for light in LIGHTS:
        fr = queries[light]
        codes = encode_frames([f.image for f in fr], m.settings)
        qs = [FrameCode(fc.index, fc.code, label=fr[fc.index].label) for fc in codes]
        recs = Localizer(m, filter="sequence").localize_codes(qs, settings=m.settings)
        out[light] = 100 * float(np.mean([r.correct for r in recs]))
    return m, out


if __name__ == "__main__":
    seeds = [int(s) for s in sys.argv[1:]] or [0, 1, 2, 3, 4]
    print("seed light today | 32 sectors | blur 2 px", flush=True)
    for s in seeds:
        t = tours(s)
        m0, today = rate(t["mapping"], t)
        ring = m0.settings.mask
        _, s32 = rate(t["mapping"], t, Settings(code="polar", mask=ring, code_options={"sectors": 32}))
        _, blur = rate(blurred(t["mapping"]), {k: blurred(v) for k, v in t.items()}, Settings(mask=ring))
        for light in LIGHTS:
            print(s, light, f"{today[light]:.1f} | {s32[light]:.1f} | {blur[light]:.1f}", flush=True)
