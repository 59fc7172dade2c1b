"""Localizer(filter="sequence"), map_frame / confidence / new_place on every filter, and bad sequences."""

from __future__ import annotations

import numpy as np
import pytest

import hct
from cli_run import run
from hct.cli.results import read_results
from hct.localize import Localizer
from hct.pipeline import FrameCode, Settings
from hct.sequence import SequenceMatcher, UnitDistances
from hct.topomap import build_map


def route_codes(n=60, seed=0, bits=48):
    """A drifting bit string: neighbouring frames are alike, far ones are not."""
    rng = np.random.default_rng(seed)
    cur = rng.integers(0, 2, bits)
    out = []
    for _ in range(n):
        flip = rng.random(bits) < 0.08
        cur = np.where(flip, 1 - cur, cur)
        out.append(hct.Code.from_bits(["".join(map(str, cur[:24])), "".join(map(str, cur[24:]))]))
    return out


def noisy(code, rng, p=0.15):
    rows = []
    for b in code.bits:
        flip = rng.random(len(b)) < p
        rows.append("".join(str(int(c) ^ int(f)) for c, f in zip(b, flip)))
    return hct.Code.from_bits(rows)


S = Settings(code="hull", layers=2)


@pytest.fixture(scope="module")
def route():
    codes = route_codes()
    m = build_map([FrameCode(i, c, label=f"a{i // 15}") for i, c in enumerate(codes)], settings=S,
                  criterion="distance", min_similarity=0.8, min_gap=3)
    return codes, m


def test_unit_distances_equal_similarity():
    rng = np.random.default_rng(4)
    cs = [hct.Code.from_bits(["".join(rng.choice(["0", "1"], size=rng.integers(3, 12))) for _ in range(rng.integers(1, 3))])
          for _ in range(40)]
    u = UnitDistances(cs)
    for q in cs[:15]:
        assert np.array_equal(u(q), np.array([1 - hct.similarity(q, c) for c in cs]))


@pytest.mark.parametrize("path", ["forward", "double speed", "backward", "stop"])
def test_sequence_follows_the_run(route, path):
    codes, m = route
    rng = np.random.default_rng(1)
    frames = {"forward": list(range(10, 40)), "double speed": list(range(0, 60, 2)),
              "backward": list(range(50, 20, -1)), "stop": [20] * 8 + list(range(20, 42))}[path]
    queries = [FrameCode(k, noisy(codes[j], rng)) for k, j in enumerate(frames)]
    seq = Localizer(m, filter="sequence", length=8).localize_codes(queries, settings=S)
    single = Localizer(m).localize_codes(queries, settings=S)
    err_seq = np.abs(np.array([r.map_frame for r in seq]) - frames)[8:]
    err_one = np.abs(np.array([r.map_frame for r in single]) - frames)[8:]
    assert np.mean(err_seq <= 2) >= 0.9
    assert np.mean(err_seq <= 2) >= np.mean(err_one <= 2)
    for r in seq:
        assert m.assignment[r.map_frame] == r.node == r.top_k[0][0]


def test_every_filter_sets_map_frame_confidence_and_new_place(route):
    codes, m = route
    for filt in (None, "hmm", "sequence"):
        for r in Localizer(m, filter=filt).localize_codes(codes[:10], settings=S):
            assert m.assignment[r.map_frame] == r.node
            assert 0.0 <= r.confidence <= 1.0 and r.new_place == (r.confidence < 0.5)
            assert r.margin >= 0
    bare = m.without_frames()
    for filt in (None, "hmm", "sequence"):
        r = Localizer(bare, filter=filt).localize_codes(codes[:3], settings=S)[-1]
        assert r.map_frame is None and 0.0 <= r.confidence <= 1.0


def test_without_frame_codes_the_nodes_stand_in(route):
    codes, m = route
    s = SequenceMatcher(m.without_frames(), length=4)
    assert not s.uses_frames and len(s) == len(m)
    node_codes = [m.nodes[i].code for i in range(len(m))]
    best = [s.push(c)[0] for c in node_codes]
    assert best[3:] == list(range(3, len(m)))


def test_single_frame_sequence_is_the_nearest_frame(route):
    codes, m = route
    rng = np.random.default_rng(2)
    q = noisy(codes[33], rng)
    r = Localizer(m, filter="sequence", length=1).step(FrameCode(0, q))
    d = UnitDistances(m.frame_codes)(q)
    assert r.map_frame == int(np.argmin(d))
    # a run of one frame with a longer length: the same answer
    assert Localizer(m, filter="sequence", length=10).step(FrameCode(0, q)).map_frame == r.map_frame


def test_gaps_repeated_and_decreasing_indices_are_defined(route):
    codes, m = route
    rng = np.random.default_rng(3)
    qs = [noisy(codes[j], rng) for j in range(10, 40, 3)]  # every third frame
    with_gaps = Localizer(m, filter="sequence", length=6, max_step=1).localize_codes(
        [FrameCode(10 + 3 * k, c) for k, c in enumerate(qs)], settings=S)
    # the index gap of 3 lets a path move 3 frames a step: it keeps up
    assert np.mean(np.abs(np.array([r.map_frame for r in with_gaps]) - np.arange(10, 40, 3))[6:] <= 2) >= 0.9
    # repeated and decreasing indices count as one frame: the same as consecutive ones
    consecutive = Localizer(m, filter="sequence", length=6).localize_codes(
        [FrameCode(k, c) for k, c in enumerate(qs)], settings=S)
    repeated = Localizer(m, filter="sequence", length=6).localize_codes(
        [FrameCode(5, c) for c in qs], settings=S)
    decreasing = Localizer(m, filter="sequence", length=6).localize_codes(
        [FrameCode(100 - k, c) for k, c in enumerate(qs)], settings=S)
    key = lambda rs: [(r.map_frame, r.score) for r in rs]  # noqa: E731
    assert key(repeated) == key(consecutive) == key(decreasing)
    # timestamps are not used
    stamped = Localizer(m, filter="sequence", length=6).localize_codes(
        [FrameCode(k, c, timestamp=1.0) for k, c in enumerate(qs)], settings=S)
    assert key(stamped) == key(consecutive)


def test_step_streams_like_localize(route):
    codes, m = route
    loc = Localizer(m, filter="sequence", length=5)
    full = loc.localize_codes(codes[5:25], settings=S)
    loc.reset()
    assert [loc.step(FrameCode(k, c)) for k, c in enumerate(codes[5:25])] == list(full)


def test_bad_sequence_options(route):
    _, m = route
    for kw in (dict(length=0), dict(max_step=0), dict(length=2.5), dict(length=True)):
        with pytest.raises(ValueError, match="must be an int >= 1"):
            Localizer(m, filter="sequence", **kw)
    with pytest.raises(ValueError, match="'sequence'"):
        Localizer(m, filter="seq")
    with pytest.raises(TypeError, match="speed_prior"):
        Localizer(m, filter="sequence", speed_prior="yes")


def test_speed_prior_measures_the_run_and_can_be_turned_off():
    codes = route_codes(n=200, seed=5)
    m = build_map([FrameCode(i, c) for i, c in enumerate(codes)], settings=S, criterion="distance",
                  min_similarity=2.0, min_gap=1)
    rng = np.random.default_rng(2)
    queries = [noisy(codes[int(1.5 * k)], rng) for k in range(133)]  # 1.5 times the mapping speed
    for prior in (True, False):
        s = SequenceMatcher(m, length=10, speed_prior=prior)
        speeds = []
        for q in queries:
            s.push(q)
            speeds.append(s.speed)
        if prior:  # 50 local speeds need 60 frames
            assert all(v is None for v in speeds[:59]) and abs(speeds[-1] - 1.5) <= 0.15
        else:
            assert all(v is None for v in speeds)


def test_cli_localize_sequence(capsys, tmp_path):
    from hct.synth import FloorPlan, Lighting, Tour, render_tour, write_sequence

    plan = FloorPlan.generate(seed=3)
    for name, tour, light in (("map", Tour.mapping(plan, frames=40), Lighting.day()),
                              ("test", Tour.second(plan, frames=20), Lighting.night())):
        write_sequence(render_tour(plan, tour, size=(256, 192), lighting=light, seed=1), tmp_path / name)
    mp = tmp_path / "s.hctmap"
    assert run(capsys, "map", tmp_path / "map", "-o", mp)[0] == 0
    res = tmp_path / "r.csv"
    rc, _, err = run(capsys, "localize", mp, tmp_path / "test", "--filter", "sequence", "--length", "5", "-o", res)
    assert rc == 0, err
    recs = read_results(res)
    m = hct.Map.load(mp)
    assert len(recs) == 20 and all(m.assignment[r["map_frame"]] == r["node"] for r in recs)
    assert all(0 <= r["confidence"] <= 1 and r["new_place"] == (r["confidence"] < 0.5) for r in recs)
    png = tmp_path / "matrix.png"
    rc, _, err = run(capsys, "plot", mp, res, "--matrix", tmp_path / "test", "-o", png, "-q")
    assert rc == 0, err
    import cv2

    assert cv2.imread(str(png)).shape[2] == 3
    rc, _, err = run(capsys, "plot", mp, "--matrix", tmp_path / "test", "-o", tmp_path / "x.png")
    assert rc == 2 and "needs RESULTS" in err and not (tmp_path / "x.png").exists()
    rc, _, err = run(capsys, "localize", mp, tmp_path / "test", "--no-speed-prior", "-o", tmp_path / "r2.csv")
    assert rc == 0, err
    # --length / --no-speed-prior without --filter sequence, and a bad length: one line, status 2
    for extra in (("--filter", "none", "--length", "5"), ("--filter", "sequence", "--length", "0"),
                  ("--filter", "hmm", "--no-speed-prior")):
        rc, _, err = run(capsys, "localize", mp, tmp_path / "test", *extra)
        assert rc == 2 and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("kind", ["hull", "grid"])
def test_index_distances_equal_a_full_search(kind):
    rng = np.random.default_rng(5)
    if kind == "hull":
        codes = route_codes(n=300, seed=5)
    else:
        from hct.pipeline import encode_frames

        imgs = [rng.integers(0, 255, (48, 64), dtype=np.uint8) for _ in range(300)]
        codes = [fc.code for fc in encode_frames(imgs, Settings(code="grid", image_size=(64, 48)))]
    index = hct.Index(codes)
    for q in codes[:5]:
        ids, dists = index.search(q, len(codes))
        want = np.empty(len(codes), dtype=np.int64)
        want[ids] = dists
        assert np.array_equal(index.distances(q), want)
    assert hct.Index().distances(codes[0]).tolist() == []
    other = route_codes(n=1)[0] if kind == "grid" else codes[0]
    if kind == "grid":
        with pytest.raises(ValueError):
            index.distances(other)
