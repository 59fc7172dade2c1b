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
def test_base_recipe_is_the_default_code_bit_for_bit(path):
    p = DATA / path
    p = sorted(x for x in p.iterdir() if x.suffix in (".jpg", ".png"))[7] if p.is_dir() else p
    img = cv2.imread(str(p))
    assert np.array_equal(grid2.bits(img, (grid2.BASE, grid2.ORI)), core_bits(img))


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
    assert grid2.n_bytes((grid2.BASE, grid2.ORI)) == len(bytes(hct.encode_image(img, kind="grid"))) == 213
    assert all(grid2.n_bytes(p) <= 256 for p in grid2.recipes().values())
