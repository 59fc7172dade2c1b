"""``hct export MAP -o map.graphml``: the map as a graph file for other tools."""

from __future__ import annotations

import os

from .common import check_new_output, default_output, force_option, load_map, say, verb_parser

__all__ = ["add_export", "run_export"]


def add_export(sub, common, fmt):
    p = verb_parser(sub, "export", common, fmt,
                    help="write a map as a graph (GraphML or node-link JSON)",
                    description="Write MAP as an undirected graph: one node per map node (label, frame,\n"
                                "timestamp, x, y, yaw, code_hex, bits), one edge per pair of nodes the mapping\n"
                                "run moved between (transitions, and distance in metres when both nodes have\n"
                                "poses). GraphML (.graphml) or networkx node-link JSON (.json, edges under\n"
                                "\"links\"). The write is atomic. Needs networkx: pip install 'hull-census[graph]'.",
                    example="hct export run1.hctmap                 # -> run1.graphml\nhct export run1.hctmap -o run1.json --force")
    p.add_argument("map", metavar="MAP", help="map file written by 'hct map'")
    p.add_argument("-o", "--output", default=None, metavar="FILE",
                   help="file to write, .graphml or .json (default: <MAP's name>.graphml here, or .json with "
                        "--format json)")
    force_option(p)
    p.add_argument("--format", choices=("graphml", "json"), default=None,
                   help="output format (default: from the -o suffix)")
    p.set_defaults(func=run_export)


def run_export(args) -> int:
    from ..graph import export, format_for
    if args.output is None:
        args.output = default_output(args.map, "." + (args.format or "graphml"))
    fmt = format_for(args.output, args.format)  # a bad suffix fails before any reading
    check_new_output(args.output, force=args.force)
    if not os.path.exists(args.map):
        raise FileNotFoundError(f"{args.map}: no such map file")
    m = load_map(args.map)
    n = export(m, args.output, fmt=fmt)
    say(args, f"hct export: {len(m.nodes)} nodes as {fmt}, {n} bytes written to {args.output}")
    return 0
