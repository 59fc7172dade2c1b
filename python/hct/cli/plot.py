"""``hct plot MAP [RESULTS] -o PNG``: plot a map and localisation results."""

from __future__ import annotations

import os

from .common import check_output, input_options, load_map, open_input, say, show_progress, source_of, verb_parser


def add_plot(sub, common, fmt):
    p = verb_parser(sub, "plot", common, fmt,
                    help="plot a map (and localisation results) (paper Fig. 3/5)",
                    description="Plot MAP: with odometry poses, the mapping path coloured by assigned node with\n"
                                "the nodes as big dots (paper Fig. 3a/5), and, given RESULTS (the CSV/JSON of\n"
                                "'hct localize'), a second panel with the test path coloured by recognised node,\n"
                                "wrong labels crossed out. Without poses, a timeline of node assignments per\n"
                                "frame, with the true labels as a band when known. With --matrix INPUT (the run\n"
                                "that RESULTS localised), the query-by-map distance matrix with the matched path\n"
                                "instead (as in SeqSLAM's figures). Output: the file given with -o, in the format\n"
                                "its name asks for (.png, .svg, .pdf, .jpg; PNG for any other name).",
                    example="hct plot seq1.hctmap seq2.csv -o map.png")
    p.add_argument("map", metavar="MAP", help="map file written by 'hct map'")
    p.add_argument("results", nargs="?", default=None, metavar="RESULTS",
                   help="results of 'hct localize' (CSV or JSON)")
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="image file to write: .png, .svg, .pdf or .jpg (PNG for any other name)")
    p.add_argument("--title", default=None, help="figure title (default: none)")
    p.add_argument("--matrix", nargs="+", default=None, metavar="INPUT",
                   help="draw the distance matrix of this query run (as given to 'hct localize') against the map (default: none, the map drawing)")
    input_options(p)
    p.set_defaults(func=run_plot)


def run_plot(args) -> int:
    from ..plot import plot_map
    from .results import read_results

    check_output(args.output)
    if not os.path.exists(args.map):
        raise FileNotFoundError(f"{args.map}: no such map file")
    m = load_map(args.map)
    results = read_results(args.results) if args.results else None
    if results:
        _check_results_fit(results, m, args)
    if args.matrix:
        from ..matrixplot import plot_matrix
        from ..pipeline import encode_frames

        if results is None:
            raise ValueError("--matrix needs RESULTS (the output of 'hct localize' on that input)")
        seq = open_input(source_of(args.matrix), args)
        codes = list(encode_frames(seq, m.settings, progress=show_progress(args)))
        plot_matrix(m, results, codes, args.output, title=args.title)
    else:
        plot_map(m, results, args.output, title=args.title)
    say(args, f"hct plot: {os.path.getsize(args.output)} bytes written to {args.output}")
    return 0


def _check_results_fit(results, m, args) -> None:
    """Refuse results that name nodes or mapping frames the map does not have: they
    were localised against another map, and drawing them would clip them silently."""
    nodes = max((r["node"] for r in results if r.get("node") is not None), default=-1)
    # a map without its frames has nothing to check the mapping frames against
    frames = max((r["map_frame"] for r in results if r.get("map_frame") is not None), default=-1) if m.frames else -1
    if nodes >= len(m.nodes):
        what = f"node {nodes}, and the map has {len(m.nodes)} nodes"
    elif frames >= len(m.frames):
        what = f"mapping frame {frames}, and the map keeps {len(m.frames)} frames"
    else:
        return
    raise ValueError(f"{args.results}: the results name {what}: they were localised against another map "
                     f"than {args.map}")
