"""Query weights of grid codes (issue 16, round 4c; docs/design.md "Building the round-4b
winner"): what a weighted code is, that every search path weighs the query's bits the
same way, and that the stored code and map files stay as they were."""

from __future__ import annotations

import numpy as np
import pytest

import hct
from hct import _core
from hct.pipeline import Settings
from hct.scene import SceneChangeDetector
from hct.sequence import UnitDistances

cv2 = pytest.importorskip("cv2")


def scenes(n: int, seed: int = 0, size=(96, 128)) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [cv2.GaussianBlur(rng.integers(0, 256, (*size, 3), dtype=np.uint8), (7, 7), 2.0) for _ in range(n)]


def test_a_weighted_code_is_the_plain_code_plus_weights():
    img = scenes(1)[0]
    q = hct.encode_image(img, kind="grid")
    plain = hct.encode_image(img, kind="grid", weights=False)
    assert q.weighted and not plain.weighted and q.weights is not None and plain.weights is None
    assert q == plain and hash(q) == hash(plain) and bytes(q) == bytes(plain)
    assert not hct.Code.from_bytes(bytes(q)).weighted  # the weights are never stored
    w = q.weights
    assert w.dtype == np.uint8 and w.shape == (q.total_bits,) and w.max() == 15 and int(w.sum()) == q.weight_total
    assert plain.weight_total == plain.total_bits
    assert q.without_weights() == q and not q.without_weights().weighted
    with pytest.raises(ValueError):
        w[0] = 1  # read-only


def test_a_gain_keeps_the_bits_and_the_weights():
    img = scenes(1, seed=4)[0]
    a = hct.encode_image(img, kind="grid")
    b = hct.encode_image(img.astype(np.uint16) * 3, kind="grid")
    assert a == b and np.array_equal(a.weights, b.weights)
    assert hct.query_similarity(a, b) == 1.0 and hct.query_distance(a, b) == 0


def test_query_distance_is_the_weight_of_the_differing_bits():
    a, b = (hct.encode_image(im, kind="grid") for im in scenes(2, seed=1))
    bits = lambda c: np.frombuffer("".join(c.bits).encode(), np.uint8) - 48  # noqa: E731
    want = int(a.weights[bits(a) != bits(b)].astype(int).sum())
    assert hct.query_distance(a, b) == want
    assert hct.query_similarity(a, b) == pytest.approx(1 - want / a.weight_total)
    # asymmetric: the other code's weights count when it is the query
    assert hct.query_distance(b, a) == int(b.weights[bits(a) != bits(b)].astype(int).sum())
    # a plain query: the plain distance and similarity
    p = a.without_weights()
    assert hct.query_distance(p, b) == hct.distance(a, b)
    assert hct.query_similarity(p, b) == hct.similarity(a, b)


def test_every_search_path_weighs_the_query_alike():
    db = [hct.encode_image(im, kind="grid", weights=False) for im in scenes(30, seed=2)]
    queries = [hct.encode_image(im, kind="grid") for im in scenes(4, seed=3)]
    index = hct.Index(db)
    unit = UnitDistances(db)
    for q in queries:
        want = np.array([hct.query_distance(q, c) for c in db])
        assert index.distances(q).tolist() == want.tolist()
        ids, d = index.search(q, k=5)
        order = sorted(zip(want.tolist(), range(len(db))))[:5]
        assert list(zip(d.tolist(), ids.tolist())) == order
        assert np.allclose(unit(q), [1 - hct.query_similarity(q, c) for c in db])
    ids, d = index.search_batch(queries, k=3)
    for row, q in enumerate(queries):
        assert ids[row].tolist() == index.search(q, k=3)[0].tolist()


def test_the_map_pipeline_uses_the_frame_at_hand_as_the_query():
    frames = scenes(12, seed=5)
    m = hct.build_map(frames, code="grid", criterion="distance", min_gap=1, loop_closure=False)
    assert dict(m.settings.code_options)["weights"] is True
    loaded = hct.Map.from_bytes(m.to_bytes())
    assert [n.code for n in loaded.nodes] == [n.code for n in m.nodes]
    assert not any(n.code.weighted for n in loaded.nodes)
    q = hct.encode_image(frames[3][::-1].copy(), kind="grid")
    loc = hct.Localizer(m, filter=None)
    _, scores = loc.scores(q)
    assert np.allclose(scores, [hct.query_similarity(q, n.code) for n in m.nodes])
    det = SceneChangeDetector(criterion="distance", min_similarity=0.8, min_gap=1)
    codes = [hct.encode_image(im, kind="grid") for im in frames[:4]]
    det.update(codes[0])
    for c in codes[1:]:
        assert det.signal(c) == (hct.query_similarity(c, det.node_code) < 0.8)
        det.update(c)


def test_settings_record_weights_and_old_grid_maps_load_plain():
    s = Settings(code="grid")
    assert dict(s.code_options)["weights"] is True and dict(s.code_options)["stat"] == "two-scale"
    assert dict(Settings(code="grid", code_options={"stat": "mean"}).code_options)["weights"] is False
    old = Settings.from_dict({"code": "grid", "code_options": {"cols": 24, "rows": 12, "planes": [[1, 0]],
                                                               "stat": "structure+colour", "scale": "auto"}})
    assert dict(old.code_options)["weights"] is False
    from hct.codes import encoder_for

    assert not encoder_for(old).encode(scenes(1)[0])[0].weighted


def test_bad_options_are_clear_errors():
    img = scenes(1)[0]
    with pytest.raises(ValueError, match="query weights are for the structure statistics"):
        hct.encode_image(img, kind="grid", stat="mean", weights=True)
    with pytest.raises(ValueError, match="weights must be"):
        hct.encode_image(img, kind="grid", weights="yes")
    with pytest.raises(ValueError, match="two-scale.*15 x 12 cells.*structure\\+colour"):
        hct.encode_image(img, kind="grid", cols=15, rows=12)
    with pytest.raises(ValueError, match="two-scale"):
        hct.encode_image(np.zeros((64, 256, 3), np.uint8), kind="panorama", stat="two-scale")
    assert not hct.encode_image(img, kind="grid", stat="mean").weighted  # "auto": off where there are none


def test_pickling_keeps_the_weights_and_bad_parts_are_refused():
    import pickle

    q = hct.encode_image(scenes(1, seed=6)[0], kind="grid")
    back = pickle.loads(pickle.dumps(q))
    assert back == q and back.weighted and np.array_equal(back.weights, q.weights)
    assert not pickle.loads(pickle.dumps(q.without_weights())).weighted
    with pytest.raises(ValueError, match="bit weights"):
        hct.Code._from_parts(bytes(q), bytes(10))
    with pytest.raises(ValueError, match="16 > 15"):
        hct.Code._from_parts(bytes(q), bytes([16]) * q.total_bits)
    with pytest.raises(ValueError, match="hull"):
        hct.Code._from_parts(bytes(hct.Code.from_bits(["0101"])), b"")
