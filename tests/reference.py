"""A plain NumPy/SciPy-free-of-tricks reference implementation of the HCT definitions.

Written from ``docs/design.md`` only (not from the Rust sources), so that the tests can
compare the Rust core against an independent reading of the same rules. Speed is not a
goal; obvious correctness is:

* geometry is exact: every finite ``float64`` is a dyadic rational, so all coordinates
  are scaled by one common power of two into Python integers and every orientation
  test is an exact integer cross product (int64 when the integers are small enough for
  the products not to overflow, Python ``int`` object arrays otherwise);
* a hull layer is found by gift wrapping (Jarvis march) on those exact predicates, then
  every remaining site on a hull edge is added, ordered along the edge;
* bits come from ``np.roll`` comparisons;
* the cyclic distance is a brute force over *all* alignments ``(s, r)``;
* Psi is a Python ``int``, Phi a :class:`fractions.Fraction` rounded once by ``float``.

Conventions taken from docs/design.md (section in brackets):

* positions are ``(x, y)`` pixels with ``y`` down; a layer is traversed clockwise as seen
  in the image, i.e. ``cross(b - a, c - a) > 0`` in raw pixel arithmetic; it starts at
  its topmost site (smallest ``y``, ties smallest ``x``)  [Coordinates and orientation];
* bit-identical positions are one site: strength = max, representative = strongest
  keypoint, ties to the lowest index  [Sites];
* a layer is every site on the hull boundary; peeling stops when fewer than 3 sites
  remain or they are collinear  [Layers];
* ``B_p = 0 if s_p < s_{p-1} else 1`` cyclically  [Bits];
* distance, similarity, rank product, Omega, Psi, Phi  [Comparing codes].

Psi (design.md): over every joint rotation ``(s, r)`` reaching the minimum distance,
the smallest ``|value_a - value_b|``; the product runs over all layers, a layer missing
from one code being an empty layer (value 0 against the other layer's smallest
rotation); 0 for two codes without layers.

Not spelled out in docs/design.md: rank / length of an empty (0-bit) layer, which only
``Code.from_bits`` can make, counts as 0 in the rank product (what the library does).
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Sequence

import numpy as np

Bits = tuple[str, ...]

# --------------------------------------------------------------------------- geometry


def exact_integer_coords(pos: np.ndarray) -> np.ndarray:
    """(N, 2) float64 -> (N, 2) integer array with the same geometry (one common scale).

    Every finite double is ``num / 2**k``; multiplying all coordinates by the largest
    ``2**k`` makes them integers without changing any orientation sign.
    """
    pos = np.asarray(pos, dtype=np.float64)
    if not np.all(np.isfinite(pos)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(pos), axis=1))[0])
        raise ValueError(f"position of keypoint {bad} is not finite")
    ratios = [float(v).as_integer_ratio() for v in pos.ravel()]
    den = max((d for _, d in ratios), default=1)
    ints = [n * (den // d) for n, d in ratios]
    big = max((abs(v) for v in ints), default=0)
    if big < 2**29:  # differences < 2**30, products < 2**60, cross < 2**61: int64 is exact
        return np.array(ints, dtype=np.int64).reshape(pos.shape)
    out = np.empty(len(ints), dtype=object)
    out[:] = ints
    return out.reshape(pos.shape)


def orient(p, q, pts: np.ndarray) -> np.ndarray:
    """Exact ``cross(q - p, r - p)`` for every row r of ``pts`` (>0: clockwise on screen)."""
    return (q[0] - p[0]) * (pts[:, 1] - p[1]) - (q[1] - p[1]) * (pts[:, 0] - p[0])


def dot_along(p, q, pts: np.ndarray) -> np.ndarray:
    """Exact ``dot(q - p, r - p)``."""
    return (q[0] - p[0]) * (pts[:, 0] - p[0]) + (q[1] - p[1]) * (pts[:, 1] - p[1])


def topmost(pts: np.ndarray, idx: np.ndarray) -> int:
    """Index (into ``idx``) of the site with the smallest y, ties smallest x."""
    best = 0
    for j in range(1, len(idx)):
        a, b = pts[idx[j]], pts[idx[best]]
        if (a[1], a[0]) < (b[1], b[0]):
            best = j
    return best


def hull_layer(pts: np.ndarray, idx: np.ndarray) -> list[int] | None:
    """The boundary sites of the hull of ``pts[idx]`` (distinct), clockwise on screen,
    starting at the topmost; None when degenerate (fewer than 3 or all collinear)."""
    if len(idx) < 3:
        return None
    sub = pts[idx]
    start = topmost(pts, idx)
    p0 = sub[start]
    other = 1 if start == 0 else 0
    if not np.any(orient(p0, sub[other], sub) != 0):
        return None  # all collinear
    corners = [start]
    cur = start
    while True:
        p = sub[cur]
        q = (cur + 1) % len(idx)
        # Gift wrapping: move q until no site is strictly on the negative side of p->q.
        while True:
            o = orient(p, sub[q], sub)
            j = int(np.argmin(o))
            if o[j] < 0:
                q = j
                continue
            # Among sites on the line p->q beyond p, the farthest is the next corner.
            d = dot_along(p, sub[q], sub)
            on = np.flatnonzero((o == 0) & (d > 0))
            q = int(on[np.argmax(d[on])])
            break
        if q == start:
            break
        corners.append(q)
        cur = q
        if len(corners) > len(idx):  # cannot happen with exact predicates
            raise AssertionError("gift wrapping did not close")
    layer: list[int] = []
    for i, c in enumerate(corners):
        n = corners[(i + 1) % len(corners)]
        p, q = sub[c], sub[n]
        o = orient(p, q, sub)
        assert not np.any(o < 0), "a site outside the hull"
        d = dot_along(p, q, sub)
        length2 = dot_along(p, q, q[None, :])[0]
        on = np.flatnonzero((o == 0) & (d > 0) & (d < length2))
        on = on[np.argsort(np.array([d[k] for k in on], dtype=object), kind="stable")] if len(on) else on
        layer.append(c)
        layer.extend(int(k) for k in on)
    return [int(idx[k]) for k in layer]


def sites(pos: np.ndarray, strength: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge bit-identical positions: (site positions, site strengths, representative index)."""
    groups: dict[tuple[float, float], list[int]] = {}
    for i, (x, y) in enumerate(pos.tolist()):
        groups.setdefault((x, y), []).append(i)
    spos, sstr, srep = [], [], []
    for key, members in groups.items():
        best = members[0]
        for i in members[1:]:
            if strength[i] > strength[best]:  # ties keep the lowest index (members ascend)
                best = i
        spos.append(key)
        sstr.append(strength[best])
        srep.append(best)
    return (
        np.array(spos, dtype=np.float64).reshape(-1, 2),
        np.array(sstr, dtype=np.float64),
        np.array(srep, dtype=np.int64),
    )


def peel(pos, strength, layers: int | None = 2) -> list[list[int]]:
    """Onion layers as lists of *keypoint* indices (the site representatives)."""
    pos = np.asarray(pos, dtype=np.float64).reshape(-1, 2)
    strength = np.asarray(strength, dtype=np.float64).reshape(-1)
    if len(strength) != len(pos):
        raise ValueError("one strength per keypoint")
    if np.any(np.isnan(strength)):
        raise ValueError(f"strength of keypoint {int(np.flatnonzero(np.isnan(strength))[0])} is NaN")
    spos, _, srep = sites(pos, strength)
    ipts = exact_integer_coords(spos)
    remaining = np.arange(len(spos))
    out: list[list[int]] = []
    while layers is None or len(out) < layers:
        layer = hull_layer(ipts, remaining)
        if layer is None:
            break
        out.append([int(srep[k]) for k in layer])
        remaining = np.setdiff1d(remaining, layer)
    return out


def layer_bits(s: np.ndarray) -> str:
    s = np.asarray(s, dtype=np.float64)
    return "".join("0" if lt else "1" for lt in (s < np.roll(s, 1)))


def encode(pos, strength, layers: int | None = 2) -> tuple[Bits, tuple[tuple[int, ...], ...]]:
    """(bits per layer, keypoint index per bit per layer)."""
    strength = np.asarray(strength, dtype=np.float64).reshape(-1)
    lay = peel(pos, strength, layers)
    return tuple(layer_bits(strength[l]) for l in lay), tuple(tuple(l) for l in lay)


# --------------------------------------------------------------------------- comparing codes


def _arr(bits: str) -> np.ndarray:
    return np.frombuffer(bits.encode(), dtype=np.uint8) - ord("0")


def layer_alignments(a: str, b: str) -> tuple[int, list[tuple[int, int]]]:
    """Brute force over every alignment: (distance, all optimal (shift_short, shift_long))
    with the shorter layer first (a when lengths are equal)."""
    x, y = (a, b) if len(a) <= len(b) else (b, a)
    m, n = len(x), len(y)
    if m == 0:
        return n, [(0, r) for r in range(max(n, 1))]
    xa, ya = _arr(x), _arr(y)
    i = np.arange(m)
    rot_x = xa[(np.arange(m)[:, None] + i[None, :]) % m]  # (s, i)
    arc_y = ya[(np.arange(n)[:, None] + i[None, :]) % n]  # (r, i)
    mism = (rot_x[:, None, :] != arc_y[None, :, :]).sum(axis=2)  # (s, r)
    best = int(mism.min())
    opt = [(int(s), int(r)) for s, r in zip(*np.nonzero(mism == best))]
    return (n - m) + best, opt


def layer_distance(a: str, b: str) -> int:
    return layer_alignments(a, b)[0]


def _pairs(a: Sequence[str], b: Sequence[str]):
    L = max(len(a), len(b))
    return [(a[l] if l < len(a) else "", b[l] if l < len(b) else "") for l in range(L)]


def layer_distances(a: Sequence[str], b: Sequence[str]) -> list[int]:
    return [layer_distance(x, y) for x, y in _pairs(a, b)]


def distance(a: Sequence[str], b: Sequence[str]) -> int:
    return sum(layer_distances(a, b))


def similarity(a: Sequence[str], b: Sequence[str]) -> float:
    total = sum(max(len(x), len(y)) for x, y in _pairs(a, b))
    if total == 0:
        return 1.0
    return 1.0 - distance(a, b) / total


def ranks(a: Sequence[str]) -> tuple[int, ...]:
    return tuple(x.count("1") for x in a)


def rank_product_exact(a: Sequence[str]) -> Fraction:
    if len(a) == 0:
        return Fraction(0)
    p = Fraction(1)
    for x in a:
        p *= Fraction(x.count("1"), len(x)) if x else Fraction(0)
    return p


def rank_product(a: Sequence[str]) -> float:
    return float(rank_product_exact(a))


def omega(prev: Sequence[str], cur: Sequence[str]) -> float:
    p, c = rank_product_exact(prev), rank_product_exact(cur)
    return math.sqrt(float(abs(c * c - p * p)))


def rotate(bits: str, s: int) -> str:
    return bits[s:] + bits[:s] if bits else bits


def value(bits: str) -> int:
    return int(bits, 2) if bits else 0


def psi(a: Sequence[str], b: Sequence[str]) -> int:
    pairs = _pairs(a, b)  # a missing layer is an empty layer, as in the distance
    if not pairs:
        return 0
    out = 1
    for x, y in pairs:
        _, opt = layer_alignments(x, y)
        short, long_ = (x, y) if len(x) <= len(y) else (y, x)
        out *= min(abs(value(rotate(short, s)) - value(rotate(long_, r))) for s, r in opt)
    return out


def phi_exact(a: Sequence[str], b: Sequence[str]) -> Fraction:
    den = sum(2 ** len(x) + 2 ** len(y) for x, y in _pairs(a, b))
    return Fraction(psi(a, b), den) if den else Fraction(0)


def phi(a: Sequence[str], b: Sequence[str]) -> float:
    return float(phi_exact(a, b))  # Fraction -> float rounds once, correctly


def is_scene_change(prev, cur, eta1: float = 0.75, eta2: float = 0.25) -> bool:
    return omega(prev, cur) >= eta1 and phi(prev, cur) >= eta2


def knn(codes: Sequence[Sequence[str]], query: Sequence[str], k: int) -> tuple[list[int], list[int]]:
    """Brute force k nearest, sorted by (distance, id)."""
    d = [(distance(query, c), i) for i, c in enumerate(codes)]
    d.sort()
    d = d[:k]
    return [i for _, i in d], [x for x, _ in d]


# --------------------------------------------------------------------------- sequences
# From docs/design.md, "Sequence localisation": z-scored rows, monotone forward or
# backward steps of at most max_step * gap frames inside a session's run, jumps between
# passes of one node and along map edges that no consecutive frames realise. Written as
# explicit m x m transition matrices, not as windows and hubs.


def seq_normalise(d) -> np.ndarray:
    d = np.asarray(d, dtype=np.float64)
    sd = d.std()
    if not sd > 1e-9:
        return np.zeros_like(d)
    return (d - d.mean()) / sd


def seq_transitions(nodes, sessions, edges):
    """(segment id, jump matrix): jump[i, j] when a path may jump from frame i to frame j."""
    nodes, sessions = np.asarray(nodes), np.asarray(sessions)
    m = len(nodes)
    seg = np.concatenate([[0], np.cumsum(sessions[1:] != sessions[:-1])])
    new_pass = (sessions[1:] != sessions[:-1]) | (nodes[1:] != nodes[:-1])
    passes = np.concatenate([[0], np.cumsum(new_pass)])
    realised = {frozenset((int(nodes[j - 1]), int(nodes[j]))) for j in range(1, m)
                if sessions[j] == sessions[j - 1] and nodes[j] != nodes[j - 1]}
    linked = {frozenset((int(a), int(b))) for a, b in edges if a != b} - realised
    jump = np.zeros((m, m), dtype=bool)
    for i in range(m):
        for j in range(m):
            same_node = nodes[i] == nodes[j] and passes[i] != passes[j]
            jump[i, j] = same_node or frozenset((int(nodes[i]), int(nodes[j]))) in linked
    return seg, jump


def sequence_costs(dists, gaps, nodes, sessions, edges, *, length: int, max_step: int) -> np.ndarray:
    """Cost of the best path over the last ``length`` rows ending at each mapping frame.

    ``dists``: one row of distances per query frame; ``gaps[k]``: query frames elapsed
    before row k (``gaps[0]`` unused).
    """
    m = len(nodes)
    seg, jump = seq_transitions(nodes, sessions, edges)
    rows = [seq_normalise(d) for d in dists][-length:]
    gaps = list(gaps)[-length:]
    fwd = rows[0].copy()
    bwd = rows[0].copy()
    idx = np.arange(m)
    for k in range(1, len(rows)):
        w = min(max_step * gaps[k], m)
        step = idx[None, :] - idx[:, None]  # step[i, j] = j - i
        same = seg[:, None] == seg[None, :]
        f_ok = same & (step >= 0) & (step <= w)
        b_ok = same & (step <= 0) & (step >= -w)
        best = np.minimum(fwd, bwd)
        j_in = np.where(jump, best[:, None], np.inf).min(axis=0)
        f_in = np.where(f_ok, fwd[:, None], np.inf).min(axis=0)
        b_in = np.where(b_ok, bwd[:, None], np.inf).min(axis=0)
        fwd = rows[k] + np.minimum(f_in, j_in)
        bwd = rows[k] + np.minimum(b_in, j_in)
    return np.minimum(fwd, bwd)


def seq_speed(answers, seg, *, max_step: int, lag=10, need=50, agree=0.6, band=0.2, low=0.3):
    """The speed prior's estimate from the DP's answers [(query clock, unit)], or None
    when it is not sure (docs/design.md, "online speed prior")."""
    v = [(j - jk) / max(1, i - ik) for (ik, jk), (i, j) in zip(answers[:-lag], answers[lag:]) if seg[j] == seg[jk]]
    if len(v) < need:
        return None
    v = np.asarray(v, dtype=np.float64)
    s = float(np.median(v))
    sure = np.mean(np.abs(v - s) <= band * abs(s)) >= agree and low <= abs(s) <= max_step
    return s if sure else None


def seq_lines(rows, gaps, seg, speed, slopes=(0.8, 0.9, 1.0, 1.1, 1.2)) -> np.ndarray:
    """Cheapest straight line over ``rows`` ending at each unit: row k read at
    ``j - round(slope x query frames from row k to the last)`` inside j's segment."""
    m = len(seg)
    idx = np.arange(m)
    back = np.concatenate([np.cumsum(np.asarray(gaps[1:])[::-1])[::-1], [0]])
    best = np.full(m, np.inf)
    for rel in slopes:
        tot = np.zeros(m)
        for row, b in zip(rows, back):
            src = idx - int(np.round(speed * rel * b))
            ok = (src >= 0) & (src < m)
            ok[ok] &= seg[src[ok]] == seg[ok]
            tot += np.where(ok, row[np.clip(src, 0, m - 1)], np.inf)
        best = np.minimum(best, tot)
    return best


#: The speed prior's lines sum this many times the DP's ``length`` rows.
SEQ_LINE_FACTOR = 3


def sequence_stream(dists, gaps, nodes, sessions, edges, *, length: int, max_step: int, speed_prior: bool = True):
    """(costs, speed) after each push of a streaming run: the DP of :func:`sequence_costs`
    over the last ``length`` rows, and with ``speed_prior`` the lines over the last
    ``SEQ_LINE_FACTOR x length`` rows at the speed measured from the DP's last 100
    answers while that estimate is sure (speed None: the DP answered)."""
    seg, _ = seq_transitions(nodes, sessions, edges)
    answers, clock, out = [], 0, []
    for k in range(len(dists)):
        lo = max(0, k - length + 1)
        # the DP reads the last `length` rows only: passing just those is the same call
        costs = sequence_costs(dists[lo: k + 1], gaps[lo: k + 1], nodes, sessions, edges, length=length,
                               max_step=max_step)
        speed = None
        if speed_prior:
            clock += gaps[k]
            answers = (answers + [(clock, int(np.argmin(costs)))])[-100:]
            speed = seq_speed(answers, seg, max_step=max_step)
            if speed is not None:
                la = max(0, k - SEQ_LINE_FACTOR * length + 1)  # the lines' longer window
                rows = [seq_normalise(d) for d in dists[la: k + 1]]
                lines = seq_lines(rows, gaps[la: k + 1], seg, speed)
                if np.isfinite(lines).any():
                    costs = lines
                else:
                    speed = None
        out.append((costs, speed))
    return out
