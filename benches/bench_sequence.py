"""Sequence localisation speed on a 10,000-frame map: ``Localizer(filter="sequence").step``
(distances to every mapping frame, the Rust accumulation, the node ranking) and the
accumulation alone (``hct._core.SequenceFilter.push``, random rows: the speed prior
never answers there), for sequence lengths 10 and 20, with the speed prior and without.

    python benches/bench_sequence.py [--frames 10000] [--queries 300]

The map is built from a synthetic drive (a 64x48 image drifting by small random
changes, default grid code); the queries are noisy copies of a stretch of it. Target
(issue 17): at least 200 frames/s on one core.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import hct
from hct.localize import Localizer
from hct.pipeline import FrameCode, Settings, encode_frames
from hct.topomap import build_map


def drive(n: int, rng) -> list[np.ndarray]:
    img = rng.integers(0, 256, (48, 64)).astype(np.float64)
    out = []
    for _ in range(n):
        img = np.clip(img + rng.normal(0, 6, img.shape), 0, 255)
        out.append(img.astype(np.uint8))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10_000)
    ap.add_argument("--queries", type=int, default=300)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    s = Settings(code="grid", image_size=(64, 48))
    t = time.perf_counter()
    imgs = drive(args.frames, rng)
    codes = [fc.code for fc in encode_frames(imgs, s)]
    m = build_map([FrameCode(i, c) for i, c in enumerate(codes)], settings=s)
    print(f"map: {len(m.frames)} frames, {len(m)} nodes, built in {time.perf_counter() - t:.1f} s "
          f"({os.cpu_count()} cores, load {os.getloadavg()[0]:.1f})")
    start = args.frames // 3
    qimgs = [np.clip(im.astype(int) + rng.integers(-20, 21, im.shape), 0, 255).astype(np.uint8)
             for im in imgs[start:start + args.queries]]
    queries = [fc.code for fc in encode_frames(qimgs, s)]
    for length, prior in ((10, True), (10, False), (20, True), (20, False)):
        loc = Localizer(m, filter="sequence", length=length, speed_prior=prior)
        t = time.perf_counter()
        hits = answered = 0
        for i, q in enumerate(queries):
            r = loc.step(FrameCode(start + i, q))
            hits += abs(r.map_frame - (start + i)) <= 2
            answered += loc._seq.speed is not None
        dt = time.perf_counter() - t
        core = hct._core.SequenceFilter(list(m.assignment), [0] * len(m.frames), list(m.edges), len(m),
                                        length=length, max_step=2, speed_prior=prior)
        rows = np.random.default_rng(1).random((32, len(m.frames)))
        t2 = time.perf_counter()
        for k in range(len(queries)):
            core.push(rows[k % 32], 1)
        dt2 = time.perf_counter() - t2
        print(f"length {length}, speed prior {'on ' if prior else 'off'} (answered {answered}/{len(queries)}): Localizer.step {len(queries) / dt:7.0f} frames/s ({1e3 * dt / len(queries):.2f} ms), "
              f"accumulation alone {len(queries) / dt2:7.0f} frames/s ({1e3 * dt2 / len(queries):.2f} ms); "
              f"right within +-2 frames: {hits}/{len(queries)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
