"""``hct map INPUT... -o MAP``: build a topological map from a sequence."""

from __future__ import annotations

import dataclasses
import os
import time
import warnings

from ..scene import DEFAULT_MIN_GAP, DEFAULT_MIN_SIMILARITY
from .common import (
    CLIError,
    check_new_output,
    check_output,
    choose_code,
    code_options,
    default_output,
    feature_options,
    first_frames,
    force_option,
    input_options,
    load_map,
    mask_choice,
    nonneg_int,
    plural,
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
                                "INPUT: a video file, a folder of images, a COLD sequence folder, a ROS bag / MCAP\n"
                                "file or image paths; several INPUTs are read in order as one run (frame indices\n"
                                "run on from one input to the next), or with --sessions each as its own session\n"
                                "(the first is mapped, each next one grows the map as --extend does). Output: the binary map file MAP (default\n"
                                "<first INPUT's name>.hctmap; an existing file only with --force) and JSON with\n"
                                "--json; a progress bar and a summary (frames read and skipped, nodes, bytes\n"
                                "written, frames/s) on stderr. A warning names the threshold to change when the\n"
                                "map has one node from many frames, or a node as often as --min-gap allows.",
                    example="hct map pepper/tmap/Edge_01 -o edge.hctmap    # the code kind chosen from the frames\n"
                            "hct map cold/seq1_cloudy1 -o seq1.hctmap --code polar --stride 2 --json seq1.json\n"
                            "hct map pepper/tmap/Edge_01 pepper/tmap/Edge_12 --code grid   # -> Edge_01.hctmap\n"
                            "hct map monday.mp4 tuesday.mp4 --sessions -o week.hctmap    # two sessions, one map")
    p.add_argument("input", nargs="+", metavar="INPUT", help="video, image folder, COLD sequence, ROS bag / MCAP file, or image paths")
    p.add_argument("-o", "--output", default=None, metavar="MAP",
                   help="map file to write (default: <name of the first INPUT>.hctmap here)")
    force_option(p)
    p.add_argument("--extend", metavar="OLD", default=None,
                   help="grow the map OLD (binary or JSON) with this run as a new session: its nodes stay as "
                        "they are, frames at its places attach to them, frames elsewhere make new nodes; the "
                        "run is encoded with OLD's settings. -o OLD replaces it in place (atomically); the "
                        "default output never does")
    p.add_argument("--sessions", action="store_true",
                   help="each INPUT (a folder, video or bag) is its own session: the first makes the map (or "
                        "extends OLD), each next one extends the result; default: all INPUTs are one run")
    code_options(p)
    feature_options(p, mask_help_extra="; 'auto' uses a sample of the frames")
    # With --extend the map's settings apply: tell options given from defaults (None here,
    # the usual defaults in run_map).
    p.set_defaults(code_default=p.get_default("code"), code=None, strength=None, layers=None)
    g = p.add_argument_group("scene change detection")
    g.add_argument("--eta1", type=unit_float, default=0.75, help="threshold on Omega (default 0.75)")
    g.add_argument("--eta2", type=unit_float, default=0.25, help="threshold on Phi (default 0.25)")
    g.add_argument("--min-gap", type=nonneg_int, default=None, metavar="N",
                   help=f"at least N frames between two scene changes (default {DEFAULT_MIN_GAP})")
    g.add_argument("--criterion", choices=("paper", "distance"), default=None,
                   help="scene change rule: 'distance' (similarity to the current node below "
                        "--min-similarity; the default) or 'paper' (Eq. 10 between consecutive frames, "
                        "which never fired on the measured runs: see docs/results.md)")
    g.add_argument("--min-similarity", type=unit_float, default=None, metavar="S",
                   help="for --criterion distance: start a node when the similarity to the current "
                        "node drops below S (default: the code kind's, " + ", ".join(
                        f"{v} {k}" for k, v in DEFAULT_MIN_SIMILARITY.items()) + ")")
    g.add_argument("--image-size", type=size_arg, default=None, metavar="WxH",
                   help="resize every frame to W x H pixels before detection (default: as they come)")
    g = p.add_argument_group("loop closure")
    g.add_argument("--no-loop-closure", dest="loop_closure", action="store_false",
                   help="never put a frame back onto an earlier node (the paper's chain of nodes); by default a "
                        "run of frames that retraces an earlier stretch goes back onto its nodes")
    input_options(p)
    p.add_argument("--json", metavar="MAP.json", default=None, help="also write the map as JSON (default: no JSON)")
    p.set_defaults(func=run_map)


#: Fewer frames than this make no suspicious node count: short runs may be one place.
SUSPICIOUS_FROM = 20


def suspicious_node_count(m) -> str | None:
    """A warning when the map has one node for many frames, or a node as often as
    --min-gap allows (about one per frame with --min-gap 1), naming the threshold."""
    det, n, frames = m.detection, len(m.nodes), m.frames_read
    if frames < SUSPICIOUS_FROM:
        return None
    gap = max(int(det.get("min_gap") or 1), 1)
    if det.get("criterion") == "paper":
        knob, value, more, fewer = "--eta1/--eta2", f"{det.get('eta1')}/{det.get('eta2')}", "lower", "raise"
    else:
        knob, value, more, fewer = "--min-similarity", det.get("min_similarity"), "raise", "lower"
    if n == 1:
        return (f"1 node from {frames} frames: no frame's code was far enough from the first to start a node "
                f"at {knob} {value}; {more} {knob} for more nodes (for the census kinds, unrelated frames "
                "can be more than 0.8 similar)")
    if n * gap >= 0.9 * frames:
        return (f"{n} nodes from {frames} frames, a new node as often as --min-gap {gap} allows: nearly every "
                f"frame fired the scene-change rule at {knob} {value}; {fewer} {knob} (or raise --min-gap) for fewer nodes")
    return None


def _check_outputs(args, named: bool) -> None:
    """Output checks before any work. ``named``: -o was given (not the default name)."""
    if args.json and check_output(args.json) == check_output(args.output):
        raise CLIError(f"-o and --json name the same file ({args.output}); give the JSON its own name")
    base = os.path.realpath(args.extend) if args.extend else None
    out = check_output(args.output)
    if base is not None:
        if args.json and check_output(args.json) == base:
            raise CLIError(f"--json {args.json} is the map to extend; give the JSON its own name")
        # Replacing the map being extended is allowed when -o names it; not by the default
        # name or through a link to it, which is too easy to do by mistake.
        if out == base and not named:
            raise CLIError(f"the default output {args.output} is the map to extend; give -o {args.extend} to "
                           f"replace it in place, or another name")
        if out == base and os.path.abspath(args.output) != os.path.abspath(args.extend):
            raise CLIError(f"-o {args.output} leads to the map to extend ({args.extend}) by another path; "
                           f"name it as -o {args.extend} to replace it in place")
    for path in (args.output, args.json):
        if path and not (base is not None and check_output(path) == base):
            check_new_output(path, force=args.force)


def _settings(args, source):
    """The Settings of a new map: the code kind (chosen from the first frames with
    ``--code auto``), its options and the ring."""
    from ..pipeline import Settings

    auto = choose_code(args, first_frames(source, args), "map") if args.code == "auto" else None
    if auto is not None and auto.mask is not None and args.mask in (None, "auto"):
        mask = auto.mask  # the ring the choice found, as build_map(code="auto") would use
    else:
        choice = mask_choice(args)
        mask = resolve_mask(choice, lambda: ring_sample(source, args, n=24 if choice == "auto" else 1),
                            "the input frames", kind=args.code)
        if isinstance(choice, str) and mask is not None:
            say(args, f"hct map: ring mask centre ({mask.center[0]:.1f}, {mask.center[1]:.1f}), "
                       f"radii {mask.inner:.1f}..{mask.outer:.1f} px")
    fields = {**settings_kw(args), "mask": mask, "image_size": args.image_size}
    settings = Settings(**{k: v for k, v in fields.items() if v is not None})
    if auto is not None:
        settings = dataclasses.replace(settings, chosen=auto.reason)
    return settings


def _given_settings(args, base) -> dict:
    """With --extend: the settings options that were given, for build_map to check
    against the map's (the map's own apply)."""
    given = {k: v for k, v in settings_kw(args).items() if v is not None}
    if not args.code_given or args.code == base.settings.code:
        given.pop("code", None)
    if args.detector is None:
        given.pop("detector", None)
    if args.mask is not None:
        given["mask"] = resolve_mask(args.mask, lambda: ring_sample(source_of(args.input), args), "the input frames",
                                     kind=base.settings.code)
    if args.image_size is not None:
        given["image_size"] = args.image_size
    return given


def run_map(args) -> int:
    from ..mapping import reentries
    from ..topomap import build_map

    named = args.output is not None
    if not named:
        args.output = default_output(args.input[0], ".hctmap")
    _check_outputs(args, named)
    base = load_map(args.extend) if args.extend else None
    # --code auto with --extend: the map's kind is the one that fits.
    args.code_given = args.code is not None and not (base is not None and args.code == "auto")
    if args.code is None or not args.code_given:
        args.code = base.settings.code if base is not None else args.code_default
    if args.sessions:
        _check_sessions(args)
    source = source_of(args.input[:1] if args.sessions else args.input)
    kw = {"criterion": args.criterion, "eta1": args.eta1, "eta2": args.eta2,
          "min_similarity": args.min_similarity, "min_gap": args.min_gap, "loop_closure": args.loop_closure}
    # Options not given keep the library's defaults.
    kw = {k: v for k, v in kw.items() if v is not None}
    if base is not None:
        kw.update(_given_settings(args, base), extend=base)
    else:
        kw["settings"] = _settings(args, source)
    t0 = time.perf_counter()
    if args.sessions:
        m = _build_sessions(args, base, kw)
    else:
        m = build_map(open_input(source, args), progress=show_progress(args), **kw)
    elapsed = time.perf_counter() - t0
    written = m.save(args.output)
    extra = f" (JSON: {m.save_json(args.json)} bytes to {args.json})" if args.json else ""
    # this run's frames: an extended map's counts include the sessions before it
    read = m.frames_read - (base.frames_read if base is not None else 0)
    skipped = m.frames_skipped - (base.frames_skipped if base is not None else 0)
    rate = f"{read / elapsed:.1f} frames/s" if elapsed > 0 else "instant"
    detail = f" ({written.map} for the nodes)" if written.frames else ""
    advice = suspicious_node_count(m)
    if advice:
        warnings.warn(advice, stacklevel=1)
    closed = [f for f in reentries(m) if base is None or f >= len(base.frames)]
    loops = m.loop_edges[len(base.loop_edges):] if base is not None else m.loop_edges
    say(args, f"hct map: {plural(len(closed), 'loop closure')} (the run went back onto an earlier node), "
               f"{plural(len(loops), 'loop-closure edge')}" + ("" if args.loop_closure else " (--no-loop-closure)"))
    if base is not None and not args.sessions:
        _say_grown(args, args.extend, base, m)
    say(args, f"hct map: {read} frames read, {skipped} skipped, {plural(len(m.nodes), 'node')}, "
               f"{written.total} bytes{detail} written to {args.output}{extra}, {rate}")
    return 0


def _say_grown(args, name: str, base, m) -> None:
    new = m.frames[len(base.frames):]
    on_old = sum(1 for a in m.assignment[len(base.frames):] if a < len(base.nodes))
    session = new[0].session if new else "(no frames)"
    say(args, f"hct map: extended {name} ({plural(len(base.nodes), 'node')}) with session "
               f"{session}: {plural(len(m.nodes) - len(base.nodes), 'new node')}, {on_old} of "
               f"{len(new)} frames on old nodes")


def _check_sessions(args) -> None:
    from .inputs import is_image_file

    if len(args.input) < 2 and args.extend is None:
        raise CLIError("--sessions needs two or more INPUTs (or --extend OLD): one INPUT is one session")
    images = [i for i in args.input if is_image_file(i)]
    if images:
        raise CLIError(f"--sessions: {images[0]} is an image file; each session must be a folder, video or bag")
    if args.start is not None or args.stop is not None:
        raise CLIError("--sessions with --start/--stop is refused: they select frames of one input")


def _build_sessions(args, base, kw):
    """The first INPUT makes the map (or extends OLD), each next one extends the result
    with the options given; the settings are the first map's."""
    from ..topomap import build_map

    m = base
    for i, inp in enumerate(args.input):
        seq = open_input(inp, args)
        if m is None:
            m = build_map(seq, progress=show_progress(args), **kw)
            say(args, f"hct map: session 1 ({inp}): {plural(len(m.nodes), 'node')} from "
                       f"{plural(len(m.frames), 'frame')}")
            continue
        grown = build_map(seq, progress=show_progress(args), extend=m,
                          **{k: v for k, v in kw.items() if k not in ("settings", "extend")})
        _say_grown(args, args.extend if (i == 0 and base is not None) else "the map", m, grown)
        m = grown
    return m
