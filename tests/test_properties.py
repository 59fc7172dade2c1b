"""Property tests (hypothesis): the Rust core against the independent reference
(tests/reference.py), and the invariances the design promises (docs/design.md)."""

from __future__ import annotations

import itertools
import math
import os
import pickle
import warnings

import numpy as np
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import hct
from hct import Code

import reference as R

# Modest defaults keep the suite fast; HCT_HYPOTHESIS_SCALE=20 runs 20x more examples.
_SCALE = float(os.environ.get("HCT_HYPOTHESIS_SCALE", "1"))
SETTINGS = settings(deadline=None, max_examples=int(120 * _SCALE), suppress_health_check=[HealthCheck.too_slow])
FEW = settings(deadline=None, max_examples=int(50 * _SCALE), suppress_health_check=[HealthCheck.too_slow])

CENTRE = (320.0, 240.0)  # image centre of a 640x480 frame


def quiet_encode(pos, strength, layers=2):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hct.FlatStrengthWarning)
        return hct.encode(np.asarray(pos, dtype=np.float64).reshape(-1, 2), strength=strength, layers=layers)


def layer_indices(code):
    return tuple(tuple(int(i) for i in ix) for ix in (code.indices or ()))


# --------------------------------------------------------------------------- strategies

# Small integer grids: many coincident points, collinear runs, ties -- the hard cases.
def _grid(min_size):
    return st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=min_size, max_size=40)


# Dyadic points (multiples of 1/8) in a 640x480 image: exact under quarter rotations.
def _dyadic(min_size):
    return st.lists(
        st.tuples(st.integers(0, 640 * 8), st.integers(0, 480 * 8)).map(lambda t: (t[0] / 8, t[1] / 8)),
        min_size=min_size,
        max_size=40,
    )


# Arbitrary finite doubles of moderate size (hypothesis likes 0, subnormals and
# boundary values), and doubles of any magnitude (design.md: exact for any finite
# doubles, big-integer predicates beyond a 2^400 range).
def _floats(min_size):
    f = st.floats(-1e6, 1e6, allow_nan=False)
    return st.lists(st.tuples(f, f), min_size=min_size, max_size=30)


def _wide(min_size):
    f = st.floats(allow_nan=False, allow_infinity=False)
    return st.lists(st.tuples(f, f), min_size=min_size, max_size=20)


# Mostly sets big enough to have layers, sometimes tiny ones (0, 1, 2 points...).
grid_points = st.one_of(_grid(0), _grid(8), _grid(8))
dyadic_points = st.one_of(_dyadic(0), _dyadic(8), _dyadic(8))
float_points = st.one_of(_floats(0), _floats(8), _floats(8))
wide_points = st.one_of(_wide(0), _wide(8))
any_points = st.one_of(grid_points, dyadic_points, float_points, wide_points)
layer_choice = st.sampled_from([1, 2, 3, "all"])


@st.composite
def points_and_strengths(draw, points=any_points):
    pts = draw(points)
    n = len(pts)
    kind = draw(st.sampled_from(["ties", "floats"]))
    if kind == "ties":
        s = draw(st.lists(st.integers(0, 4), min_size=n, max_size=n))
    else:
        s = draw(st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=n, max_size=n))
    return np.array(pts, dtype=np.float64).reshape(-1, 2), np.array(s, dtype=np.float64)


bits = st.text(alphabet="01", max_size=40)
codes = st.lists(bits, max_size=3)
long_codes = st.lists(st.text(alphabet="01", min_size=50, max_size=100), max_size=3)


def rotate_code(c, shifts):
    return [R.rotate(x, s % len(x)) if x else x for x, s in zip(c, shifts)]


@st.composite
def equal_length_codes(draw, count=3):
    lengths = draw(st.lists(st.integers(0, 24), max_size=3))
    return [[draw(st.text(alphabet="01", min_size=L, max_size=L)) for L in lengths] for _ in range(count)]


# --------------------------------------------------------------------------- encode vs reference


@SETTINGS
@given(points_and_strengths(), layer_choice)
@example((np.array([[0, 0], [10, 0], [10, 10], [0, 10], [5, 5]], float), np.array([1, 3, 2, 4, 0.0])), 2)
def test_encode_agrees_with_reference(ps, layers):
    pos, s = ps
    code = quiet_encode(pos, s, layers)
    want_bits, want_idx = R.encode(pos, s, None if layers == "all" else layers)
    assert code.bits == want_bits
    assert layer_indices(code) == want_idx
    assert code.lengths == tuple(len(b) for b in want_bits)
    assert code.ranks == R.ranks(want_bits)


# --------------------------------------------------------------------------- invariances of encode


@SETTINGS
@given(points_and_strengths(), layer_choice, st.randoms(use_true_random=False))
def test_shuffling_keypoints_gives_the_same_code(ps, layers, rnd):
    pos, s = ps
    perm = list(range(len(pos)))
    rnd.shuffle(perm)
    perm = np.array(perm, dtype=np.int64)
    a = quiet_encode(pos, s, layers)
    b = quiet_encode(pos[perm], s[perm], layers)
    assert a == b
    assert a.bits == b.bits and hash(a) == hash(b)
    # The same sites, in the same order (the representative of a coincident group may be
    # another keypoint at the same position when strengths tie, so compare positions).
    for ia, ib in zip(layer_indices(a), layer_indices(b)):
        assert pos[list(ia)].tolist() == pos[perm[list(ib)]].tolist()


def rot90_about(pos, k, centre):
    """Exact rotation by k*90 degrees about ``centre`` (for dyadic/integer inputs)."""
    cx, cy = centre
    x, y = pos[:, 0] - cx, pos[:, 1] - cy
    for _ in range(k % 4):
        x, y = -y, x
    return np.stack([x + cx, y + cy], axis=1)


def assert_layers_are_cyclic_rotations(a, b):
    assert a.lengths == b.lengths
    for x, y in zip(a.bits, b.bits):
        assert len(x) == len(y) and y in x + x
    for ix, iy in zip(layer_indices(a), layer_indices(b)):
        assert any(iy == ix[r:] + ix[:r] for r in range(len(ix)))
    assert hct.distance(a, b) == 0


@SETTINGS
@given(points_and_strengths(st.one_of(grid_points, dyadic_points)), st.integers(1, 3), layer_choice)
def test_exact_quarter_rotations_about_the_image_centre(ps, k, layers):
    # Integer and 1/8-dyadic coordinates below 2^13: subtracting the centre, negating
    # and adding it back is exact in float64, so the rotated set is exactly congruent.
    pos, s = ps
    rot = rot90_about(pos, k, CENTRE)
    assert np.array_equal(rot90_about(rot, 4 - k, CENTRE), pos)  # the rotation really is exact
    a, b = quiet_encode(pos, s, layers), quiet_encode(rot, s, layers)
    assert_layers_are_cyclic_rotations(a, b)


@SETTINGS
@given(points_and_strengths(st.one_of(float_points, wide_points)), st.integers(1, 3), layer_choice)
def test_exact_quarter_rotations_of_arbitrary_doubles_about_the_origin(ps, k, layers):
    # (x, y) -> (-y, x) is exact for every double: image centre at the origin.
    pos, s = ps
    rot = rot90_about(pos, k, (0.0, 0.0))
    a, b = quiet_encode(pos, s, layers), quiet_encode(rot, s, layers)
    assert_layers_are_cyclic_rotations(a, b)


def general_position(pos, tol):
    """Every pair farther apart than tol and every triple's |cross| above tol."""
    n = len(pos)
    if n < 3:
        return False
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    if np.min(d[np.triu_indices(n, 1)]) <= tol:
        return False
    i, j, k = np.array(list(itertools.combinations(range(n), 3))).T
    a, b, c = pos[i], pos[j], pos[k]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    return bool(np.min(np.abs(cross)) > tol)


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.integers(3, 24), st.floats(0, 2 * math.pi), layer_choice)
def test_arbitrary_angle_rotation_in_general_position(seed, n, angle, layers):
    # A rotation by an arbitrary angle is rounded (error ~1e-13 px here). The hull
    # structure can only change if a triple is within that error of collinear, or two
    # points within it of coinciding; so we keep only point sets whose every triple has
    # |cross| > 1e-6 px^2 and every pair is > 1e-6 px apart -- 1e4 times the worst
    # rounding effect on a cross product of coordinates < 1000 px -- and reject the rest
    # with assume (degenerate inputs are covered exactly by the quarter-turn tests).
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 640, (n, 2))
    s = rng.integers(0, 5, n).astype(float)
    assume(general_position(pos, 1e-6))
    c, si = math.cos(angle), math.sin(angle)
    x, y = pos[:, 0] - CENTRE[0], pos[:, 1] - CENTRE[1]
    rot = np.stack([c * x - si * y + CENTRE[0], si * x + c * y + CENTRE[1]], axis=1)
    assume(general_position(rot, 1e-6))
    a, b = quiet_encode(pos, s, layers), quiet_encode(rot, s, layers)
    assert_layers_are_cyclic_rotations(a, b)


@SETTINGS
@given(points_and_strengths(st.one_of(grid_points, dyadic_points)), st.integers(-1000, 1000), layer_choice)
def test_power_of_two_scaling_gives_the_same_code(ps, k, layers):
    # Grid and 1/8-dyadic coordinates lie in [2^-3, 2^13] (or are 0); times 2^k for
    # |k| <= 1000 they stay normal doubles, so the scaling is exact: same geometry,
    # same layers, same start vertex.
    pos, s = ps
    scaled = pos * 2.0**k
    assert np.array_equal(scaled / 2.0**k, pos)
    a, b = quiet_encode(pos, s, layers), quiet_encode(scaled, s, layers)
    assert a.bits == b.bits and layer_indices(a) == layer_indices(b)


@SETTINGS
@given(points_and_strengths(st.one_of(grid_points, dyadic_points)),
       st.integers(-2**20, 2**20), st.integers(-2**20, 2**20), layer_choice)
def test_exact_translation_gives_the_same_code(ps, dx, dy, layers):
    # Integer translations of 1/8-dyadic points below 2^21 are exact in float64, and a
    # translation changes neither orientation nor which vertex is topmost.
    pos, s = ps
    moved = pos + np.array([dx, dy], float)
    assert np.array_equal(moved - np.array([dx, dy], float), pos)
    a, b = quiet_encode(pos, s, layers), quiet_encode(moved, s, layers)
    assert a.bits == b.bits and layer_indices(a) == layer_indices(b)


float32_positive = st.floats(min_value=2.0**-30, max_value=2.0**30, width=32, allow_subnormal=False)


@SETTINGS
@given(
    st.one_of(grid_points, float_points),
    st.data(),
    float32_positive,
    layer_choice,
)
def test_positive_gain_on_strengths_gives_the_same_code(pts, data, gain, layers):
    # Strengths and gain are float32 values (24-bit significands) in [2^-30, 2^30]: a
    # product of two of them has at most 48 significant bits and an exponent far from
    # overflow/underflow, so s * gain is exact in float64. Exact multiplication by a
    # positive constant preserves every comparison s_p < s_{p-1}, hence every bit.
    n = len(pts)
    s = np.array(data.draw(st.lists(st.one_of(float32_positive, st.just(0.0)), min_size=n, max_size=n)), np.float64)
    pos = np.array(pts, np.float64).reshape(-1, 2)
    scaled = s * np.float64(gain)
    assert np.array_equal(scaled / np.float64(gain), s)  # exactness of the products
    a, b = quiet_encode(pos, s, layers), quiet_encode(pos, scaled, layers)
    assert a == b and a.bits == b.bits
    assert layer_indices(a) == layer_indices(b)


# --------------------------------------------------------------------------- distance


@SETTINGS
@given(codes, codes)
def test_distance_and_align_agree_with_reference(a, b):
    A, B = Code.from_bits(a), Code.from_bits(b)
    want = R.layer_distances(a, b)
    al = hct.align(A, B)
    assert [x[0] for x in al] == want
    assert hct.distance(A, B) == sum(want)
    # the reported shifts realise the distance
    for (d, sa, sb), (x, y) in zip(al, R._pairs(a, b)):
        if x and y:
            m = min(len(x), len(y))
            rx, ry = R.rotate(x, sa), R.rotate(y, sb)
            assert 0 <= sa < len(x) and 0 <= sb < len(y)
            assert d == abs(len(x) - len(y)) + sum(p != q for p, q in zip(rx[:m], ry[:m]))


@FEW
@given(long_codes, long_codes)
def test_distance_of_long_layers_agrees_with_reference(a, b):
    # > 64 bits per layer: the general (multi-word) path of the core.
    A, B = Code.from_bits(a), Code.from_bits(b)
    assert [x[0] for x in hct.align(A, B)] == R.layer_distances(a, b)
    assert hct.psi(A, B) == R.psi(a, b)
    # Psi of long layers has > 53 bits: Phi must still be the correctly rounded quotient.
    assert hct.phi(A, B) == R.phi(a, b)


@SETTINGS
@given(codes, codes)
def test_distance_is_symmetric_and_bounded(a, b):
    A, B = Code.from_bits(a), Code.from_bits(b)
    d = hct.distance(A, B)
    assert d == hct.distance(B, A)
    pairs = R._pairs(a, b)
    assert sum(abs(len(x) - len(y)) for x, y in pairs) <= d <= sum(max(len(x), len(y)) for x, y in pairs)
    # the documented lower bound: rank difference
    assert d >= sum(abs(x.count("1") - y.count("1")) for x, y in pairs)


@SETTINGS
@given(equal_length_codes())
def test_triangle_inequality_for_equal_lengths(abc):
    a, b, c = (Code.from_bits(x) for x in abc)
    assert hct.distance(a, c) <= hct.distance(a, b) + hct.distance(b, c)
    for x, y, z in zip(*abc):
        assert R.layer_distance(x, z) <= R.layer_distance(x, y) + R.layer_distance(y, z)


@SETTINGS
@given(codes, codes, st.lists(st.integers(0, 100), min_size=3, max_size=3), st.lists(st.integers(0, 100), min_size=3, max_size=3))
def test_distance_is_invariant_to_rotating_either_code(a, b, ra, rb):
    A, B = Code.from_bits(a), Code.from_bits(b)
    A2, B2 = Code.from_bits(rotate_code(a, ra)), Code.from_bits(rotate_code(b, rb))
    d = hct.distance(A, B)
    assert hct.distance(A2, B) == d and hct.distance(A, B2) == d and hct.distance(A2, B2) == d
    assert hct.similarity(A2, B2) == hct.similarity(A, B)
    assert hct.psi(A2, B2) == hct.psi(A, B)


@SETTINGS
@given(st.data(), st.lists(st.integers(1, 30), min_size=1, max_size=3))
def test_distance_zero_iff_rotation(data, lengths):
    a = [data.draw(st.text(alphabet="01", min_size=L, max_size=L)) for L in lengths]
    if data.draw(st.booleans()):
        b = rotate_code(a, data.draw(st.lists(st.integers(0, 100), min_size=len(a), max_size=len(a))))
    else:
        b = [data.draw(st.text(alphabet="01", min_size=L, max_size=L)) for L in lengths]
    is_rotation = all(y in x + x for x, y in zip(a, b))
    assert (hct.distance(Code.from_bits(a), Code.from_bits(b)) == 0) == is_rotation


@SETTINGS
@given(codes, codes)
def test_similarity_in_unit_interval_and_agrees(a, b):
    A, B = Code.from_bits(a), Code.from_bits(b)
    sim = hct.similarity(A, B)
    assert 0.0 <= sim <= 1.0
    assert sim == R.similarity(a, b)
    assert hct.similarity(A, A) == 1.0


# --------------------------------------------------------------------------- paper statistics


@SETTINGS
@given(codes, codes)
def test_statistics_agree_with_reference(a, b):
    A, B = Code.from_bits(a), Code.from_bits(b)
    assert A.ranks == R.ranks(a)
    # Eq. 6 is a float product; the reference is exact then rounded once: a few ulp.
    assert math.isclose(hct.rank_product(A), R.rank_product(a), rel_tol=1e-14, abs_tol=0.0)
    # Omega = sqrt(|x|) amplifies an ulp of x near 0 (x ~ 1e-17 -> Omega ~ 3e-9), so
    # compare Omega^2 with the exact |phi_b^2 - phi_a^2| to a few ulp of the terms.
    exact_sq = abs(R.rank_product_exact(b) ** 2 - R.rank_product_exact(a) ** 2)
    assert math.isclose(hct.omega(A, B) ** 2, float(exact_sq), rel_tol=1e-12, abs_tol=1e-15)
    assert hct.omega(A, B) == hct.omega(B, A)
    # Psi is an exact integer: equal, not close.
    p = hct.psi(A, B)
    assert isinstance(p, int)
    assert p == R.psi(a, b)
    assert p == hct.psi(B, A)
    # Phi: exact fraction, correctly rounded once (design.md) -- so equal, not close.
    assert hct.phi(A, B) == R.phi(a, b)
    assert hct.is_scene_change(A, B, 0.75, 0.25) == (hct.omega(A, B) >= 0.75 and hct.phi(A, B) >= 0.25)


# --------------------------------------------------------------------------- Index


@FEW
@given(st.lists(codes, min_size=0, max_size=25), st.lists(codes, min_size=1, max_size=4), st.data())
def test_index_search_equals_brute_force(stored, queries, data):
    n = len(stored)
    idx = hct.Index([Code.from_bits(c) for c in stored])
    assert len(idx) == n
    for q in queries:
        k = data.draw(st.integers(1, n + 2))
        ids, dists = idx.search(Code.from_bits(q), k)
        want_ids, want_d = R.knn(stored, q, k)
        assert ids.tolist() == want_ids
        assert dists.tolist() == want_d
    k = data.draw(st.integers(1, n + 2))
    bids, bd = idx.search_batch([Code.from_bits(q) for q in queries], k)
    assert bids.shape == bd.shape == (len(queries), min(k, n))
    for row, q in enumerate(queries):
        ids, dists = idx.search(Code.from_bits(q), k)
        assert bids[row].tolist() == ids.tolist() and bd[row].tolist() == dists.tolist()


@FEW
@given(st.lists(codes, min_size=1, max_size=10), codes)
def test_index_add_matches_constructor(stored, q):
    a = hct.Index([Code.from_bits(c) for c in stored])
    b = hct.Index([])
    for c in stored:
        b.add(Code.from_bits(c))
    assert len(a) == len(b) and all(a[i] == b[i] for i in range(len(a)))
    ra, rb = a.search(Code.from_bits(q), 5), b.search(Code.from_bits(q), 5)
    assert ra[0].tolist() == rb[0].tolist() and ra[1].tolist() == rb[1].tolist()


# --------------------------------------------------------------------------- serialisation


@SETTINGS
@given(st.lists(st.text(alphabet="01", max_size=150), max_size=4))
def test_bytes_and_pickle_round_trip(c):
    code = Code.from_bits(c)
    data = bytes(code)
    back = Code.from_bytes(data)
    assert back == code and back.bits == tuple(c)
    assert pickle.loads(pickle.dumps(code)) == code
    # size: 2 header bytes + LEB128 count + LEB128 lengths + packed bits
    leb = lambda v: max(1, (v.bit_length() + 6) // 7)
    assert len(data) == 2 + leb(len(c)) + sum(leb(len(x)) for x in c) + (sum(map(len, c)) + 7) // 8


@FEW
@given(points_and_strengths(), layer_choice)
def test_encoded_codes_round_trip(ps, layers):
    pos, s = ps
    code = quiet_encode(pos, s, layers)
    assert Code.from_bytes(bytes(code)) == code
    assert pickle.loads(pickle.dumps(code)).bits == code.bits
