"""The numbers behind docs/scale.md: per-frame stage costs, memory per stored code, search time.

    python benches/bench_scale.py [--quick] [--frames N] [--codes N] [--archive-codes N]

1. Per frame, on rendered 640x480 mirror-ring frames stored as JPEG (quality 95):
   JPEG decoding (``cv2.imdecode``); the polar code (``hct.encode_image``, cells and
   bits in one call); SIFT extraction (``hct.extract``) and the hull code
   (``hct.encode``); writing a 1,000-row partition (Arrow table, Parquet, atomic write
   with fsync), per row; and the whole archive path (``hct.dask.encode_archive``,
   serial) per frame for both kinds.
2. Memory per stored code of each kind: the resident set size of a fresh process
   before and after adding ``--codes`` codes (default 1,000,000) to one ``hct.Index``,
   10,000 at a time (so that the Python objects in flight stay small); and around one
   ``hct.Index.from_packed`` of the same codes (as hct.dask builds its indexes).
3. Index building: ``Index.from_packed`` against one ``Code.from_bytes`` per code.
4. Search: ``Index.search`` (k=10) over those polar codes, one query and a batch of
   16; and ``hct.dask.search`` over an archive of ``--archive-codes`` polar codes in
   partitions of 1,000 (read, index build, scan), serial.
Times are medians of repeats (time.perf_counter).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def median(fn, repeats: int = 5) -> float:
    fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def frames(n: int, folder: Path):
    from hct.synth import FloorPlan, Lighting, Tour, render_tour, write_sequence

    plan = FloorPlan.generate(seed=0)
    tour = render_tour(plan, Tour.mapping(plan, frames=n), size=(640, 480), lighting=Lighting.day(), seed=0)
    paths = write_sequence(tour, folder)
    return paths, tour.ring


def stages(n: int) -> dict:
    import cv2

    import hct
    import hct.dask
    import pyarrow as pa
    import pyarrow.parquet as pq
    from hct._atomic import write_atomic

    out = {}
    with tempfile.TemporaryDirectory(prefix="hct-scale-") as tmp:
        tmp = Path(tmp)
        paths, ring = frames(n, tmp / "tour")
        mask = hct.RingMask(center=tuple(ring.center), inner=ring.inner, outer=ring.outer)
        blobs = [Path(p).read_bytes() for p in paths]
        images = [cv2.imdecode(np.frombuffer(b, np.uint8), cv2.IMREAD_COLOR) for b in blobs]
        per = lambda seconds: 1e3 * seconds / n  # noqa: E731  (ms per frame)
        out["decode_ms"] = per(median(lambda: [cv2.imdecode(np.frombuffer(b, np.uint8), cv2.IMREAD_COLOR)
                                               for b in blobs], 3))
        out["polar_encode_ms"] = per(median(lambda: [hct.encode_image(im, kind="polar", mask=mask)
                                                     for im in images], 3))
        feats = [hct.extract(im, detector="sift") for im in images]
        out["sift_extract_ms"] = per(median(lambda: [hct.extract(im, detector="sift") for im in images], 1))
        out["hull_encode_ms"] = per(median(lambda: [hct.encode(k, d) for k, d in feats], 3))
        # 1000 distinct codes (repeated ones would let Parquet's dictionary encoding cheat).
        proto = bytes(hct.encode_image(images[0], kind="polar", mask=mask))
        payload = hct.Code.from_bytes(proto).total_bits // 8
        body = np.random.default_rng(2).integers(0, 256, (1000, payload), dtype=np.uint8)
        rows = [proto[: len(proto) - payload] + r.tobytes() for r in body]

        def write():
            table = pa.Table.from_pydict({
                "code": rows, "source": [paths[0]] * 1000, "frame": list(range(1000)),
                "timestamp": [0.5] * 1000, "pose_x": [1.0] * 1000, "pose_y": [2.0] * 1000,
                "pose_theta": [0.1] * 1000, "label": ["corridor"] * 1000, "path": [paths[0]] * 1000,
            }, schema=hct.dask.SCHEMA)
            sink = pa.BufferOutputStream()
            pq.write_table(table, sink)
            write_atomic(tmp / "part.parquet", memoryview(sink.getvalue()))

        out["write_ms_per_row"] = median(write, 5)  # seconds per 1000 rows = ms per row
        out["partition_file_bytes_per_row"] = (tmp / "part.parquet").stat().st_size / 1000
        for kind, settings in (("polar", hct.Settings(mask=mask, image_size=(640, 480))),
                               ("hull", hct.Settings(code="hull", detector="sift"))):
            t0 = time.perf_counter()
            hct.dask.encode_archive(str(tmp / "tour"), tmp / f"arch-{kind}", settings=settings,
                                    partition_frames=max(1, n // 2), progress=False)
            out[f"archive_{kind}_ms"] = per(time.perf_counter() - t0)
    return out


_MEMORY_CHILD = r"""
import json, sys, numpy as np, hct
kind, n = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(0)
def rss():
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith("VmRSS:"))
img = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
if kind == "hull":
    from hct.synth import FloorPlan, Lighting, Tour, render_tour
    plan = FloorPlan.generate(seed=0)
    tour = render_tour(plan, Tour.mapping(plan, frames=100), size=(640, 480), lighting=Lighting.day(), seed=0)
    pool = [bytes(hct.encode(*hct.extract(f.image, detector="sift"))) for f in tour]
    make = lambda i: [hct.Code.from_bytes(pool[j % len(pool)]) for j in range(i, i + 10000)]
    code_bytes = sum(len(b) for b in pool) / len(pool)
else:
    kw = {"mask": hct.RingMask(center=(320, 240), inner=40, outer=200)} if kind == "polar" else {}
    proto = bytes(hct.encode_image(img, kind=kind, **kw))
    payload = hct.Code.from_bytes(proto).total_bits // 8
    head = proto[: len(proto) - payload]
    assert payload * 8 == hct.Code.from_bytes(proto).total_bits
    def make(i):
        body = rng.integers(0, 256, (10000, payload), dtype=np.uint8)
        return [hct.Code.from_bytes(head + row.tobytes()) for row in body]
    code_bytes = len(proto)
index = hct.Index()
index.extend(make(0))          # the first chunk: allocator and kind set up
before = rss()
for i in range(10000, n, 10000):
    index.extend(make(i))
after = rss()
res = {"kind": kind, "codes": len(index), "code_bytes": code_bytes,
       "rss_bytes_per_code": (after - before) / (len(index) - 10000)}
# The same codes packed (Arrow's layout), then one Index.from_packed: what hct.dask builds.
packed = b"".join(bytes(index[i]) for i in range(len(index)))
offsets = np.cumsum([0] + [len(bytes(index[i])) for i in range(len(index))]).astype(np.int64)
data = np.frombuffer(packed, np.uint8)
del index
start = rss()
index = hct.Index.from_packed(data, offsets)
res["packed_rss_bytes_per_code"] = (rss() - start) / len(index)
if kind == "polar":
    import time, statistics
    q = index[12345]
    qs = [index[i] for i in range(0, 16 * 997, 997)]
    def med(fn, r):
        fn(); t = []
        for _ in range(r):
            t0 = time.perf_counter(); fn(); t.append(time.perf_counter() - t0)
        return statistics.median(t)
    res["search_1_ms"] = 1e3 * med(lambda: index.search(q, 10), 5)
    res["search_batch16_ms"] = 1e3 * med(lambda: index.search_batch(qs, 10), 3)
print(json.dumps(res))
"""


def memory(kind: str, n: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "python") + os.pathsep + os.environ.get("PYTHONPATH", "")}
    r = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, kind, str(n)], capture_output=True, text=True,
                       env=env, timeout=3600)
    if r.returncode:
        raise RuntimeError(r.stderr)
    return json.loads(r.stdout.strip().splitlines()[-1])


def archive_search(n: int) -> dict:
    import hct
    import hct.dask
    import pyarrow as pa
    import pyarrow.parquet as pq
    from hct.dask.partition import index_from_column, read_partition

    rng = np.random.default_rng(1)
    proto = bytes(hct.encode_image(rng.integers(0, 255, (480, 640, 3), dtype=np.uint8), kind="polar",
                                   mask=hct.RingMask(center=(320, 240), inner=40, outer=200)))
    head, payload = proto[:11], len(proto) - 11
    with tempfile.TemporaryDirectory(prefix="hct-scale-search-") as tmp:
        src = Path(tmp) / "src"
        src.mkdir()
        (src / "a.png").write_bytes(b"")  # a source path for the manifest (never read)
        arch = Path(tmp) / "arch"
        arch.mkdir()
        from hct.dask.manifest import Manifest
        from hct.dask.partition import Partition

        parts = tuple(Partition(0, str(src), i, i + 1000, 1) for i in range(0, n, 1000))
        settings = hct.Settings()
        Manifest(settings, {}, (str(src),), {}, 1000, parts).write(str(arch))
        for p in parts:
            body = rng.integers(0, 256, (1000, payload), dtype=np.uint8)
            codes = [head + row.tobytes() for row in body]
            t = pa.Table.from_pydict({"code": codes, "source": [str(src)] * 1000, "frame": list(range(p.start, p.stop)),
                                      "timestamp": [None] * 1000, "pose_x": [None] * 1000, "pose_y": [None] * 1000,
                                      "pose_theta": [None] * 1000, "label": [None] * 1000, "path": [None] * 1000},
                                     schema=hct.dask.SCHEMA)
            pq.write_table(t, arch / p.file)
        first = str(arch / parts[0].file)
        q = [hct.Code.from_bytes(head + rng.integers(0, 256, payload, dtype=np.uint8).tobytes()) for _ in range(16)]
        read = median(lambda: read_partition(first, ["code"]), 5)
        col = read_partition(first, ["code"])["code"]
        build = median(lambda: index_from_column(col), 5)
        index = index_from_column(col)
        scan = median(lambda: index.search_batch(q, 10), 5)
        t0 = time.perf_counter()
        r1 = hct.dask.search(arch, q[:1], 10)
        one = time.perf_counter() - t0
        t0 = time.perf_counter()
        hct.dask.search(arch, q, 10)
        sixteen = time.perf_counter() - t0
        assert r1.ids.shape == (1, 10)
        return {"archive_codes": n, "partitions": len(parts), "from_packed": hasattr(hct.Index, "from_packed"),
                "partition_read_ms": 1e3 * read, "partition_build_ms": 1e3 * build,
                "partition_scan16_ms": 1e3 * scan, "search_1_s": one, "search_16_s": sixteen}


def build_cost(n: int) -> dict:
    """Microseconds per code to build an Index of n polar codes: from_packed vs one Code each."""
    import hct

    rng = np.random.default_rng(3)
    proto = bytes(hct.encode_image(rng.integers(0, 255, (480, 640, 3), dtype=np.uint8), kind="polar",
                                   mask=hct.RingMask(center=(320, 240), inner=40, outer=200)))
    head, payload = proto[:11], len(proto) - 11
    blobs = [head + r.tobytes() for r in rng.integers(0, 256, (n, payload), dtype=np.uint8)]
    data = np.frombuffer(b"".join(blobs), np.uint8)
    offsets = np.arange(n + 1, dtype=np.int64) * len(proto)
    packed = median(lambda: hct.Index.from_packed(data, offsets), 3)
    objects = median(lambda: hct.Index([hct.Code.from_bytes(b) for b in blobs]), 3)
    return {"from_packed_us": 1e6 * packed / n, "codes_us": 1e6 * objects / n}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer frames and codes")
    ap.add_argument("--frames", type=int, default=None, help="frames for the stage costs (default 100, quick 20)")
    ap.add_argument("--codes", type=int, default=None, help="codes per Index for memory (default 1e6, quick 1e5)")
    ap.add_argument("--archive-codes", type=int, default=None, help="codes in the search archive (default 2e5)")
    args = ap.parse_args(argv)
    n_frames = args.frames or (20 if args.quick else 100)
    n_codes = args.codes or (100_000 if args.quick else 1_000_000)
    n_arch = args.archive_codes or (20_000 if args.quick else 200_000)

    s = stages(n_frames)
    print(f"per frame, 640x480 JPEG, {n_frames} frames (ms):")
    for k, v in s.items():
        print(f"  {k:<30} {v:8.3f}")
    print(f"memory per stored code, Index of {n_codes} codes:")
    search = None
    for kind in ("polar", "panorama", "grid", "hull"):
        m = memory(kind, n_codes)
        print(f"  {kind:<9} code {m['code_bytes']:6.1f} B   RSS {m['rss_bytes_per_code']:6.1f} B/code (Index.extend), "
              f"{m['packed_rss_bytes_per_code']:6.1f} B/code (Index.from_packed)")
        if kind == "polar":
            search = m
    print(f"Index.search over {n_codes} polar codes: k=10 one query {search['search_1_ms']:.1f} ms, "
          f"16 queries {search['search_batch16_ms']:.1f} ms")
    for n in (1000, 100_000):
        b = build_cost(n)
        print(f"Index build, {n} polar codes: from_packed {b['from_packed_us']:.2f} us/code, "
              f"Index([Code.from_bytes(b) ...]) {b['codes_us']:.2f} us/code")
    a = archive_search(n_arch)
    print(f"hct.dask.search over {a['archive_codes']} polar codes in {a['partitions']} partitions "
          f"(from_packed: {a['from_packed']}):")
    print(f"  per partition of 1000: read {a['partition_read_ms']:.2f} ms, index build {a['partition_build_ms']:.2f} ms, "
          f"scan of 16 queries {a['partition_scan16_ms']:.2f} ms")
    print(f"  whole archive, serial: 1 query {a['search_1_s']:.2f} s, 16 queries {a['search_16_s']:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
