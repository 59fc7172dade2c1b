"""``hct demo``: the whole pipeline on a synthetic omnidirectional tour (hct.demo)."""

from __future__ import annotations

from ..demo import DEFAULT_FRAMES
from .common import optional_module, positive_int_upto, show_progress, verb_parser

#: ``hct demo --frames``: the renderer allocates per frame; 300 take about a minute.
MAX_DEMO_FRAMES = 100_000


def add_demo(sub, common, fmt):
    p = verb_parser(sub, "demo", common, fmt,
                    help="run the whole pipeline on a synthetic omnidirectional tour",
                    description="Render a synthetic indoor tour seen by an omnidirectional camera (nothing is\n"
                                "downloaded), build a map from a day run, localise a second run at night and write\n"
                                "pictures and results to OUTDIR; prints a summary (hct.demo.run).",
                    example="hct demo -o demo/ --frames 300 --seed 1")
    p.add_argument("-o", "--out-dir", default="hct-demo", metavar="OUTDIR", help="output folder (default hct-demo)")
    p.add_argument("--frames", type=positive_int_upto(MAX_DEMO_FRAMES), default=None, metavar="N",
                   help=f"frames per run (default {DEFAULT_FRAMES})")
    p.add_argument("--seed", type=int, default=None, metavar="S", help="random seed of the floor plan and the sensor noise (default 0)")
    p.set_defaults(func=run_demo)


def run_demo(args) -> int:
    mod = optional_module("hct.demo")
    kw = {"out_dir": args.out_dir, "progress": show_progress(args)}
    kw.update({k: v for k, v in (("frames", args.frames), ("seed", args.seed)) if v is not None})
    summary = mod.run(**kw)
    if summary:
        print(summary)
    return 0
