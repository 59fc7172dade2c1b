"""``hct localize MAP INPUT...``: the map node of every frame of a sequence."""

from __future__ import annotations

import os
import time

from .common import (
    check_output,
    input_options,
    load_map,
    open_input,
    positive_int,
    say,
    show_progress,
    source_of,
    verb_parser,
    write_text_output,
)


def add_localize(sub, common, fmt):
    p = verb_parser(sub, "localize", common, fmt,
                    help="recognise the map node of every frame of a sequence",
                    description="Encode every frame of INPUT with the map's settings and give it the most\n"
                                "similar node of MAP (rotation-minimised Hamming similarity, or the paper's Psi\n"
                                "rule), matched as a sequence against the map's mapping frames (the default,\n"
                                "--filter sequence), smoothed by an HMM over the nodes, or frame by frame.\n\n"
                                "Output: one row per frame (frame, node, score, label of the node, true label\n"
                                "when the input has labels, timestamp, pose, top-k nodes, matched mapping frame,\n"
                                "calibrated confidence, new-place flag) as CSV or JSON to\n"
                                "FILE or stdout; a progress bar and a summary line (frames, rate of correct\n"
                                "labels when true labels are known) on stderr.",
                    example="hct localize seq1.hctmap cold/seq2_cloudy1 --filter hmm -o seq2.csv")
    p.add_argument("map", metavar="MAP", help="map file written by 'hct map'")
    p.add_argument("input", nargs="+", metavar="INPUT", help="video, image folder, COLD sequence, ROS bag / MCAP file, or image paths")
    p.add_argument("--rule", choices=("hamming", "paper"), default="hamming",
                   help="node choice: best Hamming similarity (default) or the paper's Eq. 11")
    p.add_argument("--filter", choices=("none", "hmm", "sequence"), default="sequence",
                   help="temporal filter: sequence matching against the mapping frames (default; chosen by\n"
                        "hct eval's paired rule, docs/design.md), an HMM over the nodes, or none (single frames)")
    p.add_argument("--length", type=positive_int, default=None, metavar="N",
                   help="with --filter sequence: query frames a matched path spans (default %d)" % _default_length())
    p.add_argument("--no-speed-prior", action="store_true",
                   help="with --filter sequence: never answer by straight lines at the run's measured speed\n"
                        "(the default does while that estimate is sure; docs/design.md)")
    p.add_argument("--k", type=positive_int, default=3, help="number of best nodes listed per frame (default 3)")
    p.add_argument("--format", choices=("csv", "json"), default=None,
                   help="output format (default: from the -o suffix, else csv)")
    p.add_argument("-o", "--output", default=None, metavar="FILE", help="output file (default stdout)")
    input_options(p)
    p.set_defaults(func=run_localize)


def _default_length() -> int:
    from ..sequence import DEFAULT_LENGTH

    return DEFAULT_LENGTH


def run_localize(args) -> int:
    from ..localize import Localizer
    from .results import format_records, to_record

    fmt = args.format or ("json" if (args.output or "").lower().endswith(".json") else "csv")
    if args.output not in (None, "-"):
        check_output(args.output)
    if not os.path.exists(args.map):
        raise FileNotFoundError(f"{args.map}: no such map file")
    m = load_map(args.map)
    seq = open_input(source_of(args.input), args)
    extra = {} if args.length is None else {"length": args.length}
    if args.no_speed_prior:
        extra["speed_prior"] = False
    if extra and args.filter != "sequence":
        raise ValueError(f"{'--length' if args.length is not None else '--no-speed-prior'} applies to --filter sequence only")
    loc = Localizer(m, rule=args.rule, filter=None if args.filter == "none" else args.filter, k=args.k, **extra)
    t0 = time.perf_counter()
    results = loc.localize(seq, progress=show_progress(args))
    elapsed = time.perf_counter() - t0
    records = [to_record(r) for r in results]
    write_text_output(args.output, format_records(records, fmt))
    n = len(records)
    judged = [r["correct"] for r in records if r["correct"] is not None]
    parts = [f"hct localize: {n} frames", f"{results.frames_skipped} skipped",
             f"{n / elapsed:.1f} frames/s" if elapsed > 0 else "instant"]
    if judged:
        good = sum(judged)
        parts.append(f"correct labels {good}/{len(judged)} ({100.0 * good / len(judged):.1f}%)")
    else:
        parts.append("no true labels")
    if args.output not in (None, "-"):
        parts.append(f"written to {args.output}")
    say(args, ", ".join(parts))
    return 0
