"""``hct archive SOURCE... -o DIR`` and ``hct search DIR QUERY... -k K``: Parquet archives
of codes (hct.dask), locally or on a Dask cluster (``--scheduler``)."""

from __future__ import annotations

import json
import os
import sys
from contextlib import contextmanager

from . import CLIError

__all__ = ["add_archive", "add_search", "run_archive", "run_search"]

_NEEDS = "Needs the extra: pip install 'hull-census[dask]'."


def _scheduler_option(p):
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on this Dask scheduler, e.g. tcp://127.0.0.1:8786 (started with 'dask scheduler' "
                        "and 'dask worker tcp://127.0.0.1:8786'; the sources and DIR must be at the same paths "
                        "on every worker); default: here, one partition after the other")


def add_archive(sub, common, fmt):
    from .commands import _add, _code_options, _feature_options, _input_options, positive_int, size_arg

    p = _add(sub, "archive", common, fmt,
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
                         "progress bar and a summary on stderr. " + _NEEDS,
             example="hct archive run1/ run2.mp4 -o archive/ --partition-frames 500\n"
                     "hct archive cold/seq1_cloudy1 -o archive/ --scheduler tcp://127.0.0.1:8786\n"
                     "hct archive corridor/ -o grid-archive/ --code grid --stride 2")
    p.add_argument("sources", nargs="+", metavar="SOURCE",
                   help="video, image folder, COLD sequence, ROS bag / MCAP file")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="archive folder (created)")
    p.add_argument("--partition-frames", type=positive_int, default=None, metavar="N",
                   help="frames per partition (default 1000)")
    _scheduler_option(p)
    _code_options(p)
    _feature_options(p, mask_help_extra="; 'auto' uses frames of the first SOURCE")
    p.add_argument("--image-size", type=size_arg, default=None, metavar="WxH",
                   help="resize every frame to W x H pixels before encoding (default: as they come)")
    _input_options(p)
    p.set_defaults(func=run_archive)


def add_search(sub, common, fmt):
    from .commands import _add, nonneg_int

    p = _add(sub, "search", common, fmt,
             help="find the frames of an archive most similar to query images",
             description="Encode each QUERY image with the archive's settings and list its K nearest\n"
                         "frames in the archive DIR (exact: every code is compared, by rotation-minimised\n"
                         "Hamming distance; ties by archive order). Output (stdout): per query a table of\n"
                         "rank, distance, source, frame, timestamp and label; with --json FILE ('-' for\n"
                         "stdout) also the hits as JSON (id, distance, source, frame, timestamp, pose,\n"
                         "label, path). " + _NEEDS,
             example="hct search archive/ query1.jpg query2.jpg -k 5\n"
                     "hct search archive/ query.jpg -k 10 --json hits.json --scheduler tcp://127.0.0.1:8786")
    p.add_argument("archive", metavar="DIR", help="archive folder written by 'hct archive'")
    p.add_argument("queries", nargs="+", metavar="QUERY", help="query image files")
    p.add_argument("-k", type=nonneg_int, default=5, metavar="K", help="hits per query (default 5)")
    _scheduler_option(p)
    p.add_argument("--json", default=None, metavar="FILE", help="also write the hits as JSON ('-': stdout)")
    p.set_defaults(func=run_search)


@contextmanager
def _client(address: str | None):
    if address is None:
        yield None
        return
    from distributed import Client

    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise CLIError(f"--scheduler {address}: cannot reach the Dask scheduler ({' '.join(str(exc).split())})") from None
    try:
        yield client
    finally:
        client.close()


def _read_options(args) -> dict:
    kw = {"stride": args.stride, "start": args.start, "stop": args.stop}
    for opt, name in (("camera", "camera"), ("topic", "topic"), ("odom", "odometry")):
        if getattr(args, opt, None) is not None:
            kw[name] = getattr(args, opt)
    return kw


def run_archive(args) -> int:
    from ..pipeline import Settings
    from .commands import _progress, _resolve_mask, _ring_sample, _say, _settings_kw

    kw = _settings_kw(args)
    for s in args.sources:
        if not os.path.exists(s):
            raise FileNotFoundError(f"{s}: no such file or folder")
    mask = args.mask
    if isinstance(mask, str):
        # --mask auto: the polar kind's ring is estimated by encode_archive (the same way);
        # the hull kind's here, as 'hct map' does.
        mask = None if args.code == "polar" else _resolve_mask(mask, _ring_sample(args.sources[0], args),
                                                                 f"the frames of {args.sources[0]}")
    settings = Settings(**{k: v for k, v in {**kw, "mask": mask, "image_size": args.image_size}.items()
                           if v is not None})
    import hct.dask

    extra = {} if args.partition_frames is None else {"partition_frames": args.partition_frames}
    with _client(args.scheduler) as client:
        summary = hct.dask.encode_archive(args.sources, args.output, settings=settings, client=client,
                                          progress=_progress(args), **extra, **_read_options(args))
    rate = summary.frames_written / summary.seconds if summary.written and summary.seconds > 0 else None
    _say(args, f"hct archive: {summary}" + (f", {rate:.1f} frames/s" if rate else ""))
    return 0


def _hit_record(h) -> dict:
    return {"id": h.id, "distance": h.distance, "source": h.source, "frame": h.frame, "timestamp": h.timestamp,
            "pose": None if h.pose is None else list(h.pose), "label": h.label, "path": h.path}


def _table(query: str, hits) -> str:
    lines = [f"query {query}"]
    rows = [("rank", "distance", "source", "frame", "timestamp", "label")]
    for rank, h in enumerate(hits):
        ts = "" if h.timestamp is None else f"{h.timestamp:.3f}"
        rows.append((str(rank + 1), str(h.distance), h.source, str(h.frame), ts, h.label or ""))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        lines.append("  " + "  ".join(v.rjust(w) if i in (0, 1, 3) else v.ljust(w)
                                      for i, (v, w) in enumerate(zip(r, widths))).rstrip())
    if not hits:
        lines.append("  (no hits: the archive is empty or -k is 0)")
    return "\n".join(lines) + "\n"


def run_search(args) -> int:
    from .commands import _check_output, _read_image, _say, _write_text_output

    if args.json not in (None, "-"):
        _check_output(args.json)
    import hct.dask
    from ..pipeline import encode_frames

    manifest = hct.dask.load_manifest(args.archive)
    images = [_read_image(q) for q in args.queries]
    codes = [fc.code for fc in encode_frames(images, manifest.settings)]
    if len(codes) != len(images):
        raise CLIError("a query image could not be encoded")
    with _client(args.scheduler) as client:
        result = hct.dask.search(args.archive, codes, args.k, client=client)
    records = []
    for q, path in enumerate(args.queries):
        hits = result.hits(q)
        if args.json != "-":  # JSON on stdout alone, so that it can be piped
            _write_text_output(None, _table(path, hits))
        records.append({"query": path, "hits": [_hit_record(h) for h in hits]})
    if args.json is not None:
        n = _write_text_output(args.json, json.dumps(records, indent=1) + "\n")
        if args.json != "-":
            _say(args, f"hct search: {n} bytes of JSON written to {args.json}")
    return 0
