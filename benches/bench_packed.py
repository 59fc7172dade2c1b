"""hct.Index.from_packed at scale: build time, memory per code and search time for
an index of N polar codes built straight from one packed buffer (Arrow's binary
layout, what hct.dask reads from Parquet), with no Python object per code.

    python benches/bench_packed.py [--codes 10000000]

The codes are random payloads behind the header of a real polar code, generated as
one NumPy array; the query is one of them, so the best hit has distance 0.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import hct


def rss() -> int:
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmRSS:"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--codes", type=int, default=10_000_000, help="codes in the index (default 10,000,000)")
    args = ap.parse_args(argv)
    n = args.codes
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    proto = bytes(hct.encode_image(img, kind="polar", mask=hct.RingMask(center=(320, 240), inner=40, outer=200)))
    payload = hct.Code.from_bytes(proto).total_bits // 8
    head = np.frombuffer(proto[: len(proto) - payload], np.uint8)
    rows = np.empty((n, len(proto)), np.uint8)
    rows[:, : len(head)] = head
    for i in range(0, n, 1_000_000):  # in slices, to keep the generator's temporaries small
        rows[i : i + 1_000_000, len(head) :] = rng.integers(0, 256, (min(n - i, 1_000_000), payload), dtype=np.uint8)
    data = rows.reshape(-1)
    offsets = np.arange(n + 1, dtype=np.int64) * len(proto)
    print(f"{n:,} polar codes of {len(proto)} bytes: {data.nbytes / 1e9:.2f} GB packed")
    before = rss()
    t0 = time.perf_counter()
    index = hct.Index.from_packed(data, offsets)
    build = time.perf_counter() - t0
    grown = rss() - before
    print(f"Index.from_packed: {build:.1f} s ({build / n * 1e6:.2f} us per code), "
          f"RSS +{grown / 1e9:.2f} GB ({grown / n:.0f} bytes per code)")
    q = hct.Code.from_bytes(data[: len(proto)].tobytes())
    t0 = time.perf_counter()
    ids, dists = index.search(q, 10)
    search = time.perf_counter() - t0
    print(f"Index.search k=10: {search:.1f} s ({search / n * 1e9:.0f} ns per code); best {ids[0]} at {dists[0]}")
    assert ids[0] == 0 and dists[0] == 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
