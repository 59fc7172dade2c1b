"""Degenerate and hostile inputs: too few points, coincident and collinear points, grids,
non-finite values, wrong shapes and types, huge inputs, extreme magnitudes, the
non-free SURF detector, and a real catadioptric image. Rules: docs/design.md."""

from __future__ import annotations

import itertools
import random
import warnings

import numpy as np
import pytest

import hct

import reference as R
from realdata import DATA, require

CATADIOPTRIC = DATA / "catadioptric" / "example.jpg"


def enc(pos, s=None, layers="all"):
    pos = np.asarray(pos, dtype=np.float64).reshape(-1, 2)
    s = np.arange(len(pos), dtype=np.float64) if s is None else np.asarray(s, dtype=np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hct.FlatStrengthWarning)
        return hct.encode(pos, strength=s, layers=layers)


def idx(code):
    return [[int(i) for i in ix] for ix in (code.indices or ())]


def assert_zero_layers(code):
    assert code.num_layers == 0
    assert code.bits == () and code.lengths == () and code.total_bits == 0
    assert bytes(code) == bytes([0x48, 0x01, 0x00])


# --------------------------------------------------------------------------- too few / degenerate


@pytest.mark.parametrize("n", [0, 1, 2])
def test_zero_one_two_points_have_no_layers(n):
    pos = np.array([[0.0, 0.0], [5.0, 3.0]])[:n]
    for layers in (1, 2, "all"):
        assert_zero_layers(enc(pos, layers=layers))


def test_empty_inputs_of_every_kind():
    assert_zero_layers(hct.encode([]))
    assert_zero_layers(hct.encode(np.empty((0, 2))))
    assert_zero_layers(hct.encode(np.empty((0, 2)), strength=[]))
    assert_zero_layers(hct.encode([], None, strength="norm"))


def test_empty_image_gives_no_keypoints_and_an_empty_code():
    kps, desc = hct.extract(np.zeros((64, 64), np.uint8))
    assert len(kps) == 0 and (desc is None or len(desc) == 0)
    assert_zero_layers(hct.encode(kps, desc))
    assert_zero_layers(hct.encode(kps, None))


@pytest.mark.parametrize("n", [3, 10, 1000])
def test_all_identical_points_have_no_layers(n):
    assert_zero_layers(enc(np.full((n, 2), 7.25), np.random.default_rng(n).uniform(size=n)))


def test_two_distinct_sites_have_no_layers():
    pos = np.array([[1, 1], [1, 1], [1, 1], [4, 2], [4, 2]], float)
    assert_zero_layers(enc(pos))


@pytest.mark.parametrize(
    "pos",
    [
        [[x, 3] for x in range(10)],  # horizontal
        [[3, y] for y in range(10)],  # vertical
        [[x, x] for x in range(10)],  # diagonal
        [[2 * t, -3 * t + 1] for t in range(-20, 20)],  # exact rational slope
        [[0, 0], [1, 1], [1, 1], [5, 5], [0, 0], [3, 3]],  # with duplicates
        [[0.5 * t, 0.25 * t] for t in range(2000)],  # many
    ],
    ids=["horizontal", "vertical", "diagonal", "slope", "duplicates", "many"],
)
def test_all_collinear_points_have_no_layers(pos):
    # Documented (design.md, Layers): a segment has no interior and no rotation-stable
    # cyclic order, so collinear remainders belong to no layer.
    pos = np.asarray(pos, float)
    rng = np.random.default_rng(0)
    for layers in (1, 2, "all"):
        assert_zero_layers(enc(rng.permutation(pos), rng.uniform(size=len(pos)), layers))


def test_collinear_remainder_after_a_layer_is_dropped():
    outer = [[0, 0], [10, 0], [10, 10], [0, 10]]
    inner = [[2, 5], [5, 5], [8, 5], [3, 5]]
    code = enc(outer + inner, [1, 2, 3, 4, 5, 6, 7, 8])
    assert code.lengths == (4,)
    assert idx(code) == [[0, 1, 2, 3]]


@pytest.mark.parametrize("k", range(2, 10))
def test_integer_grid_peels_into_rings(k):
    # A k x k grid: ring i is the square of side k-1-2i (every boundary point is in
    # the layer), 4*(k-1-2i) points; an odd k leaves the single centre, no layer.
    g = np.array([[x, y] for y in range(k) for x in range(k)], float)
    rng = np.random.default_rng(k)
    perm = rng.permutation(len(g))
    pos, s = g[perm], rng.uniform(size=len(g))
    code = enc(pos, s)
    assert code.num_layers == k // 2
    assert code.lengths == tuple(4 * (k - 1 - 2 * i) for i in range(k // 2))
    c = (k - 1) / 2
    for i, ix in enumerate(idx(code)):
        ring = pos[ix]
        cheb = np.max(np.abs(ring - c), axis=1)
        assert np.all(cheb == c - i)
        # starts at the top-left corner of the ring and goes right first
        assert ring[0].tolist() == [i, i] and ring[1].tolist() == [i + 1, i]
        assert code.bits[i] == R.layer_bits(s[ix])
    assert sum(code.lengths) == (k * k if k % 2 == 0 else k * k - 1)


def test_large_integer_grid_is_fast_and_ringed():
    k = 316  # ~100,000 points, 158 rings: the boundary-points rule keeps this O(N * rings)
    g = np.array([[x, y] for y in range(k) for x in range(k)], float)
    code = enc(g, np.random.default_rng(1).uniform(size=len(g)))
    assert code.num_layers == 158
    assert code.lengths[:3] == (4 * 315, 4 * 313, 4 * 311)
    assert code.lengths[-1] == 4


# --------------------------------------------------------------------------- coincident keypoints


def keypoint(x, y, response, size=3.0):
    import cv2

    return cv2.KeyPoint(float(x), float(y), size, response=float(response))


def test_sift_like_coincident_keypoints_strongest_represents_the_site():
    # Three orientations at (0,0), two at (10,10): one site each, with the maximum
    # response; the representative is the strongest keypoint.
    kps = [
        keypoint(0, 0, 0.1), keypoint(10, 0, 0.5), keypoint(0, 0, 0.9), keypoint(10, 10, 0.2),
        keypoint(0, 10, 0.3), keypoint(0, 0, 0.4), keypoint(10, 10, 0.7), keypoint(5, 5, 1.0),
    ]
    code = hct.encode(kps, layers="all")
    # sites clockwise from (0,0): (0,0) 0.9 [kp 2], (10,0) 0.5 [1], (10,10) 0.7 [6], (0,10) 0.3 [4]
    # bits: 0.9>=0.3 ->1, 0.5<0.9 ->0, 0.7>=0.5 ->1, 0.3<0.7 ->0
    assert idx(code) == [[2, 1, 6, 4]]
    assert code.bits == ("1010",)
    for perm in itertools.islice(itertools.permutations(range(len(kps))), 0, None, 997):
        shuffled = [kps[i] for i in perm]
        c2 = hct.encode(shuffled, layers="all")
        assert c2 == code and c2.bits == code.bits
        # the same keypoint objects represent the sites
        assert [[perm[i] for i in ix] for ix in idx(c2)] == idx(code)


def test_coincident_ties_go_to_the_lowest_index():
    pos = np.array([[0, 0], [0, 0], [10, 0], [0, 10], [0, 0]], float)
    code = enc(pos, [5, 5, 1, 2, 5])
    assert idx(code) == [[0, 2, 3]]
    assert code.bits == R.encode(pos, [5, 5, 1, 2, 5])[0]


def test_coincident_means_bit_identical():
    # Positions one ulp apart are different sites (no epsilon).
    x = np.nextafter(10.0, 11.0)
    pos = np.array([[0, 0], [10, 0], [x, 0], [10, 10], [0, 10]], float)
    code = enc(pos)
    assert code.lengths == (5,)
    assert idx(code) == [[0, 1, 2, 3, 4]]


# --------------------------------------------------------------------------- non-finite values


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", [0, 3])
def test_non_finite_positions_are_rejected_naming_the_index(bad, where):
    pos = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [5, 5]], float)
    pos[where, where % 2] = bad
    with pytest.raises(ValueError, match=rf"keypoint {where}\b"):
        hct.encode(pos, strength=np.ones(5))


def test_non_finite_keypoint_position_is_rejected():
    kps = [keypoint(0, 0, 1), keypoint(10, 0, 2), keypoint(float("nan"), 5, 3)]
    with pytest.raises(ValueError, match=r"keypoint 2\b"):
        hct.encode(kps)


def test_nan_strength_is_rejected_naming_the_index():
    pos = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    with pytest.raises(ValueError, match=r"keypoint 2\b"):
        hct.encode(pos, strength=[1, 2, np.nan, 4])
    kps = [keypoint(0, 0, 1), keypoint(10, 0, float("nan")), keypoint(0, 10, 3)]
    with pytest.raises(ValueError, match=r"keypoint 1\b"):
        hct.encode(kps)


# --------------------------------------------------------------------------- shapes, types, options

SQ = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)


@pytest.mark.parametrize(
    "positions,strength",
    [
        (np.zeros((3, 3)), np.ones(3)),
        (np.zeros(4), np.ones(4)),
        (np.zeros((2, 2, 2)), np.ones(2)),
        (np.array([["a", "b"]]), np.ones(1)),
        (np.zeros((3, 2), complex), np.ones(3)),
        (np.array([[0, 0], [1, 0], [0, 1]], dtype=object), np.ones(3)),
        ([[1, 2], [3]], np.ones(2)),
        ("abc", np.ones(3)),
        (None, np.ones(1)),
        (5, np.ones(1)),
        (SQ, np.ones(3)),  # too few strengths
        (SQ, np.ones(5)),  # too many
        (SQ, np.ones((4, 1))),  # wrong shape
        (SQ, np.array(["a", "b", "c", "d"])),
        (SQ, 5.0),
        (SQ, "bogus"),
        (SQ, "response"),  # no cv2.KeyPoint to take a response from
    ],
)
def test_wrong_shapes_and_types_raise_value_or_type_error(positions, strength):
    with pytest.raises((ValueError, TypeError)):
        hct.encode(positions, strength=strength)


def test_mixed_keypoints_and_tuples_rejected():
    with pytest.raises(TypeError):
        hct.encode([keypoint(0, 0, 1), (1.0, 2.0)])


@pytest.mark.parametrize(
    "desc",
    [np.ones((3, 8)), np.ones(4), np.array([["a"] * 2] * 4), 5],
    ids=["rows", "1d", "strings", "scalar"],
)
def test_bad_descriptors_raise(desc):
    with pytest.raises((ValueError, TypeError)):
        hct.encode(SQ, desc, strength="norm")


def test_descriptors_none():
    kps = [keypoint(x, y, r) for (x, y), r in zip(SQ, [1, 3, 2, 4])]
    assert hct.encode(kps, None).bits == ("0101",)
    with pytest.warns(hct.FlatStrengthWarning):  # all sizes 3.0: flat
        assert hct.encode(kps, None, strength="size").bits == ("1111",)
    with pytest.raises(ValueError, match="descriptors"):
        hct.encode(kps, None, strength="norm")


@pytest.mark.parametrize("layers,exc", [(0, ValueError), (-1, ValueError), ("x", ValueError), ("ALL", ValueError),
                                        (1.5, TypeError), (True, TypeError), (None, TypeError)])
def test_bad_layers_raise(layers, exc):
    with pytest.raises(exc):
        hct.encode(SQ, strength=[1, 2, 3, 4], layers=layers)


def test_layers_numpy_int_accepted():
    assert hct.encode(SQ, strength=[1, 3, 2, 4], layers=np.int64(1)).bits == ("0101",)


def test_integer_and_float32_inputs_accepted():
    p = np.array([[0, 0], [4, 0], [0, 3]])
    for dt in (np.int32, np.int64, np.float32, np.uint16):
        assert hct.encode(p.astype(dt), strength=np.array([1, 2, 3], dt)).bits == ("011",)


def test_norm_of_unit_descriptors_warns_flat():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(4, 64)).astype(np.float32)
    d /= np.linalg.norm(d, axis=1, keepdims=True)  # SURF/KAZE-style: unit length
    with pytest.warns(hct.FlatStrengthWarning, match="layer"):
        hct.encode(SQ, d, strength="norm")


def test_distinct_strengths_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", hct.FlatStrengthWarning)
        hct.encode(SQ, np.diag([1.0, 2.0, 3.0, 4.0]), strength="norm")
        hct.encode(SQ, strength=[1, 3, 2, 4])


def test_bad_code_and_index_arguments():
    with pytest.raises(TypeError):
        hct.Code.from_bits("0101")
    with pytest.raises(TypeError):
        hct.Code.from_bits([1, 0])
    with pytest.raises(TypeError):
        hct.Code.from_bytes("H\x01\x00")
    with pytest.raises(TypeError):
        hct.distance("01", "10")
    idx_ = hct.Index([hct.Code.from_bits(["01"])])
    with pytest.raises(ValueError, match="k must be at least 0"):
        idx_.search(hct.Code.from_bits(["0"]), -1)
    with pytest.raises(ValueError, match="k must be at least 0"):
        idx_.search_batch([hct.Code.from_bits(["0"])], -3)
    with pytest.raises(TypeError):
        idx_.search_batch([1], 1)
    with pytest.raises(IndexError):
        idx_[1]


# --------------------------------------------------------------------------- big inputs


@pytest.fixture(scope="module")
def hundred_thousand():
    rng = np.random.default_rng(100_000)
    return rng.uniform(0, 640, (100_000, 2)), rng.uniform(0, 1, 100_000)


def check_layers_partition(code, n):
    seen = [i for ix in idx(code) for i in ix]
    assert len(seen) == len(set(seen)) == code.total_bits <= n
    assert all(L >= 3 for L in code.lengths)
    assert all(0 <= i < n for i in seen)


def test_100k_points_two_layers(hundred_thousand):
    pos, s = hundred_thousand
    code = hct.encode(pos, strength=s, layers=2)
    assert code.num_layers == 2
    check_layers_partition(code, len(pos))
    # the outer layer is the hull: every point on its inner side (exact test in the reference)
    outer = pos[idx(code)[0]]
    ipos = R.exact_integer_coords(np.vstack([outer, pos]))
    hull, rest = ipos[: len(outer)], ipos[len(outer):]
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        assert np.all(R.orient(a, b, rest) >= 0)


def test_100k_points_all_layers(hundred_thousand):
    # Completes (no crash, bounded time: O(N log N + N * layers), seconds here); the
    # first two layers are the two-layer code.
    pos, s = hundred_thousand
    code = hct.encode(pos, strength=s, layers="all")
    assert code.num_layers > 100
    check_layers_partition(code, len(pos))
    two = hct.encode(pos, strength=s, layers=2)
    assert code.bits[:2] == two.bits and idx(code)[:2] == idx(two)
    assert hct.distance(code, code) == 0


# --------------------------------------------------------------------------- magnitudes

BASE = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [5, 5], [3, 7], [6, 2], [2, 3]], float)
BASE_S = [1, 3, 2, 4, 0, 5, 7, 6]


@pytest.mark.parametrize("scale", [2.0**990, 2.0**-990, 2.0**1000, 2.0**-1000])
def test_power_of_two_scaling_to_huge_and_tiny_is_exact(scale):
    # Scaling by a power of two is exact (normal range), so the code must not change.
    want = enc(BASE, BASE_S)
    got = enc(BASE * scale, BASE_S)
    assert got.bits == want.bits and idx(got) == idx(want)


@pytest.mark.parametrize("scale", [1e300, 1e-300, 1e200, 1e-200])
def test_huge_and_tiny_coordinates_agree_with_reference(scale):
    pos = BASE * scale
    got = enc(pos, BASE_S)
    want_bits, want_idx = R.encode(pos, BASE_S, None)
    assert got.bits == want_bits and tuple(map(tuple, idx(got))) == want_idx
    assert got.num_layers >= 1


def test_random_huge_coordinates_agree_with_reference():
    rng = np.random.default_rng(5)
    for scale in (1e300, 1e-300):
        pos = rng.uniform(-1, 1, (60, 2)) * scale
        s = rng.uniform(size=60)
        got = enc(pos, s)
        assert got.bits == R.encode(pos, s, None)[0]


def _encode_or_fail(pos, s):
    try:
        return enc(pos, s)
    except BaseException as e:  # pyo3's PanicException is a BaseException
        if type(e).__name__ == "PanicException":
            pytest.fail(f"Rust panic: {e}")
        raise


def test_mixed_magnitudes_within_2_500_agree_with_reference():
    # design.md: positions are scaled by one power of two so that the largest is near 1;
    # predicates are exact for coordinates within a factor 2^500 of the largest.
    pos = np.array([[0, 0], [2.0**-400, 0], [0, 2.0**-400], [1, 1], [1, 0]])
    got = enc(pos, np.arange(5.0))
    assert tuple(map(tuple, idx(got))) == ((0, 1, 4, 3, 2),) == R.encode(pos, np.arange(5.0), None)[1]
    assert got.bits == ("01100",)
    rng = np.random.default_rng(3)
    small = rng.uniform(-1, 1, (30, 2)) * 1e-100  # a tiny cluster ...
    big = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * 1e30  # ... inside a huge square: 1e130 ~ 2^432
    pos = np.vstack([big, small])
    s = rng.uniform(size=len(pos))
    assert enc(pos, s).bits == R.encode(pos, s, None)[0]


MIXED = [
    # (points, exact layer order) -- earlier core builds broke the partition on these
    # (a site listed twice in one layer) or panicked on subnormals.
    ([[0, 0], [0, 1], [0, 2.0**-126], [2.0**-1022, 0]], ((0, 3, 1, 2),)),
    ([[0, 0], [2.0**-600, 0], [0, 2.0**-600], [1, 1], [1, 0]], ((0, 1, 4, 3, 2),)),
    ([[0, 0], [1e-300, 0], [0, 1e-300], [1e300, 1e300], [1e300, 0]], ((0, 1, 4, 3, 2),)),
    ([[0, 0], [5e-324, 0], [0, 5e-324]], ((0, 1, 2),)),
    ([[0, 0], [1e-310, 0], [0, 1e-310], [1e-310, 1e-310]], ((0, 1, 3, 2),)),
]


@pytest.mark.parametrize("pts,want", MIXED, ids=["2^-1022", "2^-600", "1e-300..1e300", "5e-324", "1e-310"])
def test_extreme_dynamic_range_and_subnormals_are_exact(pts, want):
    # design.md: any finite doubles, subnormals included (big-integer predicates when
    # the coordinates span more than 2^400).
    pos = np.array(pts, float)
    s = np.arange(float(len(pos)))
    got = _encode_or_fail(pos, s)
    flat = [i for ix in idx(got) for i in ix]
    assert len(flat) == len(set(flat)) <= len(pos)  # a partition (Eq. 1)
    assert tuple(map(tuple, idx(got))) == want == R.encode(pos, s, None)[1]
    assert got.bits == R.encode(pos, s, None)[0]


def test_subnormal_positions():
    pos = BASE * 1e-310  # all subnormal: scaled exactly by a power of two
    assert _encode_or_fail(pos, BASE_S).bits == R.encode(pos, BASE_S, None)[0]
    assert _encode_or_fail(BASE * 2.0**-1070, BASE_S).bits == R.encode(BASE * 2.0**-1070, BASE_S, None)[0]


def test_random_wide_range_coordinates_agree_with_reference():
    rng = np.random.default_rng(1074)
    for _ in range(40):
        n = int(rng.integers(3, 20))
        e = rng.integers(-1074, 1023, (n, 2)).astype(float)
        pos = rng.choice([-1.0, 1.0], (n, 2)) * rng.uniform(1, 2, (n, 2)) * 2.0**e
        pos[rng.uniform(size=(n, 2)) < 0.2] = 0.0
        s = rng.integers(0, 4, n).astype(float)
        got = _encode_or_fail(pos, s)
        want_bits, want_idx = R.encode(pos, s, None)
        assert got.bits == want_bits and tuple(map(tuple, idx(got))) == want_idx


# --------------------------------------------------------------------------- detectors


def test_surf_is_unavailable_on_the_pip_build():
    with pytest.raises(hct.DetectorUnavailableError) as info:
        hct.extract(np.zeros((64, 64), np.uint8), detector="surf")
    msg = str(info.value)
    assert "OPENCV_ENABLE_NONFREE" in msg
    for free in ("kaze", "akaze", "sift", "orb"):
        assert f"'{free}'" in msg
    assert isinstance(info.value, RuntimeError)


def test_unknown_detector_is_a_value_error():
    with pytest.raises(ValueError, match="unknown detector"):
        hct.extract(np.zeros((64, 64), np.uint8), detector="harris")


# --------------------------------------------------------------------------- real image


@pytest.fixture(scope="module")
def catadioptric_sift():
    require(CATADIOPTRIC)
    import cv2

    img = cv2.imread(str(CATADIOPTRIC))
    assert img is not None
    kps, desc = hct.extract(img, detector="sift")
    return kps, desc


def test_real_image_has_coincident_sift_keypoints(catadioptric_sift):
    kps, _ = catadioptric_sift
    pos = np.array([k.pt for k in kps])
    assert len(kps) > 500
    assert len(np.unique(pos, axis=0)) < len(kps)  # SIFT: one keypoint per orientation


def test_real_image_encode_agrees_with_reference(catadioptric_sift):
    kps, desc = catadioptric_sift
    pos = np.array([k.pt for k in kps], np.float64)
    resp = np.array([k.response for k in kps], np.float64)
    code = hct.encode(kps, desc, layers=3)
    bits, ix = R.encode(pos, resp, 3)
    assert code.num_layers == 3
    assert code.bits == bits and tuple(map(tuple, idx(code))) == ix
    # every reported keypoint is the strongest at its position
    for layer in idx(code):
        for i in layer:
            same = np.flatnonzero((pos == pos[i]).all(axis=1))
            assert resp[i] == resp[same].max()
            assert i == min(j for j in same if resp[j] == resp[same].max())


def test_real_image_shuffle_invariance(catadioptric_sift):
    kps, desc = catadioptric_sift
    code = hct.encode(kps, desc, layers="all")
    rnd = random.Random(1739)
    for _ in range(3):
        perm = list(range(len(kps)))
        rnd.shuffle(perm)
        shuffled = [kps[i] for i in perm]
        c2 = hct.encode(shuffled, desc[perm], layers="all")
        assert c2 == code and c2.bits == code.bits
        for a, b in zip(idx(code), idx(c2)):
            assert [kps[i].pt for i in a] == [shuffled[j].pt for j in b]
