"""Map and result plots in the style of the paper's Fig. 3 and Fig. 5 (matplotlib, Agg).

:func:`plot_map` draws a topological map:

- when the mapping frames have odometry poses, the path of the mapping run coloured
  by the node each frame was assigned to, with the nodes as big numbered dots
  (Fig. 3a / Fig. 5); with localisation results, a second panel with the test run's
  poses coloured by the recognised node, wrong labels crossed out (Fig. 3b-d);
- without poses, a timeline (frame index against node) coloured the same way, with
  the true labels as a band underneath when they are known.

:func:`plot_similarity_distributions` draws histograms of similarity values (e.g.
same place against different places).

Figures are made with :class:`matplotlib.figure.Figure` directly (Agg rendering, no
pyplot state), so plotting works headless and in threads.

Examples
--------
>>> import hct.plot                                             # doctest: +SKIP
>>> m = hct.Map.load("seq1.hctmap")                             # doctest: +SKIP
>>> hct.plot.plot_map(m, "seq2.csv", "map.png")                 # doctest: +SKIP
'map.png'
"""

from __future__ import annotations

import colorsys
import io
import os
from collections.abc import Mapping

import numpy as np

__all__ = ["label_colors", "node_colors", "plot_map", "plot_similarity_distributions", "save_figure"]

# tab10 then the light half of tab20: neighbouring node ids (consecutive places along
# the path) get clearly different colours.
_BASE = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94",
    "#f7b6d2", "#c7c7c7", "#dbdb8d", "#9edae5",
)


def node_colors(n: int) -> list[tuple[float, float, float]]:
    """``n`` distinct RGB colours (0..1), one per node id.

    Up to 20 nodes use a fixed qualitative palette; beyond that hues step by the
    golden angle so that consecutive ids stay far apart.

    Examples
    --------
    >>> len(node_colors(12)), node_colors(1)[0]
    (12, (0.12156862745098039, 0.4666666666666667, 0.7058823529411765))
    """
    if n <= len(_BASE):
        return [tuple(int(h[i:i + 2], 16) / 255 for i in (1, 3, 5)) for h in _BASE[:n]]
    out = []
    for i in range(n):
        hue = (i * 0.6180339887498949) % 1.0
        sat, val = (0.75, 0.9) if i % 2 == 0 else (0.55, 0.7)
        out.append(colorsys.hsv_to_rgb(hue, sat, val))
    return out


def label_colors(labels) -> dict[str, tuple[float, float, float]]:
    """A pastel colour per distinct label (sorted, so stable across plots).

    Examples
    --------
    >>> sorted(label_colors(["b", "a", None, "a"]))
    ['a', 'b']
    """
    names = sorted({str(x) for x in labels if x is not None})
    pastel = (
        "#8dd3c7", "#ffffb3", "#bebada", "#fb8072", "#80b1d3", "#fdb462", "#b3de69",
        "#fccde5", "#d9d9d9", "#bc80bd", "#ccebc5", "#ffed6f",
    )
    out = {}
    for i, name in enumerate(names):
        if i < len(pastel):
            h = pastel[i]
            out[name] = tuple(int(h[j:j + 2], 16) / 255 for j in (1, 3, 5))
        else:
            out[name] = colorsys.hsv_to_rgb((i * 0.381966) % 1.0, 0.35, 0.95)
    return out


#: File name endings and the format ``save_figure`` writes for them (else PNG).
FIGURE_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf", ".jpg": "jpg", ".jpeg": "jpg"}


def save_figure(fig, path, *, dpi: int = 120) -> str:
    """Render ``fig`` in the format its name asks for (:data:`FIGURE_FORMATS`; PNG for
    any other name) and write it atomically to ``path``; returns ``path``."""
    from ._atomic import write_atomic

    buf = io.BytesIO()
    fmt = FIGURE_FORMATS.get(os.path.splitext(os.fspath(path))[1].lower(), "png")
    fig.savefig(buf, format=fmt, dpi=dpi)
    write_atomic(path, buf.getvalue())
    return os.fspath(path)


# --------------------------------------------------------------------------- #
# helpers over map and results

def _records(results):
    if results is None:
        return None
    from .cli.results import read_results, to_record

    if isinstance(results, (str, os.PathLike)):
        return read_results(results)
    return [to_record(r) for r in results]


def _has_poses(poses) -> bool:
    return sum(p is not None for p in poses) >= 2


def _xy(poses) -> tuple[np.ndarray, np.ndarray]:
    ok = np.array([p is not None for p in poses], bool)
    xy = np.array([[p[0], p[1]] if p is not None else [np.nan, np.nan] for p in poses], float).reshape(-1, 2)
    return xy, ok


def _node_legend(ax, nodes, colours, *, max_entries: int = 24):
    from matplotlib.lines import Line2D

    if not nodes or len(nodes) > max_entries:
        return
    handles = [
        Line2D([], [], marker="o", linestyle="", markersize=8, markerfacecolor=colours[n.id],
               markeredgecolor="k", label=f"{n.id}" + (f"  {n.label}" if n.label else ""))
        for n in nodes
    ]
    ax.legend(handles=handles, title="node", loc="upper left", bbox_to_anchor=(1.01, 1.0),
              fontsize="small", title_fontsize="small", frameon=False, borderaxespad=0.0)


def _big_nodes(ax, nodes, colours, *, faded: bool = False):
    for n in nodes:
        if n.pose is None:
            continue
        x, y = n.pose[0], n.pose[1]
        if faded:
            ax.scatter([x], [y], s=260, facecolors="none", edgecolors=[colours[n.id]], linewidths=2.0, zorder=4)
        else:
            ax.scatter([x], [y], s=260, c=[colours[n.id]], edgecolors="k", linewidths=1.3, zorder=5)
        ax.annotate(str(n.id), (x, y), ha="center", va="center", fontsize=7, fontweight="bold",
                    color="k", zorder=6)


def _rate_text(records) -> str:
    judged = [r["correct"] for r in records if r["correct"] is not None]
    if not judged:
        # true labels without the recognised nodes' labels (the band is drawn, nothing is judged)
        if any(r.get("true_label") is not None for r in records):
            return "true labels, but no node labels to judge"
        return "no true labels"
    good = int(sum(judged))
    return f"correct labels {100.0 * good / len(judged):.1f}% ({good}/{len(judged)})"


def _pose_axes(ax):
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, color="0.9", linewidth=0.6)


#: Loop-closure edges: drawn over the graph's other edges, in a colour no node gets.
LOOP_COLOUR = "#e6007e"


def sessions_of(m) -> list[int]:
    """The session of each node: that of the first mapping frame on it (0 without frames).

    >>> from types import SimpleNamespace as NS
    >>> sessions_of(NS(nodes=[0, 1], assignment=[0, 0, 1], frames=[NS(session=0), NS(session=0), NS(session=1)]))
    [0, 1]
    """
    out = [None] * len(m.nodes)
    for node, f in zip(m.assignment, m.frames):
        if out[node] is None:
            out[node] = f.session
    return [0 if s is None else s for s in out]


def _graph_edges(ax, m) -> int:
    """The map's edges between node poses; loop closures thick and dashed. Returns how
    many loop-closure edges were drawn."""
    loops = set(m.loop_edges)
    drawn = 0
    for a, b in m.edges:
        pa, pb = m.nodes[a].pose, m.nodes[b].pose
        if pa is None or pb is None:
            continue
        if (a, b) in loops:
            ax.plot([pa[0], pb[0]], [pa[1], pb[1]], "--", color=LOOP_COLOUR, linewidth=2.2, zorder=3)
            drawn += 1
        else:
            ax.plot([pa[0], pb[0]], [pa[1], pb[1]], "-", color="0.35", linewidth=0.9, alpha=0.6, zorder=3)
    return drawn


def _mapping_poses(ax, m, colours):
    from matplotlib.lines import Line2D

    poses = [f.pose for f in m.frames]
    xy, ok = _xy(poses)
    assign = np.asarray(m.assignment, int)
    frame_sessions = np.array([f.session for f in m.frames], int)
    sessions = sorted(set(frame_sessions.tolist()))
    if len(sessions) > 1:  # a map that grew: colour by session, frames and nodes alike
        scol = node_colors(max(sessions) + 1)
        colours = [scol[s] for s in sessions_of(m)]
        cols = np.array([scol[s] for s in frame_sessions]).reshape(-1, 3)
        for sess in sessions:
            on = ok & (frame_sessions == sess)
            ax.plot(xy[on, 0], xy[on, 1], "-", color=scol[sess], alpha=0.35, linewidth=0.8, zorder=1)
    else:
        ax.plot(xy[ok, 0], xy[ok, 1], "-", color="0.75", linewidth=0.8, zorder=1)
        cols = np.array([colours[a] for a in assign]).reshape(-1, 3)
    ax.scatter(xy[ok, 0], xy[ok, 1], s=9, c=cols[ok], linewidths=0, zorder=2)
    loops = _graph_edges(ax, m)
    _big_nodes(ax, m.nodes, colours)
    _pose_axes(ax)
    what = f"{len(m.frames)} frames, {len(m.nodes)} nodes, {loops} loop closure{'s' if loops != 1 else ''}"
    if len(sessions) > 1:
        ax.set_title(f"map of {len(sessions)} sessions: {what}", fontsize="medium")
        handles = [Line2D([], [], marker="o", linestyle="", markersize=8, markerfacecolor=scol[s], markeredgecolor="k",
                          label=f"session {s} ({int(np.sum(frame_sessions == s))} frames)") for s in sessions]
    else:
        ax.set_title(f"mapping run: {what}", fontsize="medium")
        _node_legend(ax, m.nodes, colours)
        handles = []
    if loops:
        handles.append(Line2D([], [], linestyle="--", color=LOOP_COLOUR, linewidth=2.2, label="loop closure"))
    if handles:
        if ax.get_legend() is not None:  # keep the node legend next to this one
            ax.add_artist(ax.get_legend())
        ax.legend(handles=handles, loc="lower left", fontsize="small", frameon=True, framealpha=0.85)


def _result_poses(ax, m, records, colours):
    xy, ok = _xy([r["pose"] for r in records])
    node = np.array([-1 if r["node"] is None else r["node"] for r in records], int)
    known = ok & (node >= 0) & (node < len(colours))
    ax.plot(xy[ok, 0], xy[ok, 1], "-", color="0.8", linewidth=0.8, zorder=1)
    cols = np.array([colours[n] if 0 <= n < len(colours) else (0.6, 0.6, 0.6) for n in node]).reshape(-1, 3)
    ax.scatter(xy[known, 0], xy[known, 1], s=9, c=cols[known], linewidths=0, zorder=2)
    wrong = ok & np.array([r["correct"] is False for r in records], bool)
    if wrong.any():
        ax.scatter(xy[wrong, 0], xy[wrong, 1], s=10, marker="x", c="0.15", linewidths=0.6, zorder=3,
                   label="wrong label")
        ax.legend(loc="lower right", fontsize="small", frameon=True, framealpha=0.8)
    _big_nodes(ax, m.nodes, colours, faded=True)
    _pose_axes(ax)
    ax.set_title(f"localisation: {len(records)} frames, {_rate_text(records)}", fontsize="medium")
    return ax


def _runs(values):
    """(start, stop, value) of maximal runs of equal consecutive values."""
    out = []
    start = 0
    for i in range(1, len(values) + 1):
        if i == len(values) or values[i] != values[start]:
            out.append((start, i, values[start]))
            start = i
    return out


def _label_band(ax, x, labels, lcolours):
    """True labels as coloured spans over the frame axis, named where they fit."""
    x = np.asarray(x, float)
    if len(x) == 0:
        return
    # A span reaches half-way to each neighbour, so runs touch without gaps.
    edges = np.concatenate([[x[0] - 0.5], (x[1:] + x[:-1]) / 2, [x[-1] + 0.5]]) if len(x) > 1 else np.array([x[0] - 0.5, x[0] + 0.5])
    span = edges[-1] - edges[0]
    for a, b, lab in _runs(list(labels)):
        if lab is None:
            continue
        x0, x1 = edges[a], edges[b]
        ax.axvspan(x0, x1, color=lcolours[str(lab)], linewidth=0)
        if (x1 - x0) > 0.06 * span:
            ax.text((x0 + x1) / 2, 0.5, str(lab), ha="center", va="center", fontsize=7, clip_on=True)
    ax.set_yticks([])
    ax.set_ylabel("true\nlabel", rotation=0, ha="right", va="center", fontsize="small")
    ax.set_xlim(edges[0], edges[-1])


def frame_axis(indices) -> tuple[np.ndarray, list[int]]:
    """Positions on one frame axis for frame numbers in order, and where they restart.

    A map that grew over sessions, or results of two runs, numbers each run's frames
    from its own start; drawn as they are, the runs would lie on top of each other.
    Where a number is lower than the one before it, the run is laid after the previous
    one instead (gaps within a run are kept); the positions of those restarts are
    returned too.

    >>> frame_axis([0, 1, 2, 5])
    (array([0., 1., 2., 5.]), [])
    >>> frame_axis([0, 1, 2, 0, 1])
    (array([0., 1., 2., 3., 4.]), [3])
    """
    out = np.asarray(indices, float).copy()
    restarts, offset = [], 0.0
    for k in range(1, len(out)):
        if indices[k] < indices[k - 1]:
            offset = out[k - 1] + 1 - indices[k]
            restarts.append(k)
        out[k] = indices[k] + offset
    return out, restarts


def _timeline(fig_area, x, node, colours, nodes, labels, lcolours, title, *, wrong=None, starts=None,
              restarts=()):
    has_band = any(lab is not None for lab in labels)
    if has_band:
        ax, band = fig_area.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [6, 1], "hspace": 0.05})
    else:
        ax, band = fig_area.subplots(1, 1), None
    x = np.asarray(x, float)
    node = np.asarray(node, int)
    ax.step(x, node, where="post", color="0.8", linewidth=0.7, zorder=1)
    cols = np.array([colours[n] if 0 <= n < len(colours) else (0.6, 0.6, 0.6) for n in node]).reshape(-1, 3)
    ax.scatter(x, node, s=10, c=cols, linewidths=0, zorder=2)
    if starts is not None:
        sx = [s[0] for s in starts]
        sy = [s[1] for s in starts]
        ax.scatter(sx, sy, s=120, c=[colours[i] for i in sy], edgecolors="k", linewidths=1.2, zorder=4)
    handles = []
    from matplotlib.lines import Line2D

    if starts is not None:
        handles.append(Line2D([], [], marker="o", linestyle="", markersize=10, markerfacecolor="0.85",
                              markeredgecolor="k", label="node start (scene change)"))
    if wrong is not None and np.any(wrong):
        ax.scatter(x[wrong], node[wrong], s=10, marker="x", c="0.15", linewidths=0.6, zorder=3)
        handles.append(Line2D([], [], marker="x", linestyle="", color="k", label="wrong label"))
    if handles:
        ax.legend(handles=handles, loc="upper left", fontsize="small", frameon=True, framealpha=0.8)
    n = len(nodes)
    ax.set_ylim(-0.7, max(n, 1) - 0.3)
    if n <= 30:
        ax.set_yticks(range(n))
        ax.set_yticklabels([f"{nd.id} {nd.label}" if nd.label else str(nd.id) for nd in nodes], fontsize=7)
    ax.set_ylabel("node")
    ax.grid(True, axis="x", color="0.92", linewidth=0.6)
    ax.set_title(title, fontsize="medium")
    xlabel = "frame index"
    if len(restarts):
        for k in restarts:
            ax.axvline(x[k] - 0.5, color="0.3", linestyle=":", linewidth=1.0, zorder=0)
        xlabel += " (runs laid end to end; dotted: the frame numbers restart)"
    if band is not None:
        _label_band(band, x, labels, lcolours)
        band.set_xlabel(xlabel)
    else:
        ax.set_xlabel(xlabel)


def plot_map(m, results=None, path=None, *, title: str | None = None, dpi: int = 120):
    """Plot a topological map and, optionally, localisation results.

    Parameters
    ----------
    m : hct.Map
    results : list of hct.Recognition, list of records, a results file path, or None
        Per-frame results of :meth:`hct.Localizer.localize` or the CSV/JSON written
        by ``hct localize``.
    path : str or path-like, optional
        Write a PNG there (atomically) and return the path; otherwise return the
        :class:`matplotlib.figure.Figure`.
    title : str, optional
        Figure title.
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    str or matplotlib.figure.Figure

    Notes
    -----
    Each panel is a pose plot when its run has at least two poses, else a timeline.
    Node colours are the same in both panels; a result is "wrong" when the
    recognised node's label differs from the frame's true label (both known).

    Examples
    --------
    >>> import hct.plot                                        # doctest: +SKIP
    >>> hct.plot.plot_map(m, results, "/tmp/map.png")          # doctest: +SKIP
    '/tmp/map.png'
    """
    from matplotlib.figure import Figure

    records = _records(results)
    colours = node_colors(len(m.nodes))
    labels = [f.label for f in m.frames] + [n.label for n in m.nodes]
    if records:
        labels += [r["label"] for r in records] + [r["true_label"] for r in records]
    lcolours = label_colors(labels)

    map_poses = _has_poses([f.pose for f in m.frames])
    res_poses = records is not None and _has_poses([r["pose"] for r in records])
    panels = 1 + (records is not None)
    side_by_side = panels == 2 and map_poses and res_poses
    if side_by_side:
        fig = Figure(figsize=(15, 6.5), layout="constrained")
        areas = fig.subfigures(1, 2, wspace=0.02)
    else:
        heights = [4.2 if not (map_poses and i == 0) else 6.5 for i in range(panels)]
        if records is not None and res_poses:
            heights[1] = 6.5
        fig = Figure(figsize=(11, sum(heights)), layout="constrained")
        areas = fig.subfigures(panels, 1, height_ratios=heights, hspace=0.03) if panels > 1 else [fig]
    areas = list(np.atleast_1d(areas))

    # Mapping panel.
    if map_poses:
        _mapping_poses(areas[0].subplots(), m, colours)
    else:
        x, restarts = frame_axis([f.index for f in m.frames])
        # a node starts at its first frame in mapping order (its scene change)
        first = {}
        for pos, node in enumerate(m.assignment):
            first.setdefault(node, pos)
        starts = ([(x[first[n.id]], n.id) for n in m.nodes if n.id in first] if first
                  else [(n.frame, n.id) for n in m.nodes])  # a map without frames: its nodes' own
        from .mapping import reentries

        back = reentries(m)
        _timeline(areas[0], x, m.assignment, colours, m.nodes, [f.label for f in m.frames], lcolours,
                  f"mapping run: {len(m.frames)} frames, {len(m.nodes)} nodes, {len(back)} loop closures "
                  f"(dashed)", starts=starts, restarts=restarts)
        for f in back:  # where the run went back onto an earlier node
            areas[0].axes[0].axvline(x[f], color=LOOP_COLOUR, linestyle="--", linewidth=1.2, zorder=0)

    if records is not None:
        if res_poses:
            ax = _result_poses(areas[1].subplots(), m, records, colours)
            if side_by_side:
                # Same extent in both panels, so the runs can be compared by eye.
                a0 = areas[0].axes[0]
                corners = np.vstack([a0.dataLim.get_points(), ax.dataLim.get_points()])
                for a in (a0, ax):
                    a.update_datalim(corners)
                    a.autoscale_view()
        else:
            x, restarts = frame_axis([r["frame"] if r["frame"] is not None else i for i, r in enumerate(records)])
            node = [-1 if r["node"] is None else r["node"] for r in records]
            wrong = np.array([r["correct"] is False for r in records], bool)
            _timeline(areas[1], x, node, colours, m.nodes, [r["true_label"] for r in records], lcolours,
                      f"localisation: {len(records)} frames, {_rate_text(records)}", wrong=wrong,
                      restarts=restarts)

    if title:
        fig.suptitle(title)
    if path is None:
        return fig
    return save_figure(fig, path, dpi=dpi)


def plot_similarity_distributions(
    groups,
    path=None,
    *,
    bins: int = 40,
    range: tuple[float, float] | None = (0.0, 1.0),
    title: str | None = None,
    xlabel: str = "similarity",
    dpi: int = 120,
):
    """Histograms of similarity values per group, e.g. same place vs. different places.

    Parameters
    ----------
    groups : mapping name -> values, or sequence of (name, values)
    path : str, optional
        Write a PNG there (atomically) and return the path; else return the Figure.
    bins, range :
        Histogram bins, shared by all groups (``range=None``: from the data).
    title, xlabel : str
    dpi : int

    Returns
    -------
    str or matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> fig = plot_similarity_distributions({"same": np.random.rand(50), "different": np.random.rand(50)})
    >>> len(fig.axes)
    1
    """
    from matplotlib.figure import Figure

    items = list(groups.items()) if isinstance(groups, Mapping) else list(groups)
    if not items:
        raise ValueError("plot_similarity_distributions needs at least one group of values")
    data = []
    for name, values in items:
        v = np.asarray(values, float).ravel()
        data.append((str(name), v[np.isfinite(v)]))
    if range is None:
        allv = np.concatenate([v for _, v in data]) if any(len(v) for _, v in data) else np.array([0.0, 1.0])
        lo, hi = float(allv.min()), float(allv.max())
        range = (lo, hi if hi > lo else lo + 1.0)
    edges = np.linspace(range[0], range[1], bins + 1)
    colours = node_colors(max(len(data), 1))
    fig = Figure(figsize=(7.5, 4.2), layout="constrained")
    ax = fig.subplots()
    for (name, v), c in zip(data, colours):
        if len(v) == 0:
            ax.plot([], [], color=c, label=f"{name} (n=0)")
            continue
        ax.hist(v, bins=edges, density=True, color=c, alpha=0.35, linewidth=0)
        ax.hist(v, bins=edges, density=True, histtype="step", color=c, linewidth=1.5,
                label=f"{name} (n={len(v)}, median {np.median(v):.3f})")
        ax.axvline(float(np.median(v)), color=c, linestyle="--", linewidth=1.0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("density")
    ax.set_xlim(range)
    ax.legend(fontsize="small", frameon=False)
    ax.grid(True, color="0.92", linewidth=0.6)
    if title:
        ax.set_title(title)
    if path is None:
        return fig
    return save_figure(fig, path, dpi=dpi)
