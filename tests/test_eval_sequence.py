"""hct.eval.sequence: the known-place metrics, the SeqSLAM matcher and the matrix route, on hand-made cases."""

from __future__ import annotations

import numpy as np

import hct
from hct.eval.sequence import average_precision, matrix_sequence, patch_normalised, pr_curve, recall_at_full_precision
from hct.localize import Localizer
from hct.pipeline import FrameCode, Settings
from hct.topomap import build_map


def test_recall_at_full_precision_and_average_precision():
    conf = [0.9, 0.8, 0.7, 0.6, 0.5]
    ok = [True, True, False, True, False]
    assert recall_at_full_precision(conf, ok) == 2 / 5
    assert recall_at_full_precision([0.9, 0.9, 0.1], [True, False, True]) == 0.0  # a tie with a wrong one
    assert recall_at_full_precision(conf, [True] * 5) == 1.0
    p, r = pr_curve(conf, ok)
    assert p.tolist() == [1.0, 1.0, 2 / 3, 0.75, 0.6] and r[-1] == 3 / 5
    assert abs(average_precision(conf, ok) - (1 + 1 + 0.75) / 3) < 1e-12


def test_patch_normalised_blocks_have_zero_mean_unit_std():
    rng = np.random.default_rng(0)
    v = patch_normalised(rng.integers(0, 255, (96, 128, 3), dtype=np.uint8)).reshape(4, 8, 8, 8)
    assert np.allclose(v.mean(axis=(1, 3)), 0) and np.allclose(v.std(axis=(1, 3)), 1)
    assert not patch_normalised(np.full((32, 64), 7, np.uint8)).any()  # flat: zeros, not NaN


def test_matrix_route_equals_the_localizer():
    rng = np.random.default_rng(1)
    codes = [hct.Code.from_bits(["".join(rng.choice(["0", "1"], size=32))]) for _ in range(30)]
    s = Settings(code="hull", layers=1)
    m = build_map([FrameCode(i, c) for i, c in enumerate(codes)], settings=s, criterion="distance", min_similarity=0.8)
    queries = [codes[j] for j in (3, 4, 5, 7, 9, 9, 10, 12)]
    recs = Localizer(m, filter="sequence", length=4).localize_codes(queries, settings=s)
    D = np.array([[1 - hct.similarity(q, c) for c in codes] for q in queries])
    assert matrix_sequence(D, m, 4) == [r.map_frame for r in recs]
