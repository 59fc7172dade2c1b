"""The grid kind's scene-change threshold (docs/design.md, "The grid kind's scene-change
threshold"): the rule's levels on codes of known distances, and on the real runs the
rule gives the library's default, and `hct map` on an ordinary camera's run makes a
map of several nodes, not one."""

from __future__ import annotations

import numpy as np
import pytest
from realdata import DATA, needs

import hct
from hct.eval import map_threshold as mt
from hct.eval.common import Context
from hct.scene import DEFAULT_MIN_SIMILARITY


def test_levels_of_a_drifting_run():
    # code i differs from code 0 in its first 10 i bits: consecutive codes 10 bits apart
    # (similarity 0.99), codes g apart 10 g bits (1 - g / 100)
    rng = np.random.default_rng(0)
    base = rng.integers(0, 2, 1000)
    codes = []
    for i in range(60):
        b = base.copy()
        b[: 10 * i] ^= 1
        codes.append(hct.Code.from_bits(["".join(map(str, b))]))
    s, u, gap = mt.levels(codes)
    # 60 codes: pairs 50..59 apart, 10, 9, .., 1 of them; the median (28th of 55) is 53 apart
    assert gap == 50 and s == pytest.approx(0.99) and u == pytest.approx(0.47)


@pytest.mark.slow
@needs("pepper", "offlinetest", "imgs")
@needs("corridor", "ref")
@needs("nordland", "summer")
@needs("pepper", "tmap")
def test_rule_gives_the_library_default(tmp_path):
    res = mt.choose(Context(data_dir=DATA, img_dir=tmp_path, quick=False))
    assert len(res["rows"]) == 5
    assert res["value"] == DEFAULT_MIN_SIMILARITY["grid"]


@needs("pepper", "offlinetest", "imgs")
def test_pepper_run_makes_a_map_of_places():
    m = hct.build_map(str(DATA / "pepper" / "offlinetest" / "imgs"))
    # 322 frames of a robot's drive: measured 18 nodes (0.58 gave 1)
    assert m.settings.code == "grid"
    assert 8 <= len(m.nodes) <= 80, len(m.nodes)
