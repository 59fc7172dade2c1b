"""Benchmark the census code kinds against what a Python user would otherwise run, in
one run, and check that the answers agree.

    python benches/bench_census.py [--quick]

Rows:
- ``hct.encode_image(kind="polar")`` and ``kind="grid"`` (its default working scale, and
  ``scale=1``: full resolution) on a rendered 640x480 frame
  against ``cv2.SIFT_create().detectAndCompute`` on the same frame (the keypoints the
  hull code and SIFT matching need), both at their default threads (the grid pass uses
  rayon's threads from 2^16 pixels per band, SIFT ``cv2.getNumThreads()``), and both on
  one thread (a child process with ``RAYON_NUM_THREADS=1`` and ``cv2.setNumThreads(1)``);
  ``kind="panorama"`` (its defaults) on a TSUNAMI frame when ``../shared/data`` is there;
- ``hct.Index.search`` (k=10) over polar codes against a vectorised NumPy
  implementation of the same joint-rotation distance (XOR with every rotation of the
  query, ``np.bitwise_count``, row sums, minimum over shifts) on 100,000 codes, and the
  same search over 1,000,000 codes;
- ``hct map`` frames per second with the polar code on the built-in 512x384 tour,
  written to JPEG files first (decoding is part of the cost).
Times are medians (time.perf_counter). Exit status 1 when an answer differs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

import hct

ROOT = Path(__file__).resolve().parents[1]
FAILURES: list[str] = []


def median_time(fn, repeats: int) -> float:
    fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def frame_640x480():
    """A rendered 640x480 mirror-ring frame of the demo tour and its ring."""
    from hct.synth import FloorPlan, Lighting, Tour, render_tour

    plan = FloorPlan.generate(seed=0)
    frames = render_tour(plan, Tour.mapping(plan, frames=20), size=(640, 480), lighting=Lighting.day(), seed=0)
    img = next(iter(frames)).image
    r = frames.ring
    return np.ascontiguousarray(img), hct.RingMask(center=tuple(r.center), inner=float(r.inner), outer=float(r.outer))


def paired(fast, slow, rounds: int, per_round: int = 10) -> tuple[float, float]:
    """Medians of ``fast()`` and ``slow()`` timed in alternation (``per_round`` calls of
    ``fast`` per call of ``slow``), so that a change of load hits both alike."""
    fast(), slow()
    tf, ts = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        slow()
        ts.append(time.perf_counter() - t0)
        for _ in range(per_round):
            t0 = time.perf_counter()
            fast()
            tf.append(time.perf_counter() - t0)
    return statistics.median(tf), statistics.median(ts)


def grid_against_sift(repeats: int, scale="auto") -> tuple[float, float]:
    """(grid encode, SIFT detectAndCompute) medians on the 640x480 frame, in this process.
    ``scale=1``: the grid code at full resolution instead of the default working scale."""
    img, _ = frame_640x480()
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    sift = cv2.SIFT_create()
    return paired(lambda: hct.encode_image(img, kind="grid", scale=scale), lambda: sift.detectAndCompute(gray, None),
                  max(3, repeats // 2))


def one_thread(repeats: int, scale="auto") -> tuple[float, float]:
    """``grid_against_sift`` in a child process where both run on one thread."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import cv2; cv2.setNumThreads(1); "
            "import bench_census as b; s = sys.argv[3]; "
            "print(*b.grid_against_sift(int(sys.argv[2]), s if s == 'auto' else int(s)))")
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), str(repeats), str(scale)],
                         env=env, check=True, capture_output=True, text=True).stdout
    t_grid, t_sift = map(float, out.split())
    return t_grid, t_sift


def bench_encode(repeats: int) -> list[str]:
    img, ring = frame_640x480()
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    sift = cv2.SIFT_create()
    t_polar, t_sift = paired(lambda: hct.encode_image(img, kind="polar", mask=ring),
                             lambda: sift.detectAndCompute(gray, None), max(3, repeats // 2))
    t_grid, t_sift_g = grid_against_sift(repeats)
    t_grid1, t_sift1 = one_thread(repeats)
    t_full, t_sift_f = grid_against_sift(repeats, scale=1)
    t_full1, t_sift_f1 = one_thread(repeats, scale=1)
    sift_what = f"SIFT detectAndCompute ({cv2.getNumThreads()} threads)"
    rows = [
        f"| encode_image polar (640x480 BGR, ring given) | {t_polar * 1e3:.3f} ms | {sift_what} "
        f"{t_sift * 1e3:.1f} ms | {t_sift / t_polar:.0f}x |",
        f"| encode_image grid (640x480 BGR) | {t_grid * 1e3:.3f} ms | {sift_what} "
        f"{t_sift_g * 1e3:.1f} ms | {t_sift_g / t_grid:.0f}x |",
        f"| encode_image grid (640x480 BGR), 1 thread | {t_grid1 * 1e3:.3f} ms | SIFT detectAndCompute, "
        f"1 thread {t_sift1 * 1e3:.1f} ms | {t_sift1 / t_grid1:.0f}x |",
        f"| encode_image grid, scale=1 (640x480 at full resolution) | {t_full * 1e3:.3f} ms | {sift_what} "
        f"{t_sift_f * 1e3:.1f} ms | {t_sift_f / t_full:.0f}x |",
        f"| encode_image grid, scale=1, 1 thread | {t_full1 * 1e3:.3f} ms | SIFT detectAndCompute, "
        f"1 thread {t_sift_f1 * 1e3:.1f} ms | {t_sift_f1 / t_full1:.0f}x |",
    ]
    pano = ROOT.parent / "shared" / "data" / "tsunami" / "t0" / "00000000.jpg"
    if pano.exists():
        p = cv2.imread(str(pano))
        pg = cv2.cvtColor(p, cv2.COLOR_BGR2GRAY)
        t_pano, t_sift_p = paired(lambda: hct.encode_image(p, kind="panorama"),
                                  lambda: sift.detectAndCompute(pg, None), max(3, repeats // 2))
        rows.append(f"| encode_image panorama ({p.shape[1]}x{p.shape[0]} TSUNAMI frame) | {t_pano * 1e3:.3f} ms | "
                    f"{sift_what} {t_sift_p * 1e3:.1f} ms | {t_sift_p / t_pano:.0f}x |")
    return rows


def polar_codes(n: int, seed: int) -> list:
    """Codes of smooth random cell grids (random walks along the sectors)."""
    rng = np.random.default_rng(seed)
    cells = np.cumsum(rng.integers(-10, 11, (n, 8, 64)), axis=2).astype(np.float64)
    planes = [(0, 1), (1, 0)]
    return [hct._core.census_from_cells(c, "polar", planes, "mean+rg") for c in cells]


def as_words(codes) -> np.ndarray:
    """(n, rows) uint64 words of 64-bit rows, bit c of a row = column c."""
    bits = np.array([[[ch == "1" for ch in row] for row in c.bits] for c in codes], dtype=np.uint8)
    weights = (np.uint64(1) << np.arange(64, dtype=np.uint64))
    return (bits.astype(np.uint64) * weights).sum(axis=2, dtype=np.uint64)


def numpy_search(words: np.ndarray, q: np.ndarray, k: int):
    """Joint-rotation Hamming distance of every stored code to q, the k best."""
    best = np.full(len(words), np.iinfo(np.int64).max)
    for s in range(64):
        rot = (q >> np.uint64(s)) | (q << np.uint64((64 - s) % 64)) if s else q
        d = np.bitwise_count(words ^ rot).sum(axis=1, dtype=np.int64)
        np.minimum(best, d, out=best)
    order = np.lexsort((np.arange(len(best)), best))[:k]
    return order, best[order]


def bench_search(n_numpy: int, n_big: int, repeats: int) -> list[str]:
    codes = polar_codes(n_numpy, 1)
    query = polar_codes(1, 2)[0]
    words, q = as_words(codes), as_words([query])[0]
    index = hct.Index(codes)
    ids, dists = index.search(query, k=10)
    ref_ids, ref_d = numpy_search(words, q, 10)
    if ids.tolist() != ref_ids.tolist() or dists.tolist() != ref_d.tolist():
        FAILURES.append(f"search over {n_numpy}: hct {ids.tolist()} {dists.tolist()} vs numpy {ref_ids.tolist()}")
    t_np = median_time(lambda: numpy_search(words, q, 10), max(3, repeats // 10))
    t_hct = median_time(lambda: index.search(query, k=10), repeats)
    rows = [f"| Index.search k=10, {n_numpy:,} polar codes | {t_hct * 1e3:.2f} ms | NumPy joint-rotation scan "
            f"{t_np * 1e3:.1f} ms | {t_np / t_hct:.0f}x |"]
    if n_big > n_numpy:
        big = hct.Index(codes * (n_big // n_numpy))
        t_big = median_time(lambda: big.search(query, k=10), max(3, repeats // 5))
        rows.append(f"| Index.search k=10, {len(big):,} polar codes | {t_big * 1e3:.1f} ms | NumPy on "
                    f"{n_numpy:,}: {t_np * 1e3:.1f} ms | {t_np / t_big:.1f}x (10x the codes) |")
    return rows


def bench_map(frames: int) -> list[str]:
    from hct.synth import FloorPlan, Lighting, Tour, render_tour, write_sequence

    with tempfile.TemporaryDirectory() as tmp:
        plan = FloorPlan.generate(seed=0)
        write_sequence(render_tour(plan, Tour.mapping(plan, frames=frames), size=(512, 384),
                                   lighting=Lighting.day(), seed=0), tmp)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hct.cli", "map", tmp, "-o", f"{tmp}/m.hctmap", "-q"], check=True)
        t = time.perf_counter() - t0
    return [f"| hct map, polar, {frames} JPEG frames 512x384 (whole command) | {frames / t:.0f} frames/s | | |"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and codes")
    a = ap.parse_args()
    repeats = 20 if a.quick else 200
    rows = ["| operation | hct | alternative | ratio |", "|---|---|---|---|"]
    rows += bench_encode(repeats)
    rows += bench_search(20_000 if a.quick else 100_000, 0 if a.quick else 1_000_000, 10 if a.quick else 30)
    rows += bench_map(60 if a.quick else 300)
    print("\n".join(rows))
    for f in FAILURES:
        print("MISMATCH:", f, file=sys.stderr)
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
