"""``hct search DIR QUERY... -k K``: the frames of a Parquet archive of codes nearest to
query images (hct.dask), locally or on a Dask cluster (``--scheduler``)."""

from __future__ import annotations


from .._json import dumps as strict_dumps
from .common import (
    NEEDS_DASK,
    CLIError,
    check_output,
    dask_client,
    nonneg_int,
    read_image,
    say,
    scheduler_option,
    verb_parser,
    write_text_output,
)

__all__ = ["add_search", "run_search"]


def add_search(sub, common, fmt):
    p = verb_parser(sub, "search", common, fmt,
                    help="find the frames of an archive most similar to query images",
                    description="Encode each QUERY image with the archive's settings and list its K nearest\n"
                                "frames in the archive DIR (exact: every code is compared, by rotation-minimised\n"
                                "Hamming distance; ties by archive order). Output (stdout): per query a table of\n"
                                "rank, distance, source, frame, timestamp and label; with --json FILE ('-' for\n"
                                "stdout) also the hits as JSON (id, distance, source, frame, timestamp, pose,\n"
                                "label, path). " + NEEDS_DASK,
                    example="hct search archive/ query1.jpg query2.jpg -k 5\n"
                            "hct search archive/ query.jpg -k 10 --json hits.json --scheduler tcp://127.0.0.1:8786")
    p.add_argument("archive", metavar="DIR", help="archive folder written by 'hct archive'")
    p.add_argument("queries", nargs="+", metavar="QUERY", help="query image files")
    p.add_argument("-k", type=nonneg_int, default=5, metavar="K", help="hits per query (default 5)")
    scheduler_option(p)
    p.add_argument("--json", default=None, metavar="FILE", help="also write the hits as JSON ('-': stdout; default: no JSON)")
    p.set_defaults(func=run_search)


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

    if args.json not in (None, "-"):
        check_output(args.json)
    import hct.dask
    from ..pipeline import encode_frames

    manifest = hct.dask.load_manifest(args.archive)
    images = [read_image(q) for q in args.queries]
    codes = [fc.code for fc in encode_frames(images, manifest.settings)]
    if len(codes) != len(images):
        raise CLIError("a query image could not be encoded")
    with dask_client(args.scheduler) as client:
        result = hct.dask.search(args.archive, codes, args.k, client=client)
    records = []
    for q, path in enumerate(args.queries):
        hits = result.hits(q)
        if args.json != "-":  # JSON on stdout alone, so that it can be piped
            write_text_output(None, _table(path, hits))
        records.append({"query": path, "hits": [_hit_record(h) for h in hits]})
    if args.json is not None:
        n = write_text_output(args.json, strict_dumps(records, indent=1) + "\n")
        if args.json != "-":
            say(args, f"hct search: {n} bytes of JSON written to {args.json}")
    return 0
