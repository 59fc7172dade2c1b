"""Benchmark ``hct.dask.encode_archive`` on a LocalCluster of 1 and of 2 workers.

    python benches/bench_dask.py [--quick] [--frames N] [--size WxH] [--partition-frames N]

Renders the built-in mirror-ring tour (``hct.synth``) to JPEG files once (2,000 frames
of 512x384 by default, 300 with ``--quick``), then encodes them with the polar code
(the tour's known ring, so that no estimate differs between runs) three ways, in this
one run: a serial loop without a cluster, and LocalClusters of 1 and 2 worker
processes with one thread each (every process encodes one frame first, to set up
imports and the census layout, before the clock starts). Reports frames/s of each and the speed-up of 2
workers over 1 (the clusters are started before the clock starts), and checks that
the three archives hold the same rows (exit status 1 if not).

Reading a folder decodes JPEGs ahead on a small thread pool inside each worker, so one
"single-threaded" worker already uses more than one core for part of the time: the
speed-up of the second worker is bounded by that, and by what else runs on the machine.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path


def render(folder: Path, frames: int, size: tuple[int, int]):
    from hct.synth import FloorPlan, Lighting, Tour, render_tour, write_sequence

    plan = FloorPlan.generate(seed=0)
    tour = render_tour(plan, Tour.mapping(plan, frames=frames), size=size, lighting=Lighting.day(), seed=0)
    write_sequence(tour, folder)
    return tour.ring


def warm_up(source: str, settings: dict) -> None:
    """Encode one frame: imports, OpenCV and the census layout set up (once per process)."""
    import hct
    from hct.pipeline import Settings, encode_frames

    list(encode_frames(hct.read_sequence(source, stop=1), Settings.from_dict(settings)))


def timed_archive(source: str, out: Path, settings, partition_frames: int, client=None):
    import hct.dask

    t0 = time.perf_counter()
    summary = hct.dask.encode_archive(source, out, settings=settings, client=client,
                                      partition_frames=partition_frames, progress=False)
    return summary, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="300 frames instead of 2,000")
    ap.add_argument("--frames", type=int, default=None, help="frames to render (default 2000, --quick 300)")
    ap.add_argument("--size", default="512x384", help="frame size WxH (default 512x384)")
    ap.add_argument("--partition-frames", type=int, default=None,
                    help="frames per partition (default: frames / 20, so that 2 workers stay busy)")
    args = ap.parse_args(argv)
    frames = args.frames or (300 if args.quick else 2000)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    part = args.partition_frames or max(1, frames // 20)

    import hct
    import hct.dask
    from distributed import Client, LocalCluster

    with tempfile.TemporaryDirectory(prefix="hct-bench-dask-") as tmp:
        root = Path(tmp)
        t0 = time.perf_counter()
        ring = render(root / "tour", frames, size)
        print(f"rendered {frames} frames of {size[0]}x{size[1]} as JPEG in {time.perf_counter() - t0:.1f} s; "
              f"{part} frames per partition, polar code, {os.cpu_count()} CPUs")
        settings = hct.Settings(mask=hct.RingMask(center=tuple(ring.center), inner=ring.inner, outer=ring.outer),
                                image_size=size)
        source = str(root / "tour")
        rows, warm = {}, {}
        warm_up(source, settings.to_dict())
        summary, serial = timed_archive(source, root / "serial", settings, part)
        rows["serial (no cluster)"] = serial
        for n in (1, 2):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            with cluster, Client(cluster) as client:
                # A worker imports hct and OpenCV and builds the census layout on its first
                # frame: a start-up cost, paid before the clock starts and reported apart.
                t0 = time.perf_counter()
                client.run(warm_up, source, settings.to_dict())
                warm[n] = time.perf_counter() - t0
                s, seconds = timed_archive(source, root / f"w{n}", settings, part, client)
                assert s.frames == summary.frames, (s, summary)
            rows[f"LocalCluster, {n} worker{'s' if n > 1 else ''}"] = seconds
        same = all(hct.dask.read_archive(root / name).equals(hct.dask.read_archive(root / "serial"))
                   for name in ("w1", "w2"))
    print(f"{'run':<28} {'seconds':>8} {'frames/s':>9}")
    for name, seconds in rows.items():
        print(f"{name:<28} {seconds:>8.2f} {summary.frames / seconds:>9.1f}")
    one, two = rows["LocalCluster, 1 worker"], rows["LocalCluster, 2 workers"]
    print(f"speed-up of 2 workers over 1: {one / two:.2f}x ({summary.frames} frames, "
          f"{summary.partitions} partitions)")
    print("worker start-up (imports, first frame; not timed above): " + ", ".join(f"{n} worker(s) {t:.2f} s"
                                                                        for n, t in warm.items()))
    print("archives identical: " + ("yes" if same else "NO"))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
