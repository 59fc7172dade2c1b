"""hct.localize: exact rules, the HMM filter, settings checks, frame handling."""

from __future__ import annotations

import dataclasses

import math

import cv2
import numpy as np
import pytest

import hct
from hct.io import FrameSkippedWarning
from hct.localize import HMMFilter, Localizer, Recognitions
from hct.pipeline import FrameCode, Settings, SettingsMismatchError
from hct.topomap import build_map


def random_code(rng, layers=None, lo=0, hi=24):
    n = int(rng.integers(1, 4)) if layers is None else layers
    return hct.Code.from_bits(["".join(rng.choice(["0", "1"], size=rng.integers(lo, hi + 1))) for _ in range(n)])


def map_of(codes, settings=None, **kw):
    """One node per code (the distance criterion with an unreachable threshold)."""
    m = build_map(codes, settings=settings or Settings(code="hull"), criterion="distance", min_similarity=1.1, min_gap=1, **kw)
    assert len(m) == len(codes)
    return m


@pytest.fixture(scope="module")
def random_map():
    rng = np.random.default_rng(0)
    # Short layers make equal distances (ties) common, so tie-breaking is exercised.
    codes = [random_code(rng, hi=10) for _ in range(40)]
    return map_of(codes), rng


def test_hamming_rule_equals_brute_force(random_map):
    m, rng = random_map
    queries = [random_code(rng, hi=10) for _ in range(150)] + list(m.codes[:5])
    loc = Localizer(m, k=5)
    results = loc.localize_codes(queries, settings=m.settings)
    ties = 0
    for q, r in zip(queries, results):
        sims = [hct.similarity(q, c) for c in m.codes]
        brute = sorted(range(len(m)), key=lambda j: (-sims[j], j))
        assert r.node == brute[0] and r.raw_node == brute[0]
        assert r.top_k == tuple((j, sims[j]) for j in brute[:5])  # exact floats
        assert r.score == max(sims)
        assert r.label is None and r.true_label is None
        ties += sims[brute[0]] == sims[brute[1]]
    assert ties > 5  # the tie-break by node id was really tested


def test_paper_rule_equals_brute_force(random_map):
    m, rng = random_map
    queries = [random_code(rng, hi=10) for _ in range(100)]
    loc = Localizer(m, rule="paper", k=4)
    for q, r in zip(queries, loc.localize_codes(queries, settings=m.settings)):
        key = {j: (hct.psi(q, c), hct.distance(q, c), j) for j, c in enumerate(m.codes)}
        brute = sorted(range(len(m)), key=key.__getitem__)
        assert [j for j, _ in r.top_k] == brute[:4]
        scores = [s for _, s in r.top_k]
        assert all(0.0 <= s <= 1.0 for s in scores)
        assert scores == sorted(scores, reverse=True)
        psi0 = key[brute[0]][0]
        assert r.score == pytest.approx(max(0.0, 1.0 - math.log2(1 + psi0) / max(q.total_bits, 1)))


def test_paper_score_is_one_for_identical_codes():
    rng = np.random.default_rng(3)
    codes = [random_code(rng, layers=2, lo=5) for _ in range(6)]
    m = map_of(codes)
    for i, r in enumerate(Localizer(m, rule="paper").localize_codes(codes, settings=m.settings)):
        assert hct.psi(codes[i], m.codes[r.node]) == 0
        assert r.score == 1.0


def test_scores_method_matches_similarity(random_map):
    m, rng = random_map
    q = random_code(rng)
    order, scores = Localizer(m).scores(q)
    assert scores.tolist() == [hct.similarity(q, c) for c in m.codes]
    assert sorted(order.tolist()) == list(range(len(m)))


def test_k_is_capped_and_validated():
    m = map_of([hct.Code.from_bits(["01"]), hct.Code.from_bits(["0011"])])
    r = Localizer(m, k=10).localize_codes([hct.Code.from_bits(["01"])], settings=m.settings)[0]
    assert len(r.top_k) == 2
    for kw in ({"k": 0}, {"k": 1.5}, {"rule": "cosine"}, {"filter": "kalman"}):
        with pytest.raises(ValueError):
            Localizer(m, **kw)
    with pytest.raises(TypeError):
        Localizer("map.hctmap")


# --------------------------------------------------------------------------- HMM
def separated_codes(n, seed, min_distance_sim=0.7):
    rng = np.random.default_rng(seed)
    codes = []
    while len(codes) < n:
        c = random_code(rng, layers=2, lo=12, hi=20)
        if all(hct.similarity(c, d) < min_distance_sim for d in codes):
            codes.append(c)
    return codes


def test_hmm_fixes_isolated_wrong_frames():
    codes = separated_codes(6, seed=1)
    m = map_of(codes, settings=Settings(code="hull", layers=2))
    assert m.edges == ((0, 1), (1, 2), (2, 3), (3, 4), (4, 5))
    truth = [node for node in range(6) for _ in range(8)]
    # Glitches towards nodes that are not neighbours of the true one.
    glitches = {4: 4, 12: 5, 21: 0, 30: 1, 37: 2, 45: 1}
    seq = [FrameCode(i, codes[glitches.get(i, t)], label=str(t)) for i, t in enumerate(truth)]
    m_labels = map_of(codes, settings=Settings(code="hull", layers=2))
    raw = Localizer(m_labels).localize_codes(seq, settings=m.settings)
    assert [r.node for r in raw] == [glitches.get(i, t) for i, t in enumerate(truth)]
    filt = Localizer(m_labels, filter="hmm").localize_codes(seq, settings=m.settings)
    assert [r.node for r in filt] == truth
    assert [r.raw_node for r in filt] == [r.node for r in raw]
    for r in filt:
        assert 0.0 <= r.score <= 1.0 and r.score == r.top_k[0][1]
        assert sum(s for _, s in r.top_k) <= 1.0 + 1e-9


def test_hmm_is_causal_and_restarts_per_run():
    codes = separated_codes(5, seed=2)
    m = map_of(codes)
    rng = np.random.default_rng(7)
    seq = [codes[i] for i in rng.integers(0, 5, 30)]
    loc = Localizer(m, filter="hmm")
    full = loc.localize_codes(seq, settings=m.settings)
    prefix = loc.localize_codes(seq[:17], settings=m.settings)
    assert prefix == full[:17]
    assert loc.localize_codes(seq, settings=m.settings) == full  # fresh belief each run
    # Online use: step() keeps the belief between calls.
    loc.reset()
    assert [loc.step(c) for c in seq[:17]] == [dataclasses.replace(r, frame=0) for r in prefix]


def test_hmm_transition_keeps_probability_mass():
    f = HMMFilter(5, [(0, 1), (1, 2), (3, 4)], p_stay=0.6, p_jump=0.1, beta=3.0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        f.belief = rng.dirichlet(np.ones(5))
        assert f.predict().sum() == pytest.approx(1.0)
    alone = HMMFilter(1, [], p_stay=0.5, p_jump=0.1)
    assert alone.step([0.3]).tolist() == [1.0]
    with pytest.raises(ValueError):
        HMMFilter(3, [], p_stay=0.9, p_jump=0.2)
    with pytest.raises(ValueError):
        HMMFilter(3, [], beta=-1)
    with pytest.raises(ValueError):
        f.step([0.1, 0.2])


def test_hmm_with_zero_beta_follows_the_prior_only():
    codes = separated_codes(3, seed=4)
    m = map_of(codes)
    # With beta=0 the observations carry no weight: from a uniform start, the node
    # with the most neighbours (1) wins every time.
    res = Localizer(m, filter="hmm", beta=0.0).localize_codes([codes[0]] * 4, settings=m.settings)
    assert [r.node for r in res] == [1, 1, 1, 1]


# --------------------------------------------------------------------------- settings and frames
def test_mismatched_settings_are_refused():
    m = map_of([hct.Code.from_bits(["0101", "11"])], settings=Settings(code="hull", detector="sift", layers=2))
    loc = Localizer(m)
    codes = [hct.Code.from_bits(["0101", "11"])]
    for other, fields in [
        (Settings(code="hull", detector="orb", layers=2), "detector"),
        (Settings(code="hull", detector="sift", layers=3), "layers"),
        (Settings(code="hull", detector="sift", strength="size"), "strength"),
    ]:
        with pytest.raises(SettingsMismatchError, match=fields):
            loc.localize_codes(codes, settings=other)
    with pytest.raises(SettingsMismatchError) as err:
        loc.localize_codes(codes, settings=Settings(code="hull", detector="akaze", strength="norm", layers=1))
    assert err.value.fields == ("detector", "strength", "layers")
    with pytest.raises(TypeError, match="settings"):
        loc.localize_codes(codes, settings=None)
    with pytest.raises(TypeError, match="settings"):
        loc.localize(codes)
    assert len(loc.localize_codes(codes, settings=Settings(code="hull", detector="sift", layers=2))) == 1


def textured(seed, shape=(120, 160)):
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (shape[0] // 6, shape[1] // 6)).astype(np.uint8)
    return cv2.resize(small, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)


def test_localize_images_uses_the_map_settings_and_skips_unreadable(tmp_path):
    imgs = [textured(i) for i in range(4)]
    m = build_map(imgs, code="hull", detector="orb", criterion="distance", min_similarity=1.1, min_gap=1)
    assert m.settings.image_size == (160, 120)
    big = [cv2.resize(im, (320, 240), interpolation=cv2.INTER_CUBIC) for im in imgs]
    missing = str(tmp_path / "gone.png")
    with pytest.warns(FrameSkippedWarning):
        res = Localizer(m).localize([imgs[2], None, missing, imgs[0], big[1]])
    assert isinstance(res, Recognitions)
    assert [r.frame for r in res] == [0, 3, 4]
    assert res.frames_read == 3 and res.frames_skipped == 2
    assert [s[0] for s in res.skipped] == [1, 2]
    assert [r.node for r in res][:2] == [2, 0]
    assert res[0].score == 1.0
    # The large frame was resized to the map's 160x120 before detection.
    small_again = cv2.resize(big[1], (160, 120), interpolation=cv2.INTER_AREA)
    kps, desc = hct.extract(small_again, detector="orb")
    order, scores = Localizer(m).scores(hct.encode(kps, desc))
    assert res[2].node == int(order[0]) and res[2].score == scores[order[0]]


def test_localize_missing_folder(tmp_path):
    m = map_of([hct.Code.from_bits(["0101"])])
    with pytest.raises(FileNotFoundError):
        Localizer(m).localize(tmp_path / "no_such_run")


def test_true_labels_and_accuracy():
    codes = separated_codes(3, seed=5)
    fcs = [FrameCode(i, c, label=lab) for i, (c, lab) in enumerate(zip(codes, ["a", "b", "c"]))]
    m = map_of(fcs)
    query = [FrameCode(10, codes[0], label="a", timestamp=5.0, pose=(1.0, 2.0, 3.0)),
             FrameCode(11, codes[1], label="c"), FrameCode(12, codes[2])]
    res = Localizer(m).localize_codes(query, settings=m.settings)
    assert [r.label for r in res] == ["a", "b", "c"]
    assert [r.true_label for r in res] == ["a", "c", None]
    assert [r.correct for r in res] == [True, False, None]
    assert res.label_accuracy() == 0.5
    assert res[0].timestamp == 5.0 and res[0].pose == (1.0, 2.0, 3.0) and res[0].frame == 10


def test_localize_iter_streams():
    codes = separated_codes(3, seed=6)
    m = map_of(codes)
    loc = Localizer(m, filter="hmm")
    it = loc.localize_iter(iter(codes * 2), settings=m.settings)
    first = next(it)
    assert first.node == 0
    rest = list(it)
    assert [r.node for r in [first] + rest] == [r.node for r in loc.localize_codes(codes * 2, settings=m.settings)]
