"""Benchmark loop closure while mapping: milliseconds per frame of ``build_map`` with
and without it, by run length, on synthetic census codes (a random walk over grid-code
cells, so that consecutive frames look alike and the run never comes back).

    python benches/bench_closure.py [--quick]

The closer scans every earlier frame once per frame (``hct.Index.distances``, in
the Rust core) and a NumPy line search over the last few frames' rows, so its cost per
frame grows linearly with the run; the rows show by how much. Times are medians of
``--repeats`` runs (time.perf_counter). Exit status 1 when a run that never comes back
closes a loop.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

import hct
from hct.pipeline import Settings
from hct.topomap import build_map


def walk_codes(n: int, seed: int = 0) -> list:
    """Grid codes of a random walk over a 24x12 cell image."""
    rng = np.random.default_rng(seed)
    img = rng.uniform(0, 255, (96, 192))
    out = []
    for _ in range(n):
        img = np.clip(img + rng.normal(0, 12, img.shape), 0, 255)
        out.append(hct.encode_image(img.astype(np.uint8), kind="grid"))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="short runs only")
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args(argv)
    lengths = (250, 500) if a.quick else (500, 1000, 2000, 4000)
    codes = walk_codes(max(lengths))
    st = Settings(code="grid")
    bad = 0
    print(f"{'frames':>7} {'chain ms/frame':>15} {'closure ms/frame':>17} {'closures':>9}")
    for n in lengths:
        run = codes[:n]
        times = {}
        for lc in (False, True):
            samples = []
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                m = build_map(run, settings=st, loop_closure=lc)
                samples.append(time.perf_counter() - t0)
            times[lc] = 1000 * statistics.median(samples) / n
        bad += len(m.loop_edges) > 0
        print(f"{n:>7} {times[False]:>15.3f} {times[True]:>17.3f} {len(m.loop_edges):>9}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
