"""The query-by-map distance matrix with the matched path, as in SeqSLAM's figures.

:func:`plot_matrix` draws, for a query run localised against a map, the z-scored
distance of every query frame (rows, top to bottom) to every mapping frame (columns;
the map's nodes where it keeps no frame codes) -- the rows the sequence filter sums --
with the matched mapping frame of each query frame on top (``map_frame`` of the
results; the first frame of the matched node when that is missing).

Example
-------
>>> import hct.matrixplot                                               # doctest: +SKIP
>>> m = hct.Map.load("seq1.hctmap")                                     # doctest: +SKIP
>>> codes = list(hct.pipeline.encode_frames("seq2/", m.settings))       # doctest: +SKIP
>>> hct.matrixplot.plot_matrix(m, "seq2.csv", codes, "matrix.png")      # doctest: +SKIP
'matrix.png'
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["distance_matrix", "plot_matrix"]


def distance_matrix(m, codes) -> np.ndarray:
    """Z-scored rows of ``1 - similarity`` of each query code to each mapping frame (or node).

    >>> import hct
    >>> from hct.pipeline import Settings
    >>> from hct.topomap import build_map
    >>> cs = [hct.Code.from_bits([b]) for b in ["0000", "0101", "0011"]]
    >>> m = build_map(cs, settings=Settings(code="hull"), criterion="distance", min_gap=1)
    >>> distance_matrix(m, cs[:1]).round(2).tolist()
    [[-1.41, 0.71, 0.71]]
    """
    from .sequence import UnitDistances

    units = m.frame_codes if m.has_frame_codes else m.codes
    ud = UnitDistances(units)
    rows = np.stack([ud(c) for c in codes]) if len(codes) else np.zeros((0, len(units)))
    mean = rows.mean(axis=1, keepdims=True)
    sd = rows.std(axis=1, keepdims=True)
    return np.where(sd > 1e-9, (rows - mean) / np.where(sd > 1e-9, sd, 1.0), 0.0)


def plot_matrix(m, results, codes, path=None, *, title: str | None = None, dpi: int = 120):
    """Draw the distance matrix of ``codes`` (the query run's :class:`~hct.pipeline.FrameCode` s,
    in order) against ``m`` with the matched path of ``results`` (records, Recognitions,
    or a results file). Returns the Figure, or ``path`` after writing the PNG there.

    Raises
    ------
    ValueError
        No query code, no result for any query frame, or a result whose file differs
        from the query frame's of the same number (the results of another input).
    """
    from matplotlib.figure import Figure

    from .plot import _records, save_figure

    codes = list(codes)
    if not codes:
        raise ValueError("no query frame to draw")
    recs = {r["frame"]: r for r in (_records(results) or [])}
    if not any(fc.index in recs for fc in codes):
        raise ValueError("the results name none of the query frames (were they made from this input?)")
    for fc in codes:  # frame numbers alone cannot tell two runs apart; their files can
        r = recs.get(fc.index)
        got, want = fc.path, r.get("path") if r else None
        if got and want and os.path.basename(os.fspath(got)) != os.path.basename(os.fspath(want)):
            raise ValueError(f"the results' frame {fc.index} is {want}, the input's is {got}: the results were "
                             "made from another input")
    D = distance_matrix(m, [fc.code for fc in codes])
    frames = m.has_frame_codes
    first = {}
    for j, a in enumerate(m.assignment):
        first.setdefault(a, j)
    ys, xs = [], []
    for i, fc in enumerate(codes):
        r = recs.get(fc.index)
        if r is None or r["node"] is None:
            continue
        x = r.get("map_frame") if frames else r["node"]
        if x is None:
            x = first.get(r["node"], r["node"]) if frames else r["node"]
        ys.append(i)
        xs.append(x)
    h, w = D.shape
    fig = Figure(figsize=(min(14.0, 3 + w / 60), min(10.0, 2.5 + h / 60)))
    ax = fig.add_subplot(1, 1, 1)
    im = ax.imshow(D, aspect="auto", cmap="gray", interpolation="nearest", vmin=-3, vmax=3)
    ax.plot(xs, ys, ".", color="#e8261c", markersize=max(1.5, min(6.0, 300 / max(h, 1))), label="matched")
    ax.set_xlabel("mapping frame" if frames else "map node")
    ax.set_ylabel("query frame")
    # two lines: one is wider than the square axes and was clipped at the figure's edge
    ax.set_title(title or f"query x map distances, {h} x {w}\n(z-scored rows; dark = similar)", fontsize="medium")
    ax.legend(loc="upper right", fontsize="small", framealpha=0.8)
    fig.colorbar(im, ax=ax, label="z-scored distance", shrink=0.8)
    fig.tight_layout()
    if path is None:
        return fig
    return save_figure(fig, path, dpi=dpi)
