"""``python -m hct.synth``: render a demo tour, report the speed, optionally write it.

Example::

    python -m hct.synth --frames 300 --size 512x384 --out /tmp/synth_run
"""

from __future__ import annotations

import argparse
import sys
import time

from . import FloorPlan, Lighting, Tour, render_tour, write_sequence


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hct.synth", description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="plan seed (default 0)")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--size", default="512x384", help="WIDTHxHEIGHT (default 512x384)")
    ap.add_argument("--tour", choices=("mapping", "second"), default="mapping")
    ap.add_argument("--spin", type=int, default=0, help="full turns on the spot")
    ap.add_argument("--lighting", choices=("day", "night", "cloudy"), default="day")
    ap.add_argument("--out", help="write a COLD-like sequence folder here")
    args = ap.parse_args(argv)
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        ap.error(f"--size must look like 512x384, got {args.size!r}")
    plan = FloorPlan.generate(seed=args.seed)
    make = Tour.mapping if args.tour == "mapping" else Tour.second
    tour = make(plan, frames=args.frames, spin=args.spin)
    t0 = time.perf_counter()
    frames = render_tour(plan, tour, size=(w, h), lighting=getattr(Lighting, args.lighting)(), seed=args.seed)
    t1 = time.perf_counter()
    if args.out:
        write_sequence(frames, args.out)
    else:
        for _ in frames:
            pass
    t2 = time.perf_counter()
    n = len(tour)
    print(f"rooms: {', '.join(plan.rooms)}")
    print(f"setup {1000 * (t1 - t0):.0f} ms, {n} frames {w}x{h} in {t2 - t1:.2f} s "
          f"= {1000 * (t2 - t1) / max(n, 1):.1f} ms/frame" + (f", written to {args.out}" if args.out else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
