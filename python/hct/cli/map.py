"""``hct map INPUT... -o MAP``: build a topological map from a sequence."""

from __future__ import annotations

import os
import time

from .common import (
    CLIError,
    check_output,
    code_options,
    feature_options,
    input_options,
    mask_choice,
    nonneg_int,
    open_input,
    resolve_mask,
    ring_sample,
    say,
    settings_kw,
    show_progress,
    size_arg,
    source_of,
    unit_float,
    verb_parser,
)


def add_map(sub, common, fmt):
    p = verb_parser(sub, "map", common, fmt,
                    help="build a topological map from a sequence",
                    description="Encode every frame of INPUT, detect scene changes (by default when the similarity\n"
                                "to the current node drops below --min-similarity; --criterion paper for Eq. 10:\n"
                                "Omega >= eta1 and Phi >= eta2), at least --min-gap frames apart, and save the map:\n"
                                "one node per scene, each mapping frame assigned to a node.\n\n"
                                "INPUT: a video file, a folder of images, a COLD sequence folder or several image\n"
                                "paths. Output: the binary map file MAP (and JSON with --json); a progress bar and\n"
                                "a summary (frames read and skipped, nodes, bytes written, frames/s) on stderr.",
                    example="hct map cold/seq1_cloudy1 -o seq1.hctmap --mask auto --stride 2 --json seq1.json")
    p.add_argument("input", nargs="+", metavar="INPUT", help="video, image folder, COLD sequence, ROS bag / MCAP file, or image paths")
    p.add_argument("-o", "--output", required=True, metavar="MAP", help="map file to write")
    p.add_argument("--extend", metavar="OLD", default=None,
                   help="grow the map OLD (binary or JSON) with this run as a new session: its nodes stay as "
                        "they are, frames at its places attach to them, frames elsewhere make new nodes; the "
                        "run is encoded with OLD's settings. -o may name OLD itself (replaced atomically)")
    code_options(p)
    feature_options(p, mask_help_extra="; 'auto' uses a sample of the frames")
    # With --extend the map's settings apply: tell options given from defaults (None here,
    # the usual defaults in run_map).
    p.set_defaults(code_default=p.get_default("code"), code=None, strength=None, layers=None)
    g = p.add_argument_group("scene change detection")
    g.add_argument("--eta1", type=unit_float, default=0.75, help="threshold on Omega (default 0.75)")
    g.add_argument("--eta2", type=unit_float, default=0.25, help="threshold on Phi (default 0.25)")
    g.add_argument("--min-gap", type=nonneg_int, default=None, metavar="N",
                   help="at least N frames between two scene changes (default: the library's)")
    g.add_argument("--criterion", choices=("paper", "distance"), default=None,
                   help="scene change rule: 'distance' (similarity to the current node below "
                        "--min-similarity; the default) or 'paper' (Eq. 10 between consecutive frames, "
                        "which never fired on the measured runs: see docs/results.md)")
    g.add_argument("--min-similarity", type=unit_float, default=None, metavar="S",
                   help="for --criterion distance: start a node when the similarity to the current "
                        "node drops below S (default: the library's)")
    g.add_argument("--image-size", type=size_arg, default=None, metavar="WxH",
                   help="resize every frame to W x H pixels before detection (default: as they come)")
    g = p.add_argument_group("loop closure")
    g.add_argument("--no-loop-closure", dest="loop_closure", action="store_false",
                   help="never put a frame back onto an earlier node (the paper's chain of nodes); by default a "
                        "run of frames that retraces an earlier stretch goes back onto its nodes")
    input_options(p)
    p.add_argument("--json", metavar="MAP.json", default=None, help="also write the map as JSON")
    p.set_defaults(func=run_map)


def _load_base(path: str):
    from ..topomap import Map

    with open(path, "rb") as fh:
        head = fh.read(64)
    return Map.load_json(path) if head.lstrip()[:1] == b"{" else Map.load(path)


def _check_outputs(args) -> None:
    if args.json and check_output(args.json) == check_output(args.output):
        raise CLIError(f"-o and --json name the same file ({args.output}); give the JSON its own name")
    out = check_output(args.output)
    if not args.extend:
        return
    base = os.path.realpath(args.extend)
    if args.json and check_output(args.json) == base:
        raise CLIError(f"--json {args.json} is the map to extend; give the JSON its own name")
    # Replacing the map being extended is allowed when -o names it; not through a link
    # or another path to the same file, which is too easy to do by mistake.
    if out == base and os.path.abspath(args.output) != os.path.abspath(args.extend):
        raise CLIError(f"-o {args.output} leads to the map to extend ({args.extend}) by another path; "
                       f"name it as -o {args.extend} to replace it in place")


def run_map(args) -> int:
    from ..mapping import reentries
    from ..topomap import build_map

    _check_outputs(args)
    base = _load_base(args.extend) if args.extend else None
    if args.code is None:
        args.code = base.settings.code if base is not None else args.code_default
    source = source_of(args.input)
    mask = args.mask if base is not None else mask_choice(args)
    if isinstance(mask, str):
        mask = resolve_mask(mask, ring_sample(source, args), "the input frames")
        say(args, f"hct map: ring mask centre ({mask.center[0]:.1f}, {mask.center[1]:.1f}), "
                   f"radii {mask.inner:.1f}..{mask.outer:.1f} px")
    seq = open_input(source, args)
    kw = {
        **settings_kw(args), "mask": mask, "image_size": args.image_size,
        "criterion": args.criterion, "eta1": args.eta1, "eta2": args.eta2,
        "min_similarity": args.min_similarity, "min_gap": args.min_gap,
        "loop_closure": args.loop_closure, "extend": base,
    }
    # Options not given keep the library's defaults.
    kw = {k: v for k, v in kw.items() if v is not None}
    t0 = time.perf_counter()
    if base is not None:  # only what was given is checked against the map's settings
        kw = {k: v for k, v in kw.items() if k not in ("code", "detector") or getattr(args, k, None) is not None}
        if args.code == base.settings.code:
            kw.pop("code", None)
    m = build_map(seq, progress=show_progress(args), **kw)
    elapsed = time.perf_counter() - t0
    written = m.save(args.output)
    extra = f" (JSON: {m.save_json(args.json)} bytes to {args.json})" if args.json else ""
    rate = f"{m.frames_read / elapsed:.1f} frames/s" if elapsed > 0 else "instant"
    detail = f" ({written.map} for the nodes)" if written.frames else ""
    closed = [f for f in reentries(m) if base is None or f >= len(base.frames)]
    loops = m.loop_edges[len(base.loop_edges):] if base is not None else m.loop_edges
    say(args, f"hct map: {len(closed)} loop closure{'s' if len(closed) != 1 else ''} (the run went back onto an "
               f"earlier node), {len(loops)} loop-closure edge{'s' if len(loops) != 1 else ''}"
               + ("" if args.loop_closure else " (--no-loop-closure)"))
    if base is not None:
        new = m.frames[len(base.frames):]
        on_old = sum(1 for a in m.assignment[len(base.frames):] if a < len(base.nodes))
        say(args, f"hct map: extended {args.extend} ({len(base.nodes)} nodes) with session {new[0].session}: "
                   f"{len(m.nodes) - len(base.nodes)} new nodes, {on_old} of {len(new)} frames on old nodes")
    say(args, f"hct map: {m.frames_read} frames read, {m.frames_skipped} skipped, {len(m.nodes)} nodes, "
               f"{written.total} bytes{detail} written to {args.output}{extra}, {rate}")
    return 0
