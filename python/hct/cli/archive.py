"""``hct archive SOURCE... -o DIR``: encode sequences into a Parquet archive of codes
(hct.dask), locally or on a Dask cluster (``--scheduler``)."""

from __future__ import annotations

import dataclasses
import os

from .common import (
    NEEDS_DASK,
    choose_code,
    code_options,
    dask_client,
    feature_options,
    first_frames,
    input_options,
    mask_choice,
    positive_int,
    resolve_mask,
    ring_sample,
    say,
    scheduler_option,
    settings_kw,
    show_progress,
    size_arg,
    verb_parser,
)

__all__ = ["add_archive", "run_archive"]


def add_archive(sub, common, fmt):
    p = verb_parser(sub, "archive", common, fmt,
                    help="encode sequences into a Parquet archive of codes (resumable, Dask)",
                    description="Encode every frame of each SOURCE into the archive folder DIR: a Parquet dataset\n"
                                "with one row per frame (code bytes, source, frame index, timestamp, pose, label,\n"
                                "image path) and a manifest (_hct_manifest.json) with the settings and the\n"
                                "partition plan. The work is cut into partitions of --partition-frames frames of\n"
                                "one source, each written atomically as one file named by source and range, so a\n"
                                "killed run re-run with the same arguments writes only what is missing; other\n"
                                "settings into the same DIR are refused. The polar ring (--mask auto) is estimated\n"
                                "once, from frames spread over the first SOURCE.\n\n"
                                "SOURCE: a video, image folder, COLD sequence folder or ROS bag / MCAP file (each\n"
                                "one source; give a folder rather than its images). Output: the folder DIR, a\n"
                                "progress bar and a summary on stderr. " + NEEDS_DASK,
                    example="hct archive run1/ run2.mp4 -o archive/ --partition-frames 500\n"
                            "hct archive cold/seq1_cloudy1 -o archive/ --scheduler tcp://127.0.0.1:8786\n"
                            "hct archive corridor/ -o grid-archive/ --code grid --stride 2")
    p.add_argument("sources", nargs="+", metavar="SOURCE",
                   help="video, image folder, COLD sequence, ROS bag / MCAP file")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="archive folder (created)")
    p.add_argument("--partition-frames", type=positive_int, default=None, metavar="N",
                   help="frames per partition (default 1000)")
    scheduler_option(p)
    code_options(p)
    feature_options(p, mask_help_extra="; 'auto' uses frames of the first SOURCE")
    p.add_argument("--image-size", type=size_arg, default=None, metavar="WxH",
                   help="resize every frame to W x H pixels before encoding (default: as they come)")
    input_options(p)
    p.set_defaults(func=run_archive)


def _read_options(args) -> dict:
    kw = {"stride": args.stride, "start": args.start, "stop": args.stop}
    for opt, name in (("camera", "camera"), ("topic", "topic"), ("odom", "odometry")):
        if getattr(args, opt, None) is not None:
            kw[name] = getattr(args, opt)
    return kw


def run_archive(args) -> int:
    from ..pipeline import Settings

    for s in args.sources:
        if not os.path.exists(s):
            raise FileNotFoundError(f"{s}: no such file or folder")
    auto = choose_code(args, first_frames(args.sources[0], args), "archive") if args.code == "auto" else None
    kw = settings_kw(args)
    choice = mask_choice(args)
    if auto is not None and auto.mask is not None and args.mask in (None, "auto"):
        mask = auto.mask  # the ring the choice found, as encode_archive(code="auto") would use
    elif choice == "auto" and args.code == "polar":
        mask = None  # encode_archive estimates the polar ring itself, the same way
    else:
        mask = resolve_mask(choice, lambda: ring_sample(args.sources[0], args, n=24 if choice == "auto" else 1),
                            f"the frames of {args.sources[0]}", kind=args.code)
    settings = Settings(**{k: v for k, v in {**kw, "mask": mask, "image_size": args.image_size}.items()
                           if v is not None})
    if auto is not None:
        settings = dataclasses.replace(settings, chosen=auto.reason)
    import hct.dask

    extra = {} if args.partition_frames is None else {"partition_frames": args.partition_frames}
    with dask_client(args.scheduler) as client:
        summary = hct.dask.encode_archive(args.sources, args.output, settings=settings, client=client,
                                          progress=show_progress(args), **extra, **_read_options(args))
    rate = summary.frames_written / summary.seconds if summary.written and summary.seconds > 0 else None
    say(args, f"hct archive: {summary}" + (f", {rate:.1f} frames/s" if rate else ""))
    return 0
