"""Round-2 and round-4b grid prototypes (issue 16, docs/design.md "Second sweep",
"Third sweep"): codes made of *parts*, each part a set of channels of the core's exact
cell means on one grid, compared with one neighbour relation, the gradient channels
optionally taken from a smoothed image. NumPy bits, scored as plain Hamming distance of
the concatenation -- or, for round 4b, weighted by the query's own bit contrasts.

A part is ``(cols, rows, source, channels, relation)``: ``source`` in ``raw``,
``blur3`` (3 x 3 binomial), ``blurcell`` (Gaussian, sigma half a cell); channels of
``gray``, ``grad``, ``rg``, ``by``, ``ori``; relation ``V`` (cell below), ``H`` (cell
to the right) or ``ring`` (mean of the 8 neighbours that exist). ``ori`` is always the
two sign bits per cell. Gray and gradient are divided by their band's mean before a
comparison across bands (as the core does); colour is compared plainly.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from hct import _core

HEADER = 9  # bytes of a census code's header (kind, cells, stat, planes)
_CH = {"gray": 0, "grad": 1, "rg": 2, "by": 3, "c2": 4, "s2": 5}

BASE = (24, 12, "raw", ("gray", "grad", "rg", "by"), "V")
ORI = (24, 12, "raw", ("ori",), None)


def _with(part, **kw):
    c, r, s, ch, rel = part
    return (kw.get("cols", c), kw.get("rows", r), kw.get("source", s), kw.get("channels", ch), kw.get("rel", rel))


def recipes() -> dict[str, tuple]:
    """The candidates of docs/design.md "Second sweep", raw and on a smoothed image."""
    raw = {
        "+H gray": (BASE, ORI, (24, 12, "raw", ("gray",), "H")),
        "+H coarse": (BASE, ORI, (12, 12, "raw", ("gray", "grad"), "H")),
        "ring": ((24, 12, "raw", ("gray", "grad"), "ring"), (24, 12, "raw", ("rg", "by"), "V"), ORI),
        "ring+V 20x10": ((20, 10, "raw", ("gray", "grad", "rg", "by"), "V"), (20, 10, "raw", ("ori",), None),
                         (20, 10, "raw", ("gray", "grad"), "ring")),
        "two scales": (BASE, ORI, (12, 6, "raw", ("gray", "grad"), "V"), (12, 6, "raw", ("gray", "grad"), "H")),
        "struct VH 16x8 + colour V": ((16, 8, "raw", ("gray", "grad"), "V"), (16, 8, "raw", ("gray", "grad"), "H"),
                                      (16, 8, "raw", ("ori",), None), (24, 12, "raw", ("rg", "by"), "V")),
        "no |g|, +H gray": ((24, 12, "raw", ("gray", "rg", "by"), "V"), ORI, (24, 12, "raw", ("gray",), "H")),
        "orientation only": ((24, 12, "raw", ("gray", "rg", "by"), "V"), ORI),
    }
    out = {f"s+c 24x12 V {k}": v for k, v in raw.items()}

    def smooth(parts, src):
        # the gradient channels (grad, ori) from the smoothed image; gray and colour raw
        res = []
        for p in parts:
            grads = tuple(c for c in p[3] if c in ("grad", "ori"))
            rest = tuple(c for c in p[3] if c not in ("grad", "ori"))
            if rest:
                res.append(_with(p, channels=rest))
            if grads:
                res.append(_with(p, channels=grads, source=src))
        return tuple(res)

    for k, v in list(raw.items()) + [("base", (BASE, ORI))]:
        out[f"s+c 24x12 V {k} blur3" if k != "base" else "s+c 24x12 V blur3"] = smooth(v, "blur3")
    out["s+c 24x12 V blurcell"] = smooth((BASE, ORI), "blurcell")
    return out


def n_bits(parts) -> int:
    n = 0
    for cols, rows, _, chans, rel in parts:
        per = {"V": (rows - 1) * cols, "H": rows * (cols - 1), "ring": rows * cols, None: 0}[rel]
        for c in chans:
            n += 2 * rows * cols if c == "ori" else per
    return n


def n_bytes(parts) -> int:
    return HEADER + math.ceil(n_bits(parts) / 8)


# ------------------------------------------------------------------------------ images
def _blur3(img: np.ndarray) -> np.ndarray:
    # [1 2 1] x [1 2 1], unnormalised: exact integers (<= 16 * 255 for uint8), gain kept
    k = np.array([1.0, 2.0, 1.0], np.float32)
    out = cv2.sepFilter2D(img.astype(np.float32), -1, k, k, borderType=cv2.BORDER_REPLICATE)
    return np.round(out).astype(np.uint16)


def _blurcell(img: np.ndarray, cols: int, rows: int) -> np.ndarray:
    h, w = img.shape[:2]
    sx, sy = 0.5 * w / cols, 0.5 * h / rows
    out = cv2.GaussianBlur(img.astype(np.float32), (0, 0), sigmaX=sx, sigmaY=sy, borderType=cv2.BORDER_REPLICATE)
    scale = 256.0 if img.dtype == np.uint8 else 1.0
    return np.clip(np.round(out * scale), 0, 65535).astype(np.uint16)


class Cells:
    """Memoised ``structure+colour`` cell means of one image per (grid, source)."""

    def __init__(self, image: np.ndarray):
        self.image = np.ascontiguousarray(image)
        self._cells: dict = {}

    def source(self, name: str, cols: int, rows: int) -> np.ndarray:
        # not kept: a smoothed copy is cheap, and many of them would hold a lot of memory
        if name == "raw":
            return self.image
        return _blur3(self.image) if name == "blur3" else _blurcell(self.image, cols, rows)

    def get(self, cols: int, rows: int, source: str) -> np.ndarray:
        key = (cols, rows, source)
        if key not in self._cells:
            img = self.source(source, cols, rows)
            h, w = img.shape[:2]
            lay = _core.grid_layout(w, h, (0, 0, w, h), rows, cols)
            m = np.asarray(_core.census_cells(lay, np.ascontiguousarray(img), "structure+colour"))
            # pixels per cell (as the core's layout: x * cols // w); band means weigh them
            n = np.outer(np.bincount(np.arange(h) * rows // h, minlength=rows),
                         np.bincount(np.arange(w) * cols // w, minlength=cols)).astype(float)
            self._cells[key] = (m.reshape(6, rows, cols), n)
        return self._cells[key]


def _norm(t: np.ndarray, n: np.ndarray) -> np.ndarray:
    mu = (t * n).sum(axis=1, keepdims=True) / n.sum(axis=1, keepdims=True)  # over the band's pixels
    return np.where(mu > 0, t / np.where(mu > 0, mu, 1.0), 0.0)


def _ring_mean(t: np.ndarray) -> np.ndarray:
    pad = np.pad(t, 1)
    one = np.pad(np.ones_like(t), 1)
    rows, cols = t.shape
    s = np.zeros_like(t)
    n = np.zeros_like(t)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                s += pad[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols]
                n += one[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols]
    return s / n


def part_terms(cells: Cells, part) -> list[np.ndarray]:
    """Per channel of the part, the differences whose signs are its bits (``d >= 0``;
    for ``ori`` the cell's two orientation terms): their magnitudes are the bits'
    contrasts, which the query weights of round 4b use."""
    cols, rows, source, chans, rel = part
    m, n = cells.get(cols, rows, source)
    out = []
    for c in chans:
        if c == "ori":
            out += [m[4], m[5]]
            continue
        t = m[_CH[c]]
        if c in ("gray", "grad"):
            t = _norm(t, n)  # within a band the division cancels; across bands it is the core's rule
        if rel == "V":
            out.append(t[:-1] - t[1:])
        elif rel == "H":
            out.append(t[:, :-1] - t[:, 1:])
        else:
            out.append(t - _ring_mean(t))
    return out


def part_bits(cells: Cells, part) -> np.ndarray:
    return np.concatenate([(d >= 0).ravel() for d in part_terms(cells, part)])


def bits(image: np.ndarray, parts, cells: Cells | None = None) -> np.ndarray:
    """The 0/1 vector of the recipe ``parts`` for one image."""
    cells = cells if cells is not None else Cells(image)
    return np.concatenate([part_bits(cells, p) for p in parts]).astype(np.uint8)


# ------------------------------------------------------------------ query weights (round 4b)
def group_weights(contrast: np.ndarray, rounding: str = "soft") -> np.ndarray:
    """Weights of one group's bits (docs/design.md, "Third sweep"): contrast over the
    group's median, at most 1; ``"soft3"`` rounds them to thirds (two bit planes)."""
    med = float(np.median(contrast))
    w = np.minimum(1.0, contrast / med) if med > 0 else np.ones_like(contrast)
    return np.round(3 * w) / 3 if rounding == "soft3" else w


def bits_and_weights(image: np.ndarray, parts, rounding: str = "soft",
                     cells: Cells | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The recipe's 0/1 bits and its query weights (one group per channel of a part).

    A gain of the image changes neither: it scales every contrast of a group alike.

    >>> img = np.random.default_rng(0).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    >>> b, w = bits_and_weights(img, (BASE, ORI))
    >>> b.shape == w.shape == (1632,), float(w.max()), bool(np.all(w >= 0))
    (True, 1.0, True)
    """
    cells = cells if cells is not None else Cells(image)
    terms = [d.ravel() for p in parts for d in part_terms(cells, p)]
    b = np.concatenate([d >= 0 for d in terms]).astype(np.uint8)
    return b, np.concatenate([group_weights(np.abs(d), rounding) for d in terms])


def query_weighted(bq: np.ndarray, wq: np.ndarray, bd: np.ndarray) -> np.ndarray:
    """``(queries, db)`` distances ``sum w_q [b_q != b_d] / sum w_q``: the query's own
    weights, the stored codes plain (0 where a query has no weight at all).

    >>> query_weighted(np.array([[1, 0, 1]]), np.array([[1.0, 0.5, 0.0]]), np.array([[0, 0, 0], [1, 1, 0]]))
    array([[0.66666667, 0.33333333]])
    """
    bq, wq, bd = (np.asarray(a, np.float64) for a in (bq, wq, bd))
    a1 = wq * bq
    num = a1 @ (1.0 - bd).T + (wq - a1) @ bd.T
    den = wq.sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
