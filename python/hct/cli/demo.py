"""``hct demo``: the whole pipeline on a synthetic omnidirectional tour (hct.demo)."""

from __future__ import annotations

from .common import optional_module, positive_int_upto, show_progress, verb_parser

#: ``hct demo --frames``: the renderer allocates per frame; 300 take under a minute.
MAX_DEMO_FRAMES = 100_000


def _default_frames() -> str:
    # Read from hct.demo when it is there; --help must work without it.
    try:
        from ..demo import DEFAULT_FRAMES
    except ImportError:
        return "hct.demo's"
    return str(DEFAULT_FRAMES)


def add_demo(sub, common, fmt):
    p = verb_parser(sub, "demo", common, fmt,
                    help="run the whole pipeline on a synthetic omnidirectional tour",
                    description="Render a synthetic indoor tour seen by an omnidirectional camera (nothing is\n"
                                "downloaded), build a map with the polar census from a day run, localise a second\n"
                                "run at night and in day light, compare with the paper's hull census and SIFT\n"
                                "matching (on a subsample of the test frames, against the map's node frames; the\n"
                                "table says which), write pictures and results to OUTDIR and print a summary\n"
                                "(hct.demo.run). Under a minute on 2 cores; 'hct eval' has the full comparison.",
                    example="hct demo -o demo/ --frames 300 --seed 1")
    p.add_argument("-o", "--out-dir", default="hct-demo", metavar="OUTDIR", help="output folder (default hct-demo)")
    p.add_argument("--frames", type=positive_int_upto(MAX_DEMO_FRAMES), default=None, metavar="N",
                   help=f"frames per run (default {_default_frames()})")
    p.add_argument("--seed", type=int, default=None, metavar="S",
                   help="random seed of the floor plan and the sensor noise (default 0)")
    p.set_defaults(func=run_demo)


def run_demo(args) -> int:
    mod = optional_module("hct.demo")
    kw = {"out_dir": args.out_dir, "progress": show_progress(args)}
    kw.update({k: v for k, v in (("frames", args.frames), ("seed", args.seed)) if v is not None})
    summary = mod.run(**kw)
    if summary:
        print(summary)
    return 0
