"""hct.scene (scene-change detector) and hct.topomap (Map, build_map)."""

from __future__ import annotations

import gc
import tracemalloc
import warnings
import weakref

import cv2
import numpy as np
import pytest

import hct
from hct.io import Frame, FrameSkippedWarning
from hct.pipeline import FrameCode, Settings
from hct.scene import SceneChangeDetector
from hct.topomap import FrameInfo, Map, Node, build_map

# Two-layer codes whose paper statistics are far apart: rank products 0.01 and 1.0.
LOW = hct.Code.from_bits(["0000000001", "0000000001"])
HIGH = hct.Code.from_bits(["1111111111", "1111111111"])
MID = hct.Code.from_bits(["0101010101", "0101010101"])


def random_codes(n, seed, layers=2, lo=6, hi=20):
    rng = np.random.default_rng(seed)
    return [
        hct.Code.from_bits(["".join(rng.choice(["0", "1"], size=rng.integers(lo, hi + 1))) for _ in range(layers)])
        for _ in range(n)
    ]


def test_fixture_codes_have_the_statistics_we_rely_on():
    assert hct.is_scene_change(LOW, HIGH, 0.75, 0.25)
    assert hct.is_scene_change(HIGH, LOW, 0.75, 0.25)
    assert not hct.is_scene_change(LOW, LOW, 0.75, 0.25)
    assert not hct.is_scene_change(HIGH, HIGH, 0.75, 0.25)


# --------------------------------------------------------------------------- detector
def run(det, codes):
    flags = [det.update(c) for c in codes]
    assert [i for i, f in enumerate(flags) if f] == list(det.changes)
    return list(det.changes)


def test_paper_criterion_exact_change_points():
    codes = [LOW] * 5 + [HIGH] * 5 + [LOW] * 7
    assert run(SceneChangeDetector(min_gap=1), codes) == [0, 5, 10]
    assert run(SceneChangeDetector(min_gap=5), codes) == [0, 5, 10]
    # A gap of 6 drops the change at 5 and, counting from 0, accepts the one at 10.
    assert run(SceneChangeDetector(min_gap=6), codes) == [0, 10]


def test_paper_criterion_equals_eq10_between_consecutive_frames():
    codes = random_codes(300, seed=1, lo=1, hi=8) + [LOW, HIGH, LOW, MID, HIGH]
    for eta1, eta2 in [(0.75, 0.25), (0.2, 0.1), (0.05, 0.0)]:
        expected = [0] + [i for i in range(1, len(codes)) if hct.is_scene_change(codes[i - 1], codes[i], eta1, eta2)]
        got = run(SceneChangeDetector(eta1=eta1, eta2=eta2, min_gap=1), codes)
        assert got == expected
    assert len(expected) > 10  # the loose thresholds really fire


def test_min_gap_drops_bursts():
    alternating = [LOW, HIGH] * 6
    assert run(SceneChangeDetector(min_gap=1), alternating) == list(range(12))
    assert run(SceneChangeDetector(min_gap=3), alternating) == [0, 3, 6, 9]
    # A change signalled too early is dropped, not postponed (the paper criterion
    # compares consecutive frames, so nothing fires later).
    assert run(SceneChangeDetector(min_gap=5), [LOW] * 3 + [HIGH] * 8) == [0]


def test_distance_criterion_compares_with_the_node():
    a = hct.Code.from_bits(["00000000"])
    b = hct.Code.from_bits(["01010101"])  # similarity(a, b) == 0.5
    near_a = hct.Code.from_bits(["00000001"])  # 0.875 to a, 0.625 to b
    assert hct.similarity(a, b) == 0.5 and hct.similarity(a, near_a) == 0.875
    codes = [a, near_a, a, b, b, near_a, a]
    assert run(SceneChangeDetector(criterion="distance", min_similarity=0.7, min_gap=1), codes) == [0, 3, 5]
    # Too early at 3 (gap 2 < 4), but b is still unlike the node at 4: the node starts there.
    assert run(SceneChangeDetector(criterion="distance", min_similarity=0.7, min_gap=4), codes) == [0, 4]
    assert run(SceneChangeDetector(criterion="distance", min_similarity=0.4, min_gap=1), codes) == [0]


def test_first_frame_always_starts_a_node_and_reset():
    det = SceneChangeDetector(criterion="distance")
    assert det.update(hct.Code.from_bits([])) is True
    assert det.update(hct.Code.from_bits([])) is False
    det.reset()
    assert det.frames_seen == 0 and det.changes == ()
    assert det.update(LOW) is True


@pytest.mark.parametrize("kw", [{"criterion": "nope"}, {"min_gap": 0}, {"min_gap": 2.5}, {"eta1": float("nan")}])
def test_detector_rejects_bad_parameters(kw):
    with pytest.raises((ValueError, TypeError)):
        SceneChangeDetector(**kw)


def test_detector_rejects_non_codes():
    with pytest.raises(TypeError):
        SceneChangeDetector().update("0101")


# --------------------------------------------------------------------------- build_map
A = hct.Code.from_bits(["00000000"])
B = hct.Code.from_bits(["01010101"])
C = hct.Code.from_bits(["00110011"])  # 0.5 to both A and B
DIST = {"criterion": "distance", "min_similarity": 0.7, "min_gap": 1}


def test_build_map_structure_from_codes():
    fcs = [FrameCode(10 + i, c, timestamp=100.0 + i, pose=(i, 0.0, 0.1), label=lab)
           for i, (c, lab) in enumerate(zip([A, A, A, B, B, C, C, C, C],
                                            ["x", "x", "y", "y", "y", None, "z", "z", None]))]
    s = Settings(code="hull", layers=1)
    m = build_map(fcs, settings=s, **DIST)
    assert len(m) == 3
    assert m.nodes[0] == Node(0, A, 10, 100.0, (0, 0.0, 0.1), "x")
    assert [n.frame for n in m.nodes] == [10, 13, 15]
    assert [n.label for n in m.nodes] == ["x", "y", "z"]
    assert m.edges == ((0, 1), (1, 2))
    assert m.assignment == (0, 0, 0, 1, 1, 2, 2, 2, 2)
    assert m.frames[5] == FrameInfo(15, 105.0, (5, 0.0, 0.1), None, C)
    assert m.frame_codes == (A, A, A, B, B, C, C, C, C) and m.has_frame_codes
    assert m.settings == s and m.frames_read == 9 and m.frames_skipped == 0
    assert m.detection == {"criterion": "distance", "eta1": 0.75, "eta2": 0.25, "min_similarity": 0.7, "min_gap": 1,
                           "closure": "30,5,0.7,3.5,1.0,1"}
    assert m.loop_edges == ()
    assert m.codes == (A, B, C) and m.labels == ("x", "y", "z")
    assert m.neighbours(1) == (0, 2) and m.neighbours(0) == (1,)


def test_node_label_ties_and_unknowns():
    s = Settings(code="hull", layers=1)
    # tie x:2, y:2 -> the start frame's label (y)
    m = build_map([FrameCode(i, A, label=l) for i, l in enumerate(["y", "x", "x", "y"])], settings=s, **DIST)
    assert m.nodes[0].label == "y"
    # tie between labels that do not include the start frame's (None) -> first seen
    m = build_map([FrameCode(i, A, label=l) for i, l in enumerate([None, "q", "p", "p", "q"])], settings=s, **DIST)
    assert m.nodes[0].label == "q"
    m = build_map([FrameCode(i, A, label=l) for i, l in enumerate([None, "q", "p", "p"])], settings=s, **DIST)
    assert m.nodes[0].label == "p"
    m = build_map([A, A], settings=s)
    assert m.nodes[0].label is None


def test_build_map_needs_declared_settings_for_codes():
    with pytest.raises(TypeError, match="settings"):
        build_map([A, B])
    with pytest.raises(TypeError, match="not both"):
        build_map([A], settings=Settings(code="hull"), layers=3)


def test_build_map_from_nothing_fails():
    with pytest.raises(ValueError, match="no frame"):
        build_map([], settings=Settings(code="hull"))
    with pytest.warns(FrameSkippedWarning), pytest.raises(ValueError, match="2 skipped"):
        build_map([None, None], code="hull", detector="orb")


def test_build_map_missing_folder(tmp_path):
    with pytest.raises(FileNotFoundError):
        build_map(tmp_path / "no" / "such" / "folder")


def textured(seed, shape=(96, 128)):
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (shape[0] // 6, shape[1] // 6)).astype(np.uint8)
    return cv2.resize(small, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)


def test_build_map_from_images_records_settings_and_skips():
    frames = [Frame(i, textured(i), None, float(i), None, f"room{i // 3}") for i in range(6)]
    frames.insert(2, None)
    with pytest.warns(FrameSkippedWarning):
        m = build_map(frames, code="hull", detector="orb", layers=2, criterion="distance", min_similarity=0.99, min_gap=3)
    assert m.frames_read == 6 and m.frames_skipped == 1
    assert [f.index for f in m.frames] == [0, 1, 2, 3, 4, 5]
    assert m.assignment == (0, 0, 0, 1, 1, 1)  # every frame differs; the gap decides
    assert m.settings.detector == "orb" and m.settings.image_size == (128, 96)
    assert m.settings.version == hct.__version__
    assert [n.label for n in m.nodes] == ["room0", "room1"]


def test_build_map_mixed_sizes_leaves_image_size_unknown():
    m = build_map([textured(0), textured(1, (120, 160))], code="hull", detector="orb")
    assert m.settings.image_size is None
    m = build_map([textured(0), textured(1, (120, 160))], code="hull", detector="orb", image_size=(64, 48))
    assert m.settings.image_size == (64, 48)


def test_build_map_streams_without_keeping_images():
    shape = (384, 512, 3)
    n = 20  # more than the 8 frames the memory bound allows: a map that kept them fails
    made = 0
    alive = []
    max_alive = 0

    def frames():
        nonlocal made, max_alive
        rng = np.random.default_rng(0)
        base = cv2.resize(rng.integers(0, 256, (64, 86, 3)).astype(np.uint8), (shape[1], shape[0]))
        for i in range(n):
            img = np.roll(base, 7 * i, axis=1)
            made += 1
            alive.append(weakref.ref(img))
            gc.collect()
            max_alive = max(max_alive, sum(r() is not None for r in alive))
            yield img
            del img

    tracemalloc.start()
    try:
        m = build_map(frames(), code="hull", detector="orb", criterion="distance", min_gap=1)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    frame_bytes = int(np.prod(shape))
    assert made == n and m.frames_read == n
    # The frame being yielded plus at most the one just encoded.
    assert max_alive <= 2
    assert peak < 8 * frame_bytes, f"peak {peak} bytes for {n} frames of {frame_bytes}"


def test_map_validates_its_content():
    s = Settings(code="hull")
    n0 = Node(0, A, 0)
    with pytest.raises(ValueError, match="edge"):
        Map((n0,), ((0, 1),), (0,), (FrameInfo(0),), s)
    with pytest.raises(ValueError, match="assignment"):
        Map((n0,), (), (0, 0), (FrameInfo(0),), s)
    with pytest.raises(ValueError, match="outside"):
        Map((n0,), (), (1,), (FrameInfo(0),), s)
    with pytest.raises(ValueError, match="id 1"):
        Map((n0, Node(2, B, 1)), (), (), (), s)


def test_map_equality_and_without_frames():
    m1 = build_map([A, B, A], settings=Settings(code="hull", layers=1), **DIST)
    m2 = build_map([A, B, A], settings=Settings(code="hull", layers=1), **DIST)
    assert m1 == m2
    assert m1 != build_map([A, B, B], settings=Settings(code="hull", layers=1), **DIST)
    bare = m1.without_frames()
    assert bare.frames == () and bare.assignment == () and bare.nodes == m1.nodes
    assert "3 nodes" in repr(m1)
    with pytest.raises(TypeError):
        hash(m1)


def test_map_pickles_after_searching():
    import copy
    import pickle

    m = build_map([A, B, A], settings=Settings(code="hull", layers=1), **DIST)
    m.index.search(A, 1)
    m.neighbours(0)
    again = pickle.loads(pickle.dumps(m))
    assert again == m and again.index.search(B, 1)[0].tolist() == [1]
    assert copy.deepcopy(m) == m


def test_build_map_progress(capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        build_map([textured(0), textured(1)], code="hull", detector="orb", progress=True)
    assert "frame" in capsys.readouterr().err
