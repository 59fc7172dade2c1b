"""Census code kinds (polar, panorama, grid): the invariances they claim, exactness of
distance and search against a NumPy definition, bad input, and the pipeline."""

import pickle
import threading
from pathlib import Path

import numpy as np
import pytest

import hct
from hct.pipeline import Settings, SettingsMismatchError
from hct.topomap import Map, build_map
from realdata import DATA, needs

CATADIOPTRIC = DATA / "catadioptric" / "example.jpg"
TSUNAMI = DATA / "tsunami"
FIXTURES = Path(__file__).parent / "fixtures"

RING = hct.RingMask(center=(160.0, 120.0), inner=30.0, outer=110.0)


def image(seed=0, shape=(240, 320, 3)):
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


def codes_of_each_kind(seed=0):
    img = image(seed)
    return {
        "polar": hct.encode_image(img, kind="polar", mask=RING),
        "panorama": hct.encode_image(img, kind="panorama"),
        "grid": hct.encode_image(img, kind="grid"),
    }


def naive_distance(a: hct.Code, b: hct.Code) -> int:
    """The definition: min over one shift s of all rows of a vs b read from column s."""
    A = np.array([[c == "1" for c in row] for row in a.bits])
    B = np.array([[c == "1" for c in row] for row in b.bits])
    shifts = range(A.shape[1]) if a.kind in ("polar", "panorama") else [0]
    return int(min((A != np.roll(B, -s, axis=1)).sum() for s in shifts))


# ------------------------------------------------------------------ the code value
@pytest.mark.parametrize("kind", ["polar", "panorama", "grid"])
def test_bytes_round_trip_hash_pickle_and_params(kind):
    c = codes_of_each_kind()[kind]
    assert c.kind == kind
    again = hct.Code.from_bytes(bytes(c))
    assert again == c and hash(again) == hash(c) and bytes(again) == bytes(c)
    assert pickle.loads(pickle.dumps(c)) == c
    assert len(bytes(c)) <= 256  # the byte budget of issue 16
    assert set(c.params) == {"cols", "rows", "planes", "stat"}
    assert sum(c.lengths) == c.total_bits and len(c.bits) == c.num_layers


def test_default_sizes_are_the_documented_ones():
    c = codes_of_each_kind()
    assert (c["polar"].total_bits, len(bytes(c["polar"]))) == (896, 123)   # 64 x 4, az + rad, gray + RG
    assert (c["grid"].total_bits, len(bytes(c["grid"]))) == (1884, 245)    # 24 x 12, vertical, two-scale
    assert c["grid"].params["stat"] == "two-scale" and c["grid"].weighted
    assert (c["panorama"].params["cols"], c["panorama"].params["rows"]) == (32, 8)
    assert c["polar"].params == {"cols": 64, "rows": 4, "planes": ((0, 1), (1, 0)), "stat": "mean+rg"}


def test_truncated_or_foreign_bytes_are_decode_errors():
    data = bytes(codes_of_each_kind()["polar"])
    for bad in (data[:-1], data + b"\0", b"C", b"C\x01\x09", data[:3] + b"\x00" + data[4:]):
        with pytest.raises(hct.CodeDecodeError):
            hct.Code.from_bytes(bad)


def test_codes_of_other_kinds_or_parameters_are_refused():
    c = codes_of_each_kind()
    other = hct.encode_image(image(), kind="polar", mask=RING, sectors=32)
    for a, b in ((c["polar"], c["grid"]), (c["polar"], other), (c["grid"], hct.Code.from_bits(["0101"]))):
        for fn in (hct.distance, hct.similarity, hct.align):
            with pytest.raises(hct.IncompatibleCodesError, match="cannot compare"):
                fn(a, b)
    with pytest.raises(TypeError, match="hull codes"):
        hct.psi(c["polar"], c["polar"])


@pytest.mark.parametrize("kind", ["polar", "panorama", "grid"])
def test_distance_and_similarity_follow_the_definition(kind):
    codes = [codes_of_each_kind(s)[kind] for s in range(4)]
    for a in codes:
        for b in codes:
            d = hct.distance(a, b)
            assert d == naive_distance(a, b) == hct.distance(b, a)
            assert hct.similarity(a, b) == 1.0 - d / a.total_bits
    assert hct.similarity(codes[0], codes[0]) == 1.0


@pytest.mark.parametrize("kind", ["polar", "panorama", "grid"])
def test_index_is_exact_for_every_kind(kind):
    codes = [codes_of_each_kind(s)[kind] for s in range(12)]
    index = hct.Index(codes)
    assert index.kind == kind and len(index) == 12 and index[3] == codes[3]
    q = codes_of_each_kind(99)[kind]
    plain = q.without_weights()
    want = sorted((naive_distance(plain, c), i) for i, c in enumerate(codes))
    ids, dists = index.search(plain, k=5)
    assert list(zip(dists.tolist(), ids.tolist())) == want[:5]
    # a grid query weighs its own bits: the weighted distance of every stored code
    want = sorted((hct.query_distance(q, c), i) for i, c in enumerate(codes))
    assert q.weighted == (kind == "grid")
    ids, dists = index.search(q, k=5)
    assert list(zip(dists.tolist(), ids.tolist())) == want[:5]
    ids, _ = index.search(q, k=2**40)   # more than stored: every code, no huge buffer
    assert len(ids) == 12
    rows, _ = index.search_batch([q, codes[0]], k=3)
    assert rows.shape == (2, 3) and rows[1, 0] == 0


def test_an_index_holds_one_kind_and_extend_is_all_or_nothing():
    c = codes_of_each_kind()
    index = hct.Index([c["polar"]])
    with pytest.raises(hct.IncompatibleCodesError):
        index.add(c["grid"])
    with pytest.raises(hct.IncompatibleCodesError):
        index.extend([c["polar"], c["grid"]])
    assert len(index) == 1
    with pytest.raises(hct.IncompatibleCodesError):
        index.search(c["grid"], k=1)


def test_index_can_grow_while_other_threads_search():
    codes = [codes_of_each_kind(s)["grid"] for s in range(8)]
    index = hct.Index(codes)
    errors = []

    def search():
        try:
            for _ in range(200):
                index.search(codes[0], k=3)
        except Exception as e:  # noqa: BLE001 - any error is the failure
            errors.append(e)

    threads = [threading.Thread(target=search) for _ in range(2)]
    for t in threads:
        t.start()
    for _ in range(200):
        index.add(codes[1])
    for t in threads:
        t.join()
    assert not errors and len(index) == 208


# ------------------------------------------------------------------ invariances
@needs(CATADIOPTRIC)
def test_quarter_turns_of_a_real_mirror_image_are_exact_shifts():
    import cv2

    img = cv2.imread(str(CATADIOPTRIC))
    ring = hct.estimate_ring(img)
    a = hct.encode_image(img, kind="polar", mask=ring)
    (cx, cy), h, w = ring.center, img.shape[0], img.shape[1]
    turned = np.ascontiguousarray(np.rot90(img))            # 90 degrees = 16 of 64 sectors
    ring90 = hct.RingMask(center=(cy, w - 1 - cx), inner=ring.inner, outer=ring.outer)
    b = hct.encode_image(turned, kind="polar", mask=ring90)
    assert hct.distance(a, b) == 0
    assert hct.align(a, b) == [(0, 0, 48)]
    half = np.ascontiguousarray(img[::-1, ::-1])
    ring180 = hct.RingMask(center=(w - 1 - cx, h - 1 - cy), inner=ring.inner, outer=ring.outer)
    assert hct.align(a, hct.encode_image(half, kind="polar", mask=ring180)) == [(0, 0, 32)]


@needs(CATADIOPTRIC)
def test_gain_changes_leave_the_polar_code_unchanged():
    import cv2

    img = cv2.imread(str(CATADIOPTRIC))
    ring = hct.estimate_ring(img)
    a = hct.encode_image(img, kind="polar", mask=ring)
    for gain in (2, 37, 257):   # exact in uint16
        assert hct.encode_image(img.astype(np.uint16) * gain, kind="polar", mask=ring) == a
    # A real change of exposure (rounded, clipped) moves a few near-ties only.
    dim = (img.astype(np.float64) * 0.6).round().astype(np.uint8)
    assert hct.distance(a, hct.encode_image(dim, kind="polar", mask=ring)) < 0.05 * a.total_bits


@needs(TSUNAMI)
def test_tsunami_panoramas_heading_roll_is_exact_and_gain_invariant():
    import cv2

    img = cv2.imread(str(TSUNAMI / "t1" / "00000007.jpg"))
    a = hct.encode_image(img, kind="panorama")
    cols = a.params["cols"]
    assert img.shape[1] % cols == 0
    step = img.shape[1] // cols
    for sectors in (1, 5, cols // 2 + 1):
        rolled = np.ascontiguousarray(np.roll(img, sectors * step, axis=1))
        # np.roll moves column c to c + k, so a matches the rolled code read from column k.
        assert hct.align(a, hct.encode_image(rolled, kind="panorama")) == [(0, 0, sectors)]
    assert hct.encode_image(img.astype(np.uint16) * 3, kind="panorama") == a
    other = hct.encode_image(cv2.imread(str(TSUNAMI / "t1" / "00000042.jpg")), kind="panorama")
    assert hct.distance(a, other) > 0.2 * a.total_bits


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("bad, exc, match", [
    (np.zeros((0, 0), np.uint8), ValueError, "empty image"),
    (np.zeros((1, 1), np.uint8), ValueError, "covers no pixel"),
    (np.zeros((3, 3), np.uint8), ValueError, "covers no pixel"),
    (np.full((40, 40), np.nan), TypeError, "uint8 or uint16"),
    (np.zeros((40, 40), bool), TypeError, "uint8 or uint16"),
    (np.zeros((40, 40), object), TypeError, "uint8 or uint16"),
    (np.zeros((40, 40, 2), np.uint8), ValueError, "shape"),
    ("no/such/file.png", FileNotFoundError, "no such image"),
    ([[1, 2], [3, 4]], TypeError, "numpy array"),
])
@pytest.mark.parametrize("kind", ["polar", "grid", "panorama"])
def test_bad_images_raise_clear_errors(bad, exc, match, kind):
    mask = hct.RingMask(center=(1.0, 1.0), inner=0.0, outer=1.5) if kind == "polar" else None
    with pytest.raises(exc, match=match):
        hct.encode_image(bad, kind=kind, mask=mask)


def test_bad_rings_and_options_raise_clear_errors():
    img = image()
    with pytest.raises(ValueError, match="covers no pixel|outside"):
        hct.encode_image(img, kind="polar", mask=hct.RingMask(center=(5000.0, 5000.0), inner=10.0, outer=50.0))
    with pytest.raises(ValueError, match="inner < outer"):
        hct.RingMask(center=(160.0, 120.0), inner=50.0, outer=50.0)
    with pytest.raises(ValueError, match="unknown option"):
        hct.encode_image(img, kind="grid", sectors=3)
    with pytest.raises(ValueError, match="unknown code kind"):
        hct.encode_image(img, kind="fisheye")
    with pytest.raises(ValueError, match="plane 0 compares each cell with itself"):
        hct.encode_image(img, kind="grid", planes=[(0, 0)])
    with pytest.raises(ValueError, match="bits"):
        hct.encode_image(np.zeros((2000, 2000), np.uint8), kind="grid", cols=1000, rows=1000)
    with pytest.raises(ValueError, match="stat"):
        hct.encode_image(img, kind="grid", stat="median")


def test_an_all_black_frame_has_every_bit_one():
    for kind, mask in (("polar", RING), ("grid", None), ("panorama", None)):
        c = hct.encode_image(np.zeros((240, 320, 3), np.uint8), kind=kind, mask=mask)
        assert set("".join(c.bits)) == {"1"}, kind
        # Its distance to a frame is that frame's number of zero bits (at the best shift).
        other = codes_of_each_kind()[kind]
        assert hct.distance(c, other) == other.total_bits - sum(other.ranks)


def test_a_10000_pixel_square_image_encodes():
    big = np.zeros((10000, 10000), np.uint8)
    big[:, 5000:] = 200
    c = hct.encode_image(big, kind="grid")
    assert c.total_bits == 1884
    p = hct.encode_image(big, kind="polar", mask=hct.RingMask(center=(5000.0, 5000.0), inner=500.0, outer=4900.0))
    assert p.kind == "polar"


def test_uint16_gray_bgra_and_paths_are_accepted(tmp_path):
    import cv2

    img = image()
    c = hct.encode_image(img, kind="grid")
    bgra = np.dstack([img, np.full(img.shape[:2], 7, np.uint8)])
    assert hct.encode_image(bgra, kind="grid") == c
    cv2.imwrite(str(tmp_path / "x.png"), img)
    assert hct.encode_image(tmp_path / "x.png", kind="grid") == c
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    assert hct.encode_image(gray.astype(np.uint16) * 256, kind="grid", stat="mean") == \
        hct.encode_image(gray, kind="grid", stat="mean")


# ------------------------------------------------------------------ pipeline and maps
def test_settings_default_to_auto_and_old_dicts_to_hull():
    s = Settings()
    assert s.code == "auto" and s.options == {}
    assert Settings(code="polar").options["sectors"] == 64
    with pytest.raises(ValueError, match="need a code kind"):
        Settings(code_options={"cols": 16})
    assert Settings.from_dict({"detector": "orb"}).code == "hull"
    assert Settings.from_dict(s.to_dict()) == s
    with pytest.raises(ValueError, match="code"):
        Settings(code="nope")
    with pytest.raises(ValueError, match="unknown option"):
        Settings(code="polar", code_options={"cols": 3})
    with pytest.raises(SettingsMismatchError, match="code"):
        Settings(code="grid").check_compatible(Settings(code="polar"))


def test_maps_written_before_census_codes_still_load():
    m = Map.load(FIXTURES / "v0.1.0-hull.hctmap")
    assert m.settings.code == "hull" and m.settings.detector == "orb"
    assert [n.code for n in m.nodes] == [hct.Code.from_bits(["0110", "101"]), hct.Code.from_bits(["1111000", "0"])]
    assert m.assignment == (0, 0, 0, 1)
    assert Map.load_json(FIXTURES / "v0.1.0-hull.json").nodes == m.nodes


def ring_tour(frames=24, lighting="day", seed=0):
    from hct.synth import FloorPlan, Lighting, Tour, render_tour

    plan = FloorPlan.generate(seed=0)
    tour = Tour.mapping(plan, frames=frames) if lighting == "day" else Tour.second(plan, frames=frames)
    return list(render_tour(plan, tour, size=(256, 192), lighting=getattr(Lighting, lighting)(), seed=seed))


def test_polar_map_records_its_ring_and_round_trips(tmp_path):
    frames = ring_tour()
    m = build_map(frames)
    assert m.settings.code == "polar" and m.settings.mask is not None
    assert all(n.code.kind == "polar" for n in m.nodes)
    m.save(tmp_path / "m.hctmap")
    back = Map.load(tmp_path / "m.hctmap")
    assert back == m
    recs = hct.Localizer(back).localize(ring_tour(12, "night", seed=3))
    assert len(recs) == 12 and all(r.node is not None for r in recs)


def test_localising_with_another_kind_is_refused():
    m = build_map(ring_tour(12))
    with pytest.raises(SettingsMismatchError, match="code"):
        hct.Localizer(m).localize(ring_tour(4), settings=Settings(code="grid"))
    with pytest.raises(ValueError, match="hull codes"):
        hct.Localizer(m, rule="paper")
    with pytest.raises(SettingsMismatchError, match="hull code"):
        hct.Localizer(m).localize_codes([hct.Code.from_bits(["0101"])], settings=m.settings)


def test_census_maps_round_trip_through_json(tmp_path):
    m = build_map(ring_tour(12))
    m.save_json(tmp_path / "m.json")
    assert Map.load_json(tmp_path / "m.json") == m
