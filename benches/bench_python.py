"""Benchmark the Python API (Rust core) against the pure NumPy reference, same inputs,
same run, and check that both agree on every input.

    python benches/bench_python.py [--quick]

Rows: ``hct.encode`` on random point sets (100 / 400 / 2000 points, layers 2 / 3 /
"all"), against the SciPy/Qhull onion peel of benches/qhull_peel.py, on 4 points (the
cost of a call), and on SIFT keypoints of real frames (Pepper, Corridor); ``hct.distance`` on
realistic codes (2 layers of 10-40 bits, and 3 layers of 60-100 bits: the multi-word
path); ``Index.search`` / ``search_batch`` against a vectorised NumPy brute force.
Times are medians over repeats (time.perf_counter); a fast call is looped so that one
sample takes at least ~2 ms, and the per-call time is reported. Exit status 1 when any
answer differs.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benches"))

import hct  # noqa: E402
import reference as R  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
PEPPER = DATA / "pepper" / "offlinetest" / "imgs" / "img00000.png"
CORRIDOR = DATA / "corridor" / "query" / "0000010.jpg"

ROWS: list[tuple[str, str, float, float, bool]] = []
QHULL: list[tuple[int, int, float]] = []
CALLS: list[tuple[str, float]] = []
FAILURES: list[str] = []


def per_call(fn, repeats: int, min_sample: float = 2e-3) -> float:
    """Median seconds per call of fn over `repeats` samples (calls looped per sample)."""
    t0 = time.perf_counter()
    fn()
    once = time.perf_counter() - t0
    number = max(1, int(min_sample / max(once, 1e-9)))
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


def record(op: str, what: str, t_hct: float, t_ref: float, ok: bool, detail: str = "") -> None:
    ROWS.append((op, what, t_hct, t_ref, ok))
    if not ok:
        FAILURES.append(f"{op} {what}: {detail}")
    print(f"  {op:<14} {what:<34} hct {fmt(t_hct):>9}  ref {fmt(t_ref):>9}  {'ok' if ok else 'MISMATCH'}",
          file=sys.stderr, flush=True)


def fmt(t: float) -> str:
    if t >= 1:
        return f"{t:.2f} s"
    if t >= 1e-3:
        return f"{t * 1e3:.2f} ms"
    return f"{t * 1e6:.1f} us"


def quiet(fn):
    def run():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", hct.FlatStrengthWarning)
            return fn()

    return run


# --------------------------------------------------------------------------- encode


def encode_row(what, keypoints, pos, s, layers, reps_hct, reps_ref, strength=None):
    depth = None if layers == "all" else layers
    if strength is None:
        run_hct = quiet(lambda: hct.encode(keypoints, layers=layers))
    else:
        run_hct = quiet(lambda: hct.encode(keypoints, strength=strength, layers=layers))
    code = run_hct()
    t0 = time.perf_counter()
    want_bits, want_idx = R.encode(pos, s, depth)
    first_ref = time.perf_counter() - t0
    got_idx = tuple(tuple(int(i) for i in ix) for ix in code.indices)
    ok = code.bits == want_bits and got_idx == want_idx
    t_hct = per_call(run_hct, reps_hct)
    t_ref = first_ref if reps_ref <= 1 else per_call(lambda: R.encode(pos, s, depth), reps_ref - 1, 0)
    record("encode", f"{what}, layers={layers} ({code.num_layers} lay, {code.total_bits} b)", t_hct, t_ref, ok,
           f"hct {code.bits[:2]}... vs ref {want_bits[:2]}...")


def bench_encode(quick: bool) -> None:
    rng = np.random.default_rng(2024)
    sizes = (100, 400) if quick else (100, 400, 2000)
    for n in sizes:
        pos = rng.uniform(0, 640, (n, 2))
        pos[:, 1] *= 0.75
        s = rng.uniform(0, 0.05, n)
        for layers in (2, 3, "all"):
            if quick and layers == 3:
                continue
            heavy = n >= 2000 and layers == "all"
            encode_row(f"{n} random pts", pos, pos, s, layers, 7 if quick else 15, 1 if heavy or quick else 3, strength=s)


def bench_real(quick: bool) -> None:
    import cv2

    for name, path in (("Pepper frame SIFT", PEPPER), ("Corridor frame SIFT", CORRIDOR)):
        if not path.exists():
            print(f"  (skipping {name}: {path} not found)", file=sys.stderr)
            continue
        img = cv2.imread(str(path))
        kps, _ = hct.extract(img, detector="sift")
        pos = np.array([k.pt for k in kps], np.float64).reshape(-1, 2)
        resp = np.array([k.response for k in kps], np.float64)
        ndist = len(np.unique(pos, axis=0)) if len(pos) else 0
        for layers in (2, "all"):
            encode_row(f"{name} {len(kps)} kp/{ndist} sites", kps, pos, resp, layers, 7 if quick else 15,
                       1 if quick else 3)


def bench_qhull(quick: bool) -> None:
    """hct.encode against the afternoon's SciPy version (benches/qhull_peel.py)."""
    import qhull_peel as Q

    rng = np.random.default_rng(99)
    for n, layers in ((400, 3),) if quick else ((100, 2), (400, 2), (400, 3), (2000, 3)):
        pos = rng.uniform(0, 640, (n, 2))
        pos[:, 1] *= 0.75
        s = rng.uniform(0, 0.05, n)
        code = hct.encode(pos, strength=s, layers=layers)
        want_bits, want_idx = Q.encode(pos, s, layers)
        ok = code.bits == want_bits and tuple(tuple(int(i) for i in ix) for ix in code.indices) == want_idx
        t_hct = per_call(lambda: hct.encode(pos, strength=s, layers=layers), 15)
        t_ref = per_call(lambda: Q.encode(pos, s, layers), 5 if quick else 9)
        record("encode/Qhull", f"{n} random pts, layers={layers}", t_hct, t_ref, ok, "bits differ from SciPy's peel")
        QHULL.append((n, layers, t_ref / t_hct))


def bench_call() -> None:
    """The fixed cost of one call: 4 points, as an array and as cv2.KeyPoint objects."""
    import cv2

    pos = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    s = np.array([1.0, 3.0, 2.0, 4.0])
    kps = [cv2.KeyPoint(float(x), float(y), 3.0, -1, float(r)) for (x, y), r in zip(pos, s)]
    for what, run in (("array", lambda: hct.encode(pos, strength=s)), ("cv2.KeyPoint list", lambda: hct.encode(kps))):
        CALLS.append((what, per_call(run, 15, 20e-3)))


# --------------------------------------------------------------------------- distance


def random_code(rng, layers, lo, hi):
    return ["".join(rng.choice(["0", "1"], size=int(rng.integers(lo, hi + 1)))) for _ in range(layers)]


def bench_distance(quick: bool) -> None:
    rng = np.random.default_rng(7)
    for layers, lo, hi, npairs in ((2, 10, 40, 100 if quick else 300), (3, 60, 100, 20 if quick else 60)):
        pairs_bits = [(random_code(rng, layers, lo, hi), random_code(rng, layers, lo, hi)) for _ in range(npairs)]
        pairs = [(hct.Code.from_bits(a), hct.Code.from_bits(b)) for a, b in pairs_bits]
        got = [hct.distance(a, b) for a, b in pairs]
        want = [R.distance(a, b) for a, b in pairs_bits]
        ok = got == want
        t_hct = per_call(lambda: [hct.distance(a, b) for a, b in pairs], 9) / npairs
        t_ref = per_call(lambda: [R.distance(a, b) for a, b in pairs_bits], 3 if quick else 5, 0) / npairs
        record("distance", f"{layers} layers x {lo}-{hi} bits, per pair", t_hct, t_ref, ok,
               f"{sum(g != w for g, w in zip(got, want))} of {npairs} differ")


# --------------------------------------------------------------------------- index search


class NumpyBruteForce:
    """Exact k-NN by the design's distance, vectorised per (layer, stored length) group."""

    def __init__(self, codes_bits):
        self.n = len(codes_bits)
        self.layers = max((len(c) for c in codes_bits), default=0)
        self.groups = []  # per layer: {length: (ids, bits matrix)}
        for l in range(self.layers):
            by_len: dict[int, list[int]] = {}
            for i, c in enumerate(codes_bits):
                by_len.setdefault(len(c[l]) if l < len(c) else 0, []).append(i)
            g = {}
            for length, ids in by_len.items():
                mat = np.array([[ch == "1" for ch in (codes_bits[i][l] if l < len(codes_bits[i]) else "")]
                                for i in ids], dtype=bool).reshape(len(ids), length)
                g[length] = (np.array(ids), mat)
            self.groups.append(g)

    @staticmethod
    def _layer(q: np.ndarray, mat: np.ndarray) -> np.ndarray:
        m, n = len(q), mat.shape[1]
        if m == 0 or n == 0:
            return np.full(len(mat), max(m, n))
        if m <= n:  # rotate the query, slide it along every arc of the stored layer
            rot = q[(np.arange(m)[:, None] + np.arange(m)[None, :]) % m]  # (s, i)
            arcs = mat[:, (np.arange(n)[:, None] + np.arange(m)[None, :]) % n]  # (c, r, i)
            mism = (rot[None, :, None, :] != arcs[:, None, :, :]).sum(-1)  # (c, s, r)
        else:  # the stored layer is shorter: rotate it, slide along the query's arcs
            rot = mat[:, (np.arange(n)[:, None] + np.arange(n)[None, :]) % n]  # (c, s, i)
            arcs = q[(np.arange(m)[:, None] + np.arange(n)[None, :]) % m]  # (r, i)
            mism = (rot[:, :, None, :] != arcs[None, None, :, :]).sum(-1)
        return abs(m - n) + mism.reshape(len(mat), -1).min(axis=1)

    def search(self, q_bits, k):
        d = np.zeros(self.n, dtype=np.int64)
        for l in range(max(self.layers, len(q_bits))):
            q = np.array([ch == "1" for ch in (q_bits[l] if l < len(q_bits) else "")], dtype=bool)
            if l >= self.layers:
                d += len(q)
                continue
            for ids, mat in self.groups[l].values():
                d[ids] += self._layer(q, mat)
        order = np.lexsort((np.arange(self.n), d))[:k]
        return order, d[order]


def bench_index(quick: bool) -> None:
    rng = np.random.default_rng(11)
    n_stored, n_q, k = (2000, 5, 10) if quick else (10_000, 20, 10)
    stored = [random_code(rng, 2, 10, 40) for _ in range(n_stored)]
    queries = [random_code(rng, 2, 10, 40) for _ in range(n_q)]
    index = hct.Index([hct.Code.from_bits(c) for c in stored])
    qcodes = [hct.Code.from_bits(q) for q in queries]
    brute = NumpyBruteForce(stored)
    ok, detail = True, ""
    want = [brute.search(q, k) for q in queries]
    for qc, (wi, wd) in zip(qcodes, want):
        gi, gd = index.search(qc, k)
        if gi.tolist() != wi.tolist() or gd.tolist() != wd.tolist():
            ok, detail = False, f"search: {gi.tolist()} {gd.tolist()} vs {wi.tolist()} {wd.tolist()}"
    bi, bd = index.search_batch(qcodes, k)
    for row, (wi, wd) in enumerate(want):
        if bi[row].tolist() != wi.tolist() or bd[row].tolist() != wd.tolist():
            ok, detail = False, f"search_batch row {row} differs"
    t_ref = per_call(lambda: [brute.search(q, k) for q in queries], 3, 0) / n_q
    t_hct = per_call(lambda: [index.search(q, k) for q in qcodes], 9) / n_q
    record("Index.search", f"{n_stored} codes 2x10-40 b, k={k}, per query", t_hct, t_ref, ok, detail)
    t_b = per_call(lambda: index.search_batch(qcodes, k), 9) / n_q
    record("search_batch", f"{n_q} queries, per query", t_b, t_ref, ok, detail)


# --------------------------------------------------------------------------- main


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sizes and repeats (about 30 s)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    print("running (progress on stderr)...", file=sys.stderr)
    bench_encode(args.quick)
    bench_qhull(args.quick)
    bench_call()
    bench_real(args.quick)
    bench_distance(args.quick)
    bench_index(args.quick)

    print(f"hct {hct.__version__} vs tests/reference.py (pure NumPy/Python), median per call")
    print()
    print("| operation | input | hct | reference | speed-up | agree |")
    print("|---|---|---:|---:|---:|:---:|")
    for op, what, th, tr, ok in ROWS:
        print(f"| {op} | {what} | {fmt(th)} | {fmt(tr)} | {tr / th:,.0f}x | {'yes' if ok else 'NO'} |")
    print()
    for n, layers, ratio in QHULL:
        print(f"hct.encode vs SciPy/Qhull onion peel, {n} points, {layers} layers: {ratio:.0f}x "
              f"({'meets' if ratio >= 40 else 'misses'} the 40x target)")
    for what, t in CALLS:
        print(f"hct.encode on 4 points ({what}): {fmt(t)} per call, all of it but the core's "
              "own time (cargo bench -- encode/layers=2/4) is call overhead")
    print()
    print(f"total wall time {time.perf_counter() - t0:.1f} s")
    if FAILURES:
        print("DISAGREEMENTS:")
        for f in FAILURES:
            print("  " + f)
        return 1
    print("all answers agree")
    return 0


if __name__ == "__main__":
    sys.exit(main())
