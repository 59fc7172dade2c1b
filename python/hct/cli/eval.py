"""``hct eval``: the experiments on the real data (hct.eval)."""

from __future__ import annotations

from .common import CLIError, optional_module, verb_parser


def add_eval(sub, common, fmt):
    p = verb_parser(sub, "eval", common, fmt,
                    help="run the paper's experiments on the real data",
                    description="Run the evaluation experiments on real data (hct.eval.run) and write tables and\n"
                                "figures to OUTDIR (results.md and img/*.png). The real data is looked for in\n"
                                "--data-dir, $HCT_DATA_DIR, or ../shared/data beside the checkout; sections\n"
                                "whose data is missing are reported as skipped. Sections run on --jobs worker\n"
                                "processes. The full run needs about 14 CPU-minutes (821-954 s measured), so\n"
                                "about 7-8 minutes on 2 cores (420-493 s measured); --quick about 35 s\n"
                                "(33 s measured).",
                    example="hct eval -o eval/ --data-dir ../shared/data --quick")
    p.add_argument("-o", "--out-dir", default=None, metavar="OUTDIR",
                   help="output folder (default: docs/ of the source checkout when run from one, else ./hct-eval)")
    p.add_argument("--data-dir", default=None, metavar="DIR", help="folder with the real data sets (default: $HCT_DATA_DIR, else ../shared/data beside the checkout)")
    p.add_argument("--quick", action="store_true", help="a fast subset")
    p.add_argument("--jobs", type=int, default=2, metavar="N",
                   help="worker processes; the numbers do not depend on it (default: 2; 1 = in this process)")
    p.set_defaults(func=run_eval)


def run_eval(args) -> int:
    mod = optional_module("hct.eval")
    if args.jobs < 1:
        raise CLIError(f"--jobs must be at least 1, got {args.jobs}")
    summary = mod.run(out_dir=args.out_dir, data_dir=args.data_dir, quick=args.quick, jobs=args.jobs)
    if isinstance(summary, str) and summary:
        print(summary)
    return 0
