"""The onion peel of hct.encode written the way a Python user would in an afternoon,
with SciPy's ConvexHull (Qhull): the reference `python benches/bench_python.py` times
`hct.encode` against. Same definition as the core (docs/design.md): coincident points
are one site, represented by its strongest keypoint (lowest index on ties); a layer is
every site on the hull boundary, corners and sites on edges, clockwise on screen from
the topmost site; peeling stops at fewer than 3 sites or a collinear rest; bit p is 0
where the strength is below that of the site before it, else 1.

Floating-point edge tests make it exact only for inputs without near-collinear
triples; the benchmark checks that it agrees with hct.encode on its inputs.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def _sites(pos: np.ndarray, strengths: np.ndarray):
    """Distinct positions, and the input index representing each (strongest, then lowest)."""
    order = np.lexsort((np.arange(len(pos)), -strengths, pos[:, 1], pos[:, 0]))
    p = pos[order]
    first = np.ones(len(p), bool)
    first[1:] = np.any(p[1:] != p[:-1], axis=1)
    return p[first], order[first]


def _boundary(pts: np.ndarray) -> np.ndarray | None:
    """Indices of the sites on the hull boundary, clockwise on screen, or None."""
    try:
        hull = ConvexHull(pts)
    except QhullError:  # collinear or too few: no interior
        return None
    corners = hull.vertices  # counter-clockwise for y up, i.e. clockwise on screen
    is_corner = np.zeros(len(pts), bool)
    is_corner[corners] = True
    ring = []
    for a, b in zip(corners, np.roll(corners, -1)):
        ring.append(a)
        pa, pb = pts[a], pts[b]
        d = pb - pa
        cross = d[0] * (pts[:, 1] - pa[1]) - d[1] * (pts[:, 0] - pa[0])
        t = ((pts - pa) @ d) / (d @ d)
        on = np.flatnonzero((cross == 0) & (t > 0) & (t < 1) & ~is_corner)
        ring.extend(on[np.argsort(t[on])])
    ring = np.array(ring)
    top = np.lexsort((pts[ring, 0], pts[ring, 1]))[0]
    return np.roll(ring, -top)


def encode(pos: np.ndarray, strengths: np.ndarray, layers: int | None):
    """Bit strings per layer and the input index of each bit, like hct.encode."""
    pts, rep = _sites(np.asarray(pos, float), np.asarray(strengths, float))
    alive = np.arange(len(pts))
    bits, indices = [], []
    while (layers is None or len(bits) < layers) and len(alive) >= 3:
        ring = _boundary(pts[alive])
        if ring is None:
            break
        idx = rep[alive[ring]]
        s = strengths[idx]
        bits.append("".join("0" if v < prev else "1" for v, prev in zip(s, np.roll(s, 1))))
        indices.append(tuple(int(i) for i in idx))
        alive = np.delete(alive, ring)
    return tuple(bits), tuple(indices)
