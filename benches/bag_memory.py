"""Peak memory of reading a large bag: does hct stream it, or load it?

    python benches/bag_memory.py write big.bag --frames 2600            # ~1.5 GB ROS 1 bag
    python benches/bag_memory.py write big_mcap --storage mcap --frames 2600
    python benches/bag_memory.py read big.bag                           # peak Python heap and RSS

``write`` renders 40 demo frames (512x384 BGR, 590 kB raw each) and repeats them with
advancing stamps and odometry; ``read`` iterates every frame with the odometry poses.
For the whole pipeline, run ``/usr/bin/time -v hct map big.bag --odom /odom -o big.hctmap``
and read "Maximum resident set size".
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import tracemalloc
from types import SimpleNamespace


def write(path: str, storage: str, frames: int) -> None:
    from hct.synth import FloorPlan, Tour, render_tour
    from hct.synth.bag import write_bag

    plan = FloorPlan.generate(seed=0)
    base = list(render_tour(plan, Tour.mapping(plan, frames=40), size=(512, 384)))

    def stream():
        for i in range(frames):
            f = base[i % len(base)]
            yield SimpleNamespace(image=f.image, timestamp=0.1 * i, pose=f.pose)

    t0 = time.perf_counter()
    write_bag(stream(), path, storage=storage, odometry="/odom")
    size = sum(os.path.getsize(os.path.join(d, n)) for d, _, ns in os.walk(path) for n in ns) \
        if os.path.isdir(path) else os.path.getsize(path)
    print(f"wrote {frames} frames, {size / 1e9:.2f} GB to {path} in {time.perf_counter() - t0:.0f} s")


def read(path: str) -> None:
    import hct

    tracemalloc.start()
    t0 = time.perf_counter()
    seq = hct.read_sequence(path, odometry="/odom")
    n = posed = 0
    for f in seq:
        n += 1
        posed += f.pose is not None
    _, peak = tracemalloc.get_traced_memory()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux
    print(f"{path}: {n} frames ({posed} with poses) in {time.perf_counter() - t0:.0f} s; "
          f"peak Python heap {peak / 1e6:.1f} MB, peak RSS {rss:.0f} MB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write")
    w.add_argument("path")
    w.add_argument("--storage", default="ros1", choices=("ros1", "sqlite3", "mcap", "mcap-file"))
    w.add_argument("--frames", type=int, default=2600)
    r = sub.add_parser("read")
    r.add_argument("path")
    args = ap.parse_args()
    if args.cmd == "write":
        write(args.path, args.storage, args.frames)
    else:
        read(args.path)


if __name__ == "__main__":
    main()
