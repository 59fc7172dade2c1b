"""Exact known values of the public API: Table II test vectors, hand-computed encodes,
distances, similarities, paper statistics, the binary form and its decoding errors,
and the Index. Definitions: docs/design.md."""

from __future__ import annotations

import math
import pickle
from fractions import Fraction

import numpy as np
import pytest

import hct
from hct import Code

import reference as R

C = Code.from_bits

# Table II row (h), (i), (k) of the paper: code, total bits, rank / total bits.
TABLE_II = [
    ("cloudy", "0110000011010110100010", 9, 22, 0.41),
    ("sunny", "01101010110110010110", 11, 20, 0.55),
    ("night", "10101001110100011011", 11, 20, 0.55),
]


# --------------------------------------------------------------------------- Table II


@pytest.mark.parametrize("name,bits,rank,length,ratio", TABLE_II)
def test_table_ii_rank_and_ratio(name, bits, rank, length, ratio):
    code = C([bits])
    assert code.bits == (bits,)
    assert code.ranks == (rank,)
    assert code.lengths == (length,)
    assert code.total_bits == length
    assert code.num_layers == 1
    assert round(code.ranks[0] / code.total_bits, 2) == ratio
    # Eq. 6 for a one-layer code is the same ratio, exactly rank / length.
    assert hct.rank_product(code) == rank / length
    assert R.ranks(code.bits) == (rank,)


def test_table_ii_binary_form_is_exact():
    # 22 bits: 'H', version 1, one layer, length 22, then 0110_0000 1101_0110 1000_10(00).
    assert bytes(C(["0110000011010110100010"])) == bytes([0x48, 0x01, 0x01, 22, 0x60, 0xD6, 0x88])


def test_table_ii_pairwise_distances_match_reference():
    codes = [C([b]) for _, b, *_ in TABLE_II]
    for a in codes:
        for b in codes:
            assert hct.distance(a, b) == R.distance(a.bits, b.bits)
            assert hct.distance(a, b) == hct.distance(b, a)
    # sunny vs night: equal lengths, so it is the min-rotation Hamming distance.
    s, n = TABLE_II[1][1], TABLE_II[2][1]
    brute = min(sum(x != y for x, y in zip(s, n[r:] + n[:r])) for r in range(len(n)))
    assert hct.distance(codes[1], codes[2]) == brute


# --------------------------------------------------------------------------- encode by hand


SQUARE = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [5, 5]], float)


def test_square_with_centre_point_clockwise_from_topmost():
    # Topmost vertex (0,0) first, then clockwise as seen on screen (y down):
    # (10,0) right, (10,10) down-right, (0,10). Strengths 1,3,2,4 around the hull:
    # B0: 1 < 4 -> 0, B1: 3 >= 1 -> 1, B2: 2 < 3 -> 0, B3: 4 >= 2 -> 1.
    code = hct.encode(SQUARE, strength=[1, 3, 2, 4, 0], layers=2)
    assert code.bits == ("0101",)
    assert code.num_layers == 1  # the lone centre point is no layer
    assert [list(ix) for ix in code.indices] == [[0, 1, 2, 3]]


def test_square_input_order_does_not_matter_and_start_is_topmost():
    perm = [4, 2, 0, 3, 1]
    code = hct.encode(SQUARE[perm], strength=np.array([1, 3, 2, 4, 0.0])[perm], layers=2)
    assert code.bits == ("0101",)
    # indices refer to the permuted input: (0,0) is now keypoint 2, (10,0) is 4, ...
    assert [list(ix) for ix in code.indices] == [[2, 4, 1, 3]]


def test_topmost_tie_is_broken_by_smallest_x():
    # Two vertices share the smallest y; the one with the smaller x starts the layer.
    pts = np.array([[8, 0], [2, 0], [10, 6], [0, 6]], float)
    code = hct.encode(pts, strength=[4, 1, 2, 3], layers=1)
    # order: (2,0) s=1, (8,0) s=4, (10,6) s=2, (0,6) s=3
    # B: 1<3 ->0, 4>=1 ->1, 2<4 ->0, 3>=2 ->1
    assert [list(ix) for ix in code.indices] == [[1, 0, 2, 3]]
    assert code.bits == ("0101",)


def test_equal_strengths_give_ones():
    # Eq. 3: a tie is "otherwise" -> 1.
    with pytest.warns(hct.FlatStrengthWarning):
        code = hct.encode(SQUARE[:4], strength=[2, 2, 2, 2])
    assert code.bits == ("1111",)


def test_two_layers_hand_example():
    outer = [[0, 0], [20, 0], [20, 20], [0, 20]]
    inner = [[10, 4], [16, 14], [4, 14]]  # a triangle inside; topmost (10,4)
    pts = np.array(outer + inner, float)
    s = [5, 1, 7, 3, 2, 9, 4]
    code = hct.encode(pts, strength=s, layers=2)
    # outer 5,1,7,3: 5>=3 ->1, 1<5 ->0, 7>=1 ->1, 3<7 ->0
    # inner clockwise on screen from (10,4): (16,14) then (4,14): 2,9,4: 2<4 ->0, 9>=2 ->1, 4<9 ->0
    assert code.bits == ("1010", "010")
    assert [list(ix) for ix in code.indices] == [[0, 1, 2, 3], [4, 5, 6]]
    assert code.lengths == (4, 3) and code.ranks == (2, 1) and code.total_bits == 7
    one = hct.encode(pts, strength=s, layers=1)
    assert one.bits == ("1010",)


def test_points_on_hull_edges_are_part_of_the_layer_in_edge_order():
    # 3x3 grid: the 8 boundary points form layer 1, ordered along the edges; the centre
    # alone is degenerate.
    pts = np.array([[x, y] for y in range(3) for x in range(3)], float)
    s = np.arange(9, dtype=float)
    code = hct.encode(pts, strength=s, layers="all")
    order = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
    want = [int(np.flatnonzero((pts == p).all(axis=1))[0]) for p in order]
    assert [list(ix) for ix in code.indices] == [want]
    assert code.bits == (R.layer_bits(s[want]),)


def test_layer_traversal_is_clockwise_on_screen():
    rng = np.random.default_rng(7)
    pts = rng.uniform(0, 100, (50, 2))
    code = hct.encode(pts, strength=rng.uniform(size=50), layers=3)
    for ix in code.indices:
        p = pts[np.asarray(ix)]
        a, b, c = p, np.roll(p, -1, axis=0), np.roll(p, -2, axis=0)
        cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        assert np.all(cross > 0)
        # starts at the topmost vertex
        top = np.lexsort((p[:, 0], p[:, 1]))[0]
        assert top == 0


def test_cv2_keypoints_use_response_by_default_and_size_on_request():
    import cv2

    kps = [cv2.KeyPoint(float(x), float(y), size, response=r)
           for (x, y), r, size in zip(SQUARE[:4], [1, 3, 2, 4], [4, 3, 2, 1])]
    assert hct.encode(kps).bits == ("0101",)
    # sizes 4,3,2,1: 4>=1 ->1, 3<4 ->0, 2<3 ->0, 1<2 ->0
    assert hct.encode(kps, strength="size").bits == ("1000",)
    desc = np.array([[1, 0], [3, 0], [2, 0], [4, 0]], np.float32)
    assert hct.encode(kps, desc, strength="norm").bits == ("0101",)


# --------------------------------------------------------------------------- distance


@pytest.mark.parametrize(
    "a,b,d",
    [
        ("0011", "0101", 2),
        ("0001", "0111", 2),
        ("0110", "1100", 0),  # a rotation
        ("01", "0110", 2),  # 2 surplus bits, the arc "01" matches
        ("", "101", 3),  # empty vs n bits -> n
        ("", "", 0),
        ("1111", "0000", 4),
        ("10", "01", 0),
    ],
)
def test_layer_distance_hand_values(a, b, d):
    assert hct.distance(C([a]), C([b])) == d
    assert hct.distance(C([b]), C([a])) == d
    assert R.layer_distance(a, b) == d


@pytest.mark.parametrize("pos", [0, 3, 11, 22])
@pytest.mark.parametrize("bit", "01")
def test_one_inserted_bit_gives_distance_one(pos, bit):
    a = TABLE_II[0][1]
    b = a[:pos] + bit + a[pos:]
    assert hct.distance(C([a]), C([b])) == 1
    assert hct.distance(C([b]), C([a])) == 1


def test_missing_layer_counts_as_empty():
    a, b = C(["0101", "110"]), C(["0101"])
    assert hct.distance(a, b) == 3
    assert hct.distance(C([]), a) == 7
    assert [x[0] for x in hct.align(a, b)] == [0, 3]


def test_align_shifts_realise_the_distance():
    a, b = C(["0110000011010110100010", "0111"]), C(["01101010110110010110", "110"])
    al = hct.align(a, b)
    assert len(al) == 2
    for (d, sa, sb), x, y in zip(al, a.bits, b.bits):
        m = min(len(x), len(y))
        rx, ry = R.rotate(x, sa), R.rotate(y, sb)
        assert d == abs(len(x) - len(y)) + sum(p != q for p, q in zip(rx[:m], ry[:m]))
        assert d == R.layer_distance(x, y)
    assert sum(x[0] for x in al) == hct.distance(a, b)


# --------------------------------------------------------------------------- similarity


def test_similarity_hand_values_and_bounds():
    a = C(["0101"])
    assert hct.similarity(a, a) == 1.0
    assert hct.similarity(C(["0101"]), C(["0011"])) == 0.5
    assert hct.similarity(C(["0000"]), C(["1111"])) == 0.0
    assert hct.similarity(C([]), C([])) == 1.0
    assert hct.similarity(C(["0"]), C([])) == 0.0
    # distance 1 (inserted bit) over max length 23 on one layer
    x = TABLE_II[0][1]
    assert hct.similarity(C([x]), C([x + "1"])) == 1 - 1 / 23
    # two layers: distances 0 + 3 over 4 + 3
    assert hct.similarity(C(["0101", "110"]), C(["1010"])) == 1 - 3 / 7


# --------------------------------------------------------------------------- paper statistics


def test_rank_product_and_omega_hand_values():
    assert hct.rank_product(C(["0110", "111"])) == 0.5
    assert hct.rank_product(C(["0110", "100"])) == pytest.approx(1 / 6, rel=1e-15)
    assert hct.rank_product(C([])) == 0.0
    prev, cur = C(["0110"]), C(["1111"])
    assert hct.omega(prev, cur) == pytest.approx(math.sqrt(0.75), rel=1e-15)
    # absolute value: defined when the older frame has the larger rank product
    assert hct.omega(cur, prev) == pytest.approx(math.sqrt(0.75), rel=1e-15)
    assert hct.omega(prev, prev) == 0.0


def test_psi_phi_hand_values_without_ties():
    # '1' against '100': the only optimal alignment puts '1' on b[0]: |1 - 0b100| = 3.
    a, b = C(["1"]), C(["100"])
    assert hct.psi(a, b) == 3 and hct.psi(b, a) == 3
    assert hct.phi(a, b) == 3 / (2**1 + 2**3)
    # identical codes
    t = C([TABLE_II[0][1], "0111"])
    assert hct.psi(t, t) == 0 and hct.phi(t, t) == 0.0
    # a missing layer is an empty layer: value 0 against the smallest rotation
    # '0000011010110100010011' (from the run of five zeros) = 109843, and '0111' = 7
    assert int("0000011010110100010011", 2) == 109843
    assert hct.psi(C([]), t) == hct.psi(t, C([])) == 109843 * 7 == R.psi((), t.bits)
    assert hct.phi(C([]), t) == 109843 * 7 / ((1 + 2**22) + (1 + 2**4))
    assert hct.psi(C([]), C([])) == 0 and hct.phi(C([]), C([])) == 0.0
    assert hct.psi(C(["0110"]), C(["1001", "011"])) == 0 * 3
    assert isinstance(hct.psi(a, b), int)


def test_psi_is_an_exact_big_integer():
    # 80-bit layers: far beyond float precision; all alignments are equivalent here.
    y, z = "0" * 80, "1" * 80
    p = hct.psi(C([z]), C([y]))
    assert isinstance(p, int)
    assert p == R.psi([z], [y]) == 2**80 - 1
    # two layers multiply: (2^80 - 1) * (2^70 - 1), exactly
    p2 = hct.psi(C([z, "1" * 70]), C([y, "0" * 70]))
    assert p2 == (2**80 - 1) * (2**70 - 1)


def test_psi_minimises_over_all_optimal_alignments():
    # Every alignment of '1000' with '0000' has distance 1; the smallest |value_a -
    # value_b| over all optimal (s, r) is |0b0001 - 0| = 1. Taking the first code
    # unrotated would give 8 and make Psi depend on the rotation and argument order.
    assert hct.psi(C(["1000"]), C(["0000"])) == 1
    assert hct.psi(C(["0001"]), C(["0000"])) == 1
    assert hct.psi(C(["0000"]), C(["1000"])) == 1
    x = "1" + "0" * 79  # 80 bits: best rotation is 0...01, so Psi = 1, not 2^79
    assert hct.psi(C([x]), C(["0" * 80])) == 1
    a, b = "0110001000", "0011001101"
    assert R.psi([a], [b]) == 9
    assert hct.psi(C([a]), C([b])) == 9
    assert hct.psi(C([b]), C([a])) == 9


def test_psi_phi_two_layers_hand():
    # layers: '11' vs '00' -> |3 - 0| = 3 for every alignment (no tie ambiguity);
    # '01' vs '01' -> 0 for the aligned rotation.
    a, b = C(["01", "11"]), C(["01", "00"])
    assert hct.psi(a, b) == 0
    a, b = C(["11", "11"]), C(["00", "10"])
    # layer 0: 3; layer 1: '11' vs '10' distance 1 everywhere; |3 - 2| = 1 or |3 - 1| = 2 -> 1
    assert R.psi(a.bits, b.bits) == 3
    assert hct.psi(a, b) == 3
    assert hct.phi(a, b) == hct.psi(a, b) / ((4 + 4) + (4 + 4))


def test_phi_sums_over_all_layers_missing_ones_count_as_empty():
    a, b = C(["0110"]), C(["0101", "1" * 60])
    den = (2**4 + 2**4) + (2**0 + 2**60)
    assert hct.phi(a, b) == float(Fraction(hct.psi(a, b), den))


def test_phi_is_correctly_rounded():
    # Psi and the denominator are exact doubles here, so Phi must be their IEEE quotient;
    # an earlier core build truncated to ~64 bits and rounded again (1 ulp low).
    a = C(["0011111001010101001011001111010011100111001001"])
    b = C(["101101000101000101101100111110111"])
    p = hct.psi(a, b)
    den = 2**46 + 2**33
    assert p == 34264262688675
    assert hct.phi(a, b) == float(Fraction(p, den)) == p / den == 0.4868650272262584


def test_is_scene_change_needs_both_conditions():
    prev, cur = C(["0000000000"]), C(["1111111111"])  # Omega 1, Phi 1023/2048
    om, ph = hct.omega(prev, cur), hct.phi(prev, cur)
    assert om >= 0.75 and ph >= 0.25
    assert hct.is_scene_change(prev, cur, 0.75, 0.25)
    assert not hct.is_scene_change(prev, cur, om + 1e-9, 0.0)  # Omega too small
    assert not hct.is_scene_change(prev, cur, 0.0, ph + 1e-9)  # Phi too small
    assert hct.is_scene_change(prev, cur, om, ph)  # >= on both
    assert not hct.is_scene_change(prev, prev, 0.75, 0.25)


# --------------------------------------------------------------------------- Code type


def test_code_value_semantics():
    a = C(["0101", "110"])
    b = C(["0101", "110"])
    assert a == b and hash(a) == hash(b)
    assert a != C(["1010", "110"])  # a rotation is not ==, only distance 0
    assert hct.distance(a, C(["1010", "011"])) == 0
    assert a != C(["0101"])
    assert a != "0101"
    assert len({a, b, C(["1"])}) == 2
    assert a.lengths == (4, 3) and a.ranks == (2, 2) and a.num_layers == 2 and a.total_bits == 7
    assert a.indices is None  # codes built from bits have no keypoints
    assert C([]).num_layers == 0 and C([]).bits == ()


def test_encoded_code_equals_code_from_its_bits():
    code = hct.encode(SQUARE, strength=[1, 3, 2, 4, 0])
    assert code == C(list(code.bits))
    assert hash(code) == hash(C(list(code.bits)))


@pytest.mark.parametrize("bad", [["01a"], ["2"], [" 0"]])
def test_from_bits_rejects_non_binary(bad):
    with pytest.raises(ValueError):
        C(bad)


def test_pickle_round_trip():
    code = hct.encode(SQUARE, strength=[1, 3, 2, 4, 0])
    for c in (code, C([]), C(["", "1"]), C(["01" * 100, "1"])):
        back = pickle.loads(pickle.dumps(c))
        assert back == c and back.bits == c.bits and hash(back) == hash(c)


# --------------------------------------------------------------------------- binary form


def test_binary_form_size_two_layers_40_bits_is_10_bytes():
    code = C(["0110000011010110100010", "011010101101100101"])
    assert code.total_bits == 40
    data = bytes(code)
    assert len(data) == 2 + 1 + 2 + 5 == 10
    assert data[:5] == bytes([0x48, 0x01, 0x02, 22, 18])
    assert Code.from_bytes(data) == code


def test_binary_form_leb128_lengths():
    code = C(["1" * 200])  # 200 = 0xC8 -> LEB128 0xC8 0x01
    data = bytes(code)
    assert data[:4] == bytes([0x48, 0x01, 0x01, 0xC8]) and data[4] == 0x01
    assert len(data) == 5 + 25
    assert Code.from_bytes(data) == code
    assert bytes(C([])) == bytes([0x48, 0x01, 0x00])


GOOD = bytes(C(["0110000011010110100010", "0111"]))  # 26 bits -> 4 bytes, 6 padding bits


@pytest.mark.parametrize(
    "data",
    [
        pytest.param(b"", id="empty"),
        pytest.param(GOOD[:-1], id="truncated-bits"),
        pytest.param(GOOD[:3], id="truncated-header"),
        pytest.param(b"H\x01\x80", id="truncated-leb128"),
        pytest.param(b"X" + GOOD[1:], id="bad-magic"),
        pytest.param(GOOD[:1] + b"\x02" + GOOD[2:], id="future-version"),
        pytest.param(GOOD + b"\x00", id="trailing-byte"),
        pytest.param(GOOD[:-1] + bytes([GOOD[-1] | 0x01]), id="nonzero-padding"),
        pytest.param(b"H\x01\x01\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\x01", id="huge-length"),
    ],
)
def test_decoding_errors(data):
    with pytest.raises(hct.CodeDecodeError):
        Code.from_bytes(data)
    assert issubclass(hct.CodeDecodeError, ValueError)
    with pytest.raises(ValueError):
        Code.from_bytes(data)


def test_good_bytes_decode():
    assert Code.from_bytes(GOOD) == C(["0110000011010110100010", "0111"])


# --------------------------------------------------------------------------- Index


def test_index_basics():
    codes = [C(["0101"]), C(["0011"]), C(["1010"]), C(["01", "1"]), C([])]
    idx = hct.Index(codes)
    assert len(idx) == 5
    assert idx[0] == codes[0] and idx[-1] == codes[-1]
    with pytest.raises(IndexError):
        idx[5]
    ids, dists = idx.search(C(["0101"]), 3)
    # 0101 and 1010 at 0 (ids 0, 2), then 0011 and 01|1 at 2 -> id 1 by id tie-break
    assert ids.tolist() == [0, 2, 1] and dists.tolist() == [0, 0, 2]
    ids, dists = idx.search(C(["0101"]), 99)
    assert ids.tolist() == [0, 2, 1, 3, 4] and dists.tolist() == [0, 0, 2, 3, 4]
    assert idx.add(C(["1111"])) == 5 and len(idx) == 6
    ids, dists = idx.search(C(["1111"]), 1)
    assert ids.tolist() == [5] and dists.tolist() == [0]
    ids, dists = idx.search_batch([C(["0101"]), C(["1111"])], 2)
    assert ids.shape == dists.shape == (2, 2)
    assert ids.tolist() == [[0, 2], [5, 0]]
    assert dists.tolist() == [[0, 0], [0, 2]]
    ids, dists = idx.search(C(["1111"]), 0)
    assert len(ids) == 0 and len(dists) == 0
    empty = hct.Index([])
    assert len(empty) == 0
    ids, dists = empty.search(C(["1"]), 3)
    assert len(ids) == 0 and len(dists) == 0


def test_index_rejects_non_codes():
    with pytest.raises(TypeError):
        hct.Index(["0101"])
    with pytest.raises(TypeError):
        hct.Index([C(["1"])]).search("0101", 1)


def _packed(codes):
    blobs = [bytes(c) for c in codes]
    return np.frombuffer(b"".join(blobs), np.uint8), np.cumsum([0] + [len(b) for b in blobs]).astype(np.int64)


@pytest.mark.parametrize("kind", ["hull", "polar", "grid"])
def test_index_from_packed_equals_index_of_codes(kind):
    rng = np.random.default_rng(5)
    if kind == "hull":
        codes = [C(["".join(rng.choice(["0", "1"], int(rng.integers(3, 30)))) for _ in range(2)]) for _ in range(300)]
    else:
        ring = hct.RingMask(center=(80.0, 60.0), inner=10.0, outer=55.0)
        imgs = [rng.integers(0, 256, (120, 160, 3), dtype=np.uint8) for _ in range(40)]
        codes = [hct.encode_image(im, kind=kind, **({"mask": ring} if kind == "polar" else {})) for im in imgs]
    codes += codes[:7]  # duplicates, so that ties are broken by id
    data, offsets = _packed(codes)
    a, b = hct.Index(codes), hct.Index.from_packed(data, offsets)
    assert len(b) == len(codes) and b.kind == a.kind and all(b[i] == codes[i] for i in (0, 5, len(codes) - 1))
    for q in codes[::17]:
        ia, da = a.search(q, 9)
        ib, db = b.search(q, 9)
        assert ia.tolist() == ib.tolist() and da.tolist() == db.tolist()
    # Arrow slices start at a nonzero offset, and Arrow's small binary type has int32 offsets.
    sub = hct.Index.from_packed(data, offsets[3:10].astype(np.int32))
    assert [sub[i] for i in range(len(sub))] == codes[3:9]


def test_index_from_packed_refuses_bad_buffers_naming_the_code():
    codes = [C(["0011"]), C(["0111", "01"]), C(["1"])]
    data, offsets = _packed(codes)
    with pytest.raises(ValueError, match=r"offsets\[2:4\]"):
        hct.Index.from_packed(data[:-1], offsets)
    with pytest.raises(ValueError, match="not a range"):
        hct.Index.from_packed(data, offsets[::-1].copy())
    with pytest.raises(ValueError, match="one entry more"):
        hct.Index.from_packed(data, np.array([], np.int64))
    with pytest.raises(TypeError, match="int64 or int32"):
        hct.Index.from_packed(data, offsets.astype(np.float64))
    bad = data.copy()
    bad[offsets[1]] = 0x55
    with pytest.raises(hct.CodeDecodeError, match="code 1 of the packed buffer"):
        hct.Index.from_packed(bad, offsets)
    cut = offsets.copy()
    cut[2] -= 1  # code 1 loses its last byte, code 2 starts one byte early
    with pytest.raises(hct.CodeDecodeError, match="code 1 of the packed buffer"):
        hct.Index.from_packed(data, cut)
    census = hct.encode_image(np.zeros((60, 80), np.uint8), kind="grid")
    mixed, moffs = _packed([codes[0], census])
    with pytest.raises(hct.IncompatibleCodesError, match="code 1 of the packed buffer"):
        hct.Index.from_packed(mixed, moffs)
    assert len(hct.Index.from_packed(np.zeros(0, np.uint8), np.array([0]))) == 0


def test_encode_reads_keypoints_the_same_on_every_path():
    """KeyPoint lists and tuples and float64 arrays are read in Rust; other inputs in
    Python. Every path must give the same code and the same keypoint indices."""
    import cv2

    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 640, (300, 2)).astype(np.float32).astype(np.float64)
    resp = rng.uniform(0, 0.05, 300).astype(np.float32).astype(np.float64)
    size = rng.uniform(1, 9, 300).astype(np.float32).astype(np.float64)
    kps = [cv2.KeyPoint(float(x), float(y), float(sz), -1, float(r)) for (x, y), r, sz in zip(pos, resp, size)]
    for strength, values in (("response", resp), ("size", size)):
        want = hct.encode(pos.tolist(), strength=values.tolist(), layers=3)  # plain lists: the Python path
        for got in (
            hct.encode(kps, strength=strength, layers=3),
            hct.encode(tuple(kps), strength=strength, layers=3),
            hct.encode(iter(kps), strength=strength, layers=3),
            hct.encode(pos, strength=values, layers=3),
            hct.encode(pos.astype(np.float32), strength=values, layers=3),
        ):
            assert got == want and [list(i) for i in got.indices] == [list(i) for i in want.indices]
    descriptors = np.ones((300, 8), np.float32)
    assert hct.encode(kps, descriptors, layers=3) == hct.encode(kps, layers=3)
    with pytest.raises(ValueError, match="descriptors has 299 rows"):
        hct.encode(kps, descriptors[:-1])
    with pytest.raises(TypeError, match="mixes"):
        hct.encode(kps[:5] + [(1.0, 2.0)])
    assert hct.encode([], layers=2).num_layers == 0 and hct.encode((), layers="all").num_layers == 0
    assert hct.encode(kps, layers=10**30) == hct.encode(kps, layers="all")
