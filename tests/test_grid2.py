"""The round-2 grid prototypes (hct.eval.grid2, docs/design.md "Second sweep"): their
bits are the core's where a recipe is a core code, so the sweep ranks them fairly."""

from __future__ import annotations

import numpy as np
import pytest

import hct
from hct.eval import grid2
from realdata import DATA, needs

cv2 = pytest.importorskip("cv2")


def core_bits(img, **opts) -> np.ndarray:
    c = hct.encode_image(img, kind="grid", **opts)
    return np.frombuffer("".join(c.bits).encode(), np.uint8) - 48


@needs("corridor", "ref")
@pytest.mark.parametrize("path", ["corridor/ref/0000000.jpg", "corridor/query/0000050.jpg",
                                  "nordland/winter", "pepper/tmap/Edge_01"])
def test_base_recipe_is_the_structure_colour_code_bit_for_bit(path):
    p = DATA / path
    p = sorted(x for x in p.iterdir() if x.suffix in (".jpg", ".png"))[7] if p.is_dir() else p
    img = cv2.imread(str(p))
    assert np.array_equal(grid2.bits(img, (grid2.BASE, grid2.ORI)), core_bits(img, stat="structure+colour"))


def test_parts_match_core_codes_on_random_images():
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (90, 130, 3), dtype=np.uint8)  # cells of unequal pixel counts
    vh = ((16, 8, "raw", ("gray", "grad", "rg", "by"), "V"), (16, 8, "raw", ("gray", "grad", "rg", "by"), "H"),
          (16, 8, "raw", ("ori",), None))
    want = core_bits(img, cols=16, rows=8, planes=((1, 0), (0, 1)), stat="structure+colour")
    got = grid2.bits(img, vh)
    assert sorted(got) == sorted(want) and len(got) == grid2.n_bits(vh)  # same bits, in another order
    c = grid2.Cells(img)
    per_plane = [grid2.part_bits(c, p) for p in vh]
    # the core's order: per channel, its V bits (7 x 16) then its H bits (8 x 15); then orientation
    v, h = per_plane[0].reshape(4, 112), per_plane[1].reshape(4, 120)
    core_order = np.concatenate([np.concatenate([v[k], h[k]]) for k in range(4)] + [per_plane[2]])
    assert np.array_equal(core_order, want)


def test_ring_compares_with_the_mean_of_existing_neighbours():
    t = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    m = grid2._ring_mean(t)
    assert m[0, 0] == pytest.approx((2 + 4 + 5) / 3) and m[1, 1] == pytest.approx((1 + 2 + 3 + 4 + 6) / 5)


def test_byte_counts_are_those_of_one_census_code():
    img = np.zeros((120, 160, 3), np.uint8)
    assert grid2.n_bytes((grid2.BASE, grid2.ORI)) == len(bytes(hct.encode_image(img, kind="grid",
                                                                               stat="structure+colour"))) == 213
    # the built two-scale default: the prototype's bytes
    assert grid2.n_bytes(grid2.recipes()["s+c 24x12 V two scales blur3"]) == len(bytes(hct.encode_image(img, kind="grid"))) == 245
    assert all(grid2.n_bytes(p) <= 256 for p in grid2.recipes().values())


# ------------------------------------------------------------- round 4b: query weights
def test_query_weights_are_gain_invariant_and_bounded():
    rng = np.random.default_rng(5)
    # 8-bit values in uint16, so that x 3 and the blur's x 16 stay exact
    img = rng.integers(0, 256, (96, 128, 3), dtype=np.uint16)
    parts = grid2.recipes()["s+c 24x12 V two scales blur3"]
    b1, w1 = grid2.bits_and_weights(img, parts)
    b3, w3 = grid2.bits_and_weights(img * 3, parts)
    assert np.array_equal(b1, b3) and np.allclose(w1, w3, rtol=0, atol=1e-12)
    assert len(b1) == grid2.n_bits(parts) and w1.min() >= 0 and w1.max() == 1
    # each group (a channel of a part) keeps its stronger half at full weight
    c = grid2.Cells(img)
    terms = [d.ravel() for p in parts for d in grid2.part_terms(c, p)]
    start = 0
    for d in terms:
        g = w1[start:start + len(d)]
        assert np.mean(g == 1.0) >= 0.5
        start += len(d)
    _, t3 = grid2.bits_and_weights(img, parts, "soft3")
    assert set(np.unique(t3)) <= {0.0, 1 / 3, 2 / 3, 1.0}


def test_query_weighted_distance_with_unit_weights_is_the_hamming_fraction():
    rng = np.random.default_rng(6)
    bq, bd = rng.integers(0, 2, (4, 50)), rng.integers(0, 2, (7, 50))
    want = (bq[:, None, :] != bd[None, :, :]).mean(axis=2)
    assert np.allclose(grid2.query_weighted(bq, np.ones((4, 50)), bd), want)
    # a bit of zero weight never counts; a query with no weight at all is at distance 0
    w = np.ones((4, 50))
    w[:, 0] = 0
    assert np.allclose(grid2.query_weighted(bq, w, bd), (bq[:, None, 1:] != bd[None, :, 1:]).mean(axis=2))
    assert np.all(grid2.query_weighted(bq, np.zeros((4, 50)), bd) == 0)


def test_round4b_candidates_score_through_the_sweep_path(tmp_path):
    from hct.eval import defaults
    from hct.eval.common import Context
    from hct.eval.devsets import DevSet

    rng = np.random.default_rng(7)
    db = [rng.integers(0, 256, (48, 96, 3), dtype=np.uint8) for _ in range(5)]
    queries = [np.clip(im.astype(int) * 2 // 3 + 20, 0, 255).astype(np.uint8) for im in db]  # darker
    ds = DevSet("toy", db, queries, [{i} for i in range(5)])
    ctx = Context(data_dir=None, img_dir=tmp_path, quick=True, log=lambda *_: None)
    cands = defaults.round4b_candidates()
    assert [c.proto for c in cands] == ["weights"] * 2 and all(defaults.code_bytes(ctx, ds, c) <= 256 for c in cands)
    c = cands[0]
    bw = [grid2.bits_and_weights(im, c.opts["parts"], c.opts["weights"]) for im in queries]
    bd = np.array([grid2.bits_and_weights(im, c.opts["parts"])[0] for im in db])
    want = grid2.query_weighted(np.array([b for b, _ in bw]), np.array([w for _, w in bw]), bd)
    assert np.allclose(defaults.distances(ctx, ds, c), want)
    assert defaults.score(ctx, ds, c)["R@1"] == 1.0  # a tone change of the same images


def test_built_query_weights_score_as_the_prototype_in_fifteenths(tmp_path):
    """Round 4c: the built Wq candidate (structure+colour, weights=True) scored through the
    package's index equals the round-4b prototype with its weights rounded to fifteenths."""
    from hct.eval import defaults
    from hct.eval.common import Context
    from hct.eval.devsets import DevSet

    rng = np.random.default_rng(8)
    db = [cv2.GaussianBlur(rng.integers(0, 256, (48, 96, 3), dtype=np.uint8), (5, 5), 1.5) for _ in range(6)]
    queries = [np.clip(im.astype(int) * 2 // 3 + 20, 0, 255).astype(np.uint8) for im in db]
    ds = DevSet("toy", db, queries, [{i} for i in range(6)])
    ctx = Context(data_dir=None, img_dir=tmp_path, quick=True, log=lambda *_: None)
    built = {c.name: c for c in defaults.round4c_candidates()}
    c = built["structure+colour 24x12 V weights"]
    assert c.proto is None and c.opts["weights"] is True
    bw = [grid2.bits_and_weights(im, (grid2.BASE, grid2.ORI)) for im in queries]
    bd = np.array([grid2.bits(im, (grid2.BASE, grid2.ORI)) for im in db])
    want = grid2.query_weighted(np.array([b for b, _ in bw]), np.round(15 * np.array([w for _, w in bw])) / 15, bd)
    assert np.allclose(defaults.distances(ctx, ds, c), want, atol=2e-3)
    assert defaults.code_bytes(ctx, ds, built["two-scale 24x12 V weights"]) == 245
