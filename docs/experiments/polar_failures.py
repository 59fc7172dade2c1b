"""Issue 17, polar codes: what the demo's wrong frames have in common.

For each demo case (seeds x night / night + spins / day / day + spins, `hct map` and
`hct localize` defaults) it splits the frames into
- *node label* right (what the eval counts),
- *frame label* right: the mapping frame the sequence search matched lies in the
  query's area, though its node is labelled with another (a node that straddles a
  doorway is labelled by its majority),
- spin frames (on the spot) farther than 0.8 m from every mapping frame, and how many
  of them are right.

    PYTHONPATH=python python3 docs/experiments/polar_failures.py [seeds...]

``HCT_DEMO_CACHE`` as in ``polar_phase.py``.
"""

from __future__ import annotations

import sys

import numpy as np

from hct.localize import Localizer
from hct.pipeline import FrameCode, encode_frames
from hct.topomap import build_map

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from polar_phase import LIGHTS, tours  # noqa: E402

FAR = 0.8


def split(seed: int) -> list[tuple]:
    t = tours(seed)
    mf = t["mapping"]
    m = build_map(mf)
    mlab = [f.label for f in mf]
    mxy = np.array([f.pose[:2] for f in mf])
    rows = []
    for light in LIGHTS:
        fr = t[light]
        codes = encode_frames([f.image for f in fr], m.settings)
        qs = [FrameCode(fc.index, fc.code, label=fr[fc.index].label) for fc in codes]
        recs = Localizer(m, filter="sequence").localize_codes(qs, settings=m.settings)
        xy = np.array([f.pose[:2] for f in fr])
        ok = np.array([r.correct for r in recs])
        frame_ok = np.array([mlab[r.map_frame] == f.label for r, f in zip(recs, fr)])
        still = np.r_[False, np.hypot(*np.diff(xy, axis=0).T) < 1e-6]
        off = np.array([np.hypot(*(mxy - p).T).min() for p in xy]) > FAR
        far_spin = still & off
        rows.append((seed, light, 100 * ok.mean(), 100 * frame_ok.mean(), int((frame_ok & ~ok).sum()),
                     int(far_spin.sum()), int(ok[far_spin].sum()), int((~ok & ~frame_ok).sum())))
    return rows


if __name__ == "__main__":
    seeds = [int(s) for s in sys.argv[1:]] or [0, 1, 2, 3, 4]
    print("| seed | case | node label | frame label | right frame, other node's label "
          "| spin frames > 0.8 m off the route (right) | wrong frame |")
    print("|---|---|---|---|---|---|---|")
    for s in seeds:
        for seed, light, a, b, art, fs, fsok, wrong in split(s):
            print(f"| {seed} | {light} | {a:.1f} | {b:.1f} | {art} | {fs} ({fsok}) | {wrong} |", flush=True)
