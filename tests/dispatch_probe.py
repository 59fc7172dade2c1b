"""Prints the results of the distance kernels on seeded random codes, as JSON.

The core picks its popcount kernels at run time (AVX2+POPCNT or generic x86-64,
rust/core/src/cpu.rs), and ``HCT_FORCE_SCALAR=1`` forces the generic ones. The choice
is made once per process, so tests/test_dispatch.py runs this script twice, with and
without that variable, and compares the two outputs; they must be equal.

Usage: ``python tests/dispatch_probe.py [--seed N] [--kinds hull,...]``

Output: ``{"seed": N, "kinds": {kind: {result name: JSON value}}}``.

To cover another code kind, write ``probe_<kind>(rng) -> dict`` returning JSON-able
results (plain ints, floats, lists) and add it to ``KINDS``; the test compares every
kind and every result name it finds.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from collections.abc import Callable

import hct

# Layer lengths around every boundary of the core's representations: one 64-bit word
# (the dispatched kernels), two words (u128), and longer (general path).
LENGTHS = (0, 1, 2, 3, 4, 5, 7, 8, 13, 16, 31, 32, 33, 47, 63, 64, 65, 96, 127, 128, 129, 200)
SHORT = tuple(n for n in LENGTHS if 1 <= n <= 64)


def random_bits(rng: random.Random, n: int) -> str:
    return "".join(rng.choice("01") for _ in range(n))


def rotated(bits: str, r: int) -> str:
    return bits[r:] + bits[:r] if bits else bits


def perturbed(rng: random.Random, layers: list[str]) -> list[str]:
    """Each layer rotated at random, with a few bits flipped and sometimes one dropped,
    so that the pair is close and the kernels' early exits are taken."""
    out = []
    for bits in layers:
        b = list(rotated(bits, rng.randrange(len(bits))) if bits else "")
        for _ in range(rng.randint(0, 3)):
            if b:
                i = rng.randrange(len(b))
                b[i] = "1" if b[i] == "0" else "0"
        if b and rng.random() < 0.3:
            del b[rng.randrange(len(b))]
        out.append("".join(b))
    return out


def random_layers(rng: random.Random, lengths: tuple[int, ...], max_layers: int) -> list[str]:
    return [random_bits(rng, rng.choice(lengths)) for _ in range(rng.randint(1, max_layers))]


def random_codes(rng: random.Random, n: int, lengths: tuple[int, ...], max_layers: int) -> list[hct.Code]:
    """n codes: about half random, half near copies of earlier ones."""
    layers: list[list[str]] = []
    for _ in range(n):
        if layers and rng.random() < 0.5:
            layers.append(perturbed(rng, rng.choice(layers)))
        else:
            layers.append(random_layers(rng, lengths, max_layers))
    return [hct.Code.from_bits(ls) for ls in layers]


def _search(index: hct.Index, queries: list[hct.Code], k: int) -> dict:
    ids, dists = index.search_batch(queries, k=k)
    return {"ids": ids.tolist(), "distances": dists.tolist()}


def probe_hull(rng: random.Random) -> dict:
    """Pairwise distance/similarity and k-NN searches on hull codes (``hct.Code.from_bits``)."""
    # Pairwise: every length, up to 6 layers (the index orders the first 4 by cost).
    codes = random_codes(rng, 48, LENGTHS, 6)
    # Many short codes, the common case and the one the dispatched scan serves.
    short = random_codes(rng, 600, SHORT, 3)
    mixed = random_codes(rng, 300, LENGTHS, 5)
    queries_short = random_codes(rng, 20, SHORT, 3) + short[:10]
    queries_mixed = random_codes(rng, 20, LENGTHS, 5) + mixed[:10]
    index_short, index_mixed = hct.Index(short), hct.Index(mixed)
    return {
        "bits": [list(c.bits) for c in codes],  # the inputs, so that a seed mismatch shows
        "distance": [[hct.distance(a, b) for b in codes] for a in codes],
        "similarity": [[hct.similarity(a, b) for b in codes] for a in codes],
        "search_short_k1": _search(index_short, queries_short, 1),
        "search_short_k7": _search(index_short, queries_short, 7),
        "search_mixed_k5": _search(index_mixed, queries_mixed, 5),
        "search_all": _search(hct.Index(codes), codes, len(codes) + 3),
        "search_single": [
            [a.tolist() for a in index_mixed.search(q, k=3)] for q in queries_mixed[:5]
        ],
    }


def census_codes(rng: random.Random, n: int, kind: str, rows: int, cols: int, stat: str) -> list[hct.Code]:
    """Codes of random-walk cell grids, half of them near copies (shifted, a few cells
    changed) so that the scan's cutoffs and early exits are taken."""
    import numpy as np

    planes = [(0, 1), (1, 0)] if rows > 1 else [(0, 1)]
    channels = {"mean": 1, "mean+rg": 2, "opponent": 3}[stat]
    grids: list = []
    for _ in range(n):
        if grids and rng.random() < 0.5:
            g = np.roll(rng.choice(grids), rng.randrange(cols), axis=1).copy()
            for _ in range(rng.randint(0, 4)):
                g[rng.randrange(g.shape[0]), rng.randrange(cols)] += rng.choice((-3, 3))
        else:
            g = np.cumsum(np.array([[rng.randint(-5, 5) for _ in range(cols)] for _ in range(rows * channels)]), axis=1)
        grids.append(g.astype(float))
    return [hct._core.census_from_cells(g, kind, planes, stat) for g in grids]


def _census_probe(rng: random.Random, kind: str, shapes) -> dict:
    out = {}
    for rows, cols, stat in shapes:
        codes = census_codes(rng, 60, kind, rows, cols, stat)
        name = f"{cols}x{rows}-{stat}"
        out[f"{name} distances"] = [hct.distance(codes[0], c) for c in codes]
        out[f"{name} align"] = [hct.align(codes[1], c)[0][2] for c in codes]
        index = hct.Index(codes[10:])
        for k in (1, 5, 60):
            out[f"{name} search k={k}"] = _search(index, codes[:10], k)
    return out


def probe_polar(rng: random.Random) -> dict:
    """Joint-shift distances, alignments and searches: 64 sectors (the AVX2 kernel) and
    other widths (the generic one), one to three channels."""
    return _census_probe(rng, "polar", [(4, 64, "mean+rg"), (6, 64, "mean"), (3, 32, "opponent"), (2, 100, "mean")])


def probe_grid(rng: random.Random) -> dict:
    """Plain Hamming distances and searches of grid codes."""
    return _census_probe(rng, "grid", [(12, 24, "opponent"), (5, 7, "mean")])


KINDS: dict[str, Callable[[random.Random], dict]] = {
    "hull": probe_hull,
    "polar": probe_polar,
    "grid": probe_grid,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--kinds", default=",".join(KINDS), help="comma-separated, default: all")
    args = ap.parse_args(argv)
    kinds = [k for k in args.kinds.split(",") if k]
    unknown = sorted(set(kinds) - set(KINDS))
    if unknown:
        ap.error(f"unknown kinds {unknown}; known: {sorted(KINDS)}")
    # One generator per kind, so that adding a kind does not change the others' inputs.
    out = {k: KINDS[k](random.Random(f"{args.seed}/{k}")) for k in kinds}
    json.dump({"seed": args.seed, "kinds": out}, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
