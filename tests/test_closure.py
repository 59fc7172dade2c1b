"""Loop closure while mapping (hct.closure, hct.mapping, build_map(loop_closure=...))."""

import numpy as np
import pytest

import hct
from hct.closure import LoopCloser
from hct.pipeline import Settings
from hct.topomap import build_map

HULL = Settings(code="hull")
BITS = 96
# Random 96-bit codes are about 0.6 similar (rotation-minimised), the hull default: ask
# for more, as for real codes.
DET = {"criterion": "distance", "min_similarity": 0.75}


def _code(bits: np.ndarray) -> hct.Code:
    return hct.Code.from_bits(["".join("1" if b else "0" for b in bits)])


def walk(rng, n: int, flips: int = 9) -> list[np.ndarray]:
    """A random walk over bit strings: consecutive frames differ by `flips` bits, so
    the similarity to a frame decays with the distance travelled, as along a real run."""
    out = [rng.integers(0, 2, BITS).astype(bool)]
    for _ in range(n - 1):
        b = out[-1].copy()
        b[rng.choice(BITS, flips, replace=False)] ^= True
        out.append(b)
    return out


def noisy(rng, bits: np.ndarray, flips: int = 9) -> np.ndarray:
    b = bits.copy()
    b[rng.choice(BITS, flips, replace=False)] ^= True
    return b


def test_retracing_a_stretch_backwards_goes_back_onto_its_nodes():
    rng = np.random.default_rng(0)
    a, b = walk(rng, 60), walk(rng, 60)
    back = [noisy(rng, x) for x in a[::-1][:40]]  # return along the first stretch
    m = build_map([_code(x) for x in a + b + back], settings=HULL, **DET)
    alone = build_map([_code(x) for x in a + b + back], settings=HULL, loop_closure=False, **DET)
    assert len(m) < len(alone)
    revisit = m.assignment[120:]
    first = set(m.assignment[:60])
    # All but the first frames of the return (before a sequence can agree) are on nodes of
    # the first stretch, and on the node of the frame they retrace.
    on_old = [k for k in revisit if k in first]
    assert len(on_old) >= 35
    for f in range(125, 160):
        retraced = 59 - (f - 120)
        assert m.assignment[f] == m.assignment[retraced]
    assert m.loop_edges and set(m.loop_edges) <= set(m.edges)
    assert len(m.nodes) == max(m.assignment) + 1


def test_a_run_that_never_comes_back_makes_no_closure():
    for seed in range(3):
        rng = np.random.default_rng(10 + seed)
        codes = [_code(x) for x in walk(rng, 300)]
        m = build_map(codes, settings=HULL, **DET)
        assert m.loop_edges == ()
        assert m.assignment == build_map(codes, settings=HULL, loop_closure=False, **DET).assignment


def test_loop_edges_survive_both_file_formats(tmp_path):
    rng = np.random.default_rng(1)
    a, b = walk(rng, 60), walk(rng, 60)
    m = build_map([_code(x) for x in a + b + [noisy(rng, x) for x in a[:40]]], settings=HULL, **DET)
    assert m.loop_edges
    m.save(tmp_path / "m.hctmap")
    assert hct.Map.load(tmp_path / "m.hctmap").loop_edges == m.loop_edges
    assert hct.Map.from_json(m.to_json()).loop_edges == m.loop_edges
    assert hct.Map.load(tmp_path / "m.hctmap") == m


def test_a_loop_edge_must_be_an_edge():
    m = build_map([_code(x) for x in walk(np.random.default_rng(2), 40)], settings=HULL, **DET)
    with pytest.raises(ValueError, match="loop edge"):
        type(m)(m.nodes, m.edges, m.assignment, m.frames, m.settings, loop_edges=((0, 0),))


def test_window_keeps_recent_frames_from_closing():
    # A robot standing still: every frame equals the last, but nothing older than the
    # window exists, so nothing closes.
    loop = LoopCloser(window=30, length=5)
    c = _code(np.random.default_rng(3).integers(0, 2, BITS).astype(bool))
    assert all(loop.step(c) is None for _ in range(31))


@pytest.mark.parametrize("kw, msg", [
    ({"window": -1}, "window"), ({"length": 0}, "length"), ({"window": 1.5}, "window"),
    ({"min_similarity": float("inf")}, "min_similarity"), ({"min_z": float("nan")}, "min_z"),
])
def test_bad_parameters_are_refused(kw, msg):
    with pytest.raises(ValueError, match=msg):
        LoopCloser(**kw)


def test_bad_loop_closure_argument():
    with pytest.raises(TypeError, match="loop_closure"):
        build_map([_code(np.zeros(BITS, bool))], settings=HULL, loop_closure="yes")
    used = LoopCloser()
    used.step(_code(np.zeros(BITS, bool)))
    with pytest.raises(ValueError, match="already seen"):
        build_map([_code(np.zeros(BITS, bool))], settings=HULL, loop_closure=used)


def test_step_refuses_other_kinds_and_non_codes():
    loop = LoopCloser()
    loop.step(_code(np.zeros(BITS, bool)))
    with pytest.raises(TypeError):
        loop.step("0101")


def _tunnels(seed: int):
    """Three stretches of one look-alike scene (noisy copies of a single code, as the
    black frames of tunnels) between random walks: frames 0-7, 128-135, 256-263."""
    rng = np.random.default_rng(seed)
    t = rng.integers(0, 2, BITS).astype(bool)
    dark = lambda: [noisy(rng, t) for _ in range(8)]  # noqa: E731
    bits = dark() + walk(rng, 120) + dark() + walk(rng, 120) + dark()
    return [_code(b) for b in bits]


def _closures(loop: LoopCloser, codes) -> list:
    # (the tunnels here are less alike than the walk's steps: step_floor=False in the margin tests)
    return [h for h in (loop.step(c) for c in codes) if h is not None and not h.tracked]


@pytest.mark.parametrize("seed", range(3))
def test_a_kind_of_place_seen_twice_before_does_not_close(seed):
    codes = _tunnels(seed)
    # One earlier look-alike stretch is a closure: nothing tells it from a true return.
    first = _closures(LoopCloser(window=10, min_similarity=0.75, step_floor=False), codes[:136])
    assert first and all(128 <= h.frame < 136 and h.match < 8 for h in first)
    # Two earlier stretches that are different places (no places given: frames far apart
    # in time are different places) make the third ambiguous; without the margin it closes.
    gated = _closures(LoopCloser(window=10, min_similarity=0.75, step_floor=False), codes)
    plain = _closures(LoopCloser(window=10, min_similarity=0.75, min_margin=0.0, step_floor=False), codes)
    assert not [h for h in gated if h.frame >= 256]
    assert [h for h in plain if h.frame >= 256]


@pytest.mark.parametrize("seed", range(3))
def test_earlier_passes_on_one_place_are_one_place(seed):
    # The mapper's view: the second stretch was put onto the first one's node, so the
    # third pass matches one place twice, and closes.
    codes = _tunnels(seed)
    node = np.arange(len(codes))
    node[128:136] = 0
    node[:8] = 0
    loop = LoopCloser(window=10, min_similarity=0.75, step_floor=False)
    loop.track_places(lambda n: node[:n])
    assert [h for h in _closures(loop, codes) if h.frame >= 256]


@pytest.mark.parametrize("seed", range(4))
def test_the_mapper_closes_a_third_pass_of_a_loop(seed):
    # Three passes over one stretch, each a noisy copy of it: the third matches the first
    # two alike, and only their being one place (the mapper's nodes) lets it close.
    rng = np.random.default_rng(40 + seed)
    base, b, c = walk(rng, 60), walk(rng, 60), walk(rng, 60)
    passes = [[noisy(rng, x, flips=5) for x in base] for _ in range(3)]
    run = passes[0] + b + passes[1] + c + passes[2]
    m = build_map([_code(x) for x in run], settings=HULL, **DET)
    first = set(m.assignment[:60])
    assert sum(k in first for k in m.assignment[120:180]) >= 50
    assert sum(k in first for k in m.assignment[240:]) >= 50


@pytest.mark.parametrize("bad", [-0.5, float("nan"), float("inf")])
def test_min_margin_must_be_finite_and_non_negative(bad):
    with pytest.raises(ValueError, match="min_margin"):
        LoopCloser(min_margin=bad)


def test_a_revisit_less_alike_than_the_next_frame_does_not_close():
    # Steps of 9 flips in 96 bits; a return whose frames differ from the earlier pass by
    # 24 bits is above the detector's floor but less alike than consecutive frames are.
    for seed in range(3):
        rng = np.random.default_rng(20 + seed)
        a, b = walk(rng, 60), walk(rng, 60)
        faint = [noisy(rng, x, flips=24) for x in a[:40]]
        close = [noisy(rng, x, flips=4) for x in a[:40]]
        weak = _closures(LoopCloser(min_similarity=0.6, min_z=2.5), [_code(x) for x in a + b + faint])
        plain = _closures(LoopCloser(min_similarity=0.6, min_z=2.5, step_floor=False),
                          [_code(x) for x in a + b + faint])
        assert plain and not weak
        assert _closures(LoopCloser(min_similarity=0.6, min_z=2.5), [_code(x) for x in a + b + close])


def test_the_step_floor_is_the_median_step_similarity():
    rng = np.random.default_rng(5)
    codes = [_code(x) for x in walk(rng, 41, flips=30)]
    steps = [1 - hct.distance(q, p) / q.total_bits for p, q in zip(codes, codes[1:])]
    lower_middle = sorted(steps)[(len(steps) - 1) // 2]  # 40 steps: the 20th from the bottom
    loop = LoopCloser(min_similarity=0.5)  # the cap: halfway from 0.5 to 1
    for c in codes:
        loop.step(c)
    assert loop.params()["step_floor"] == 1
    assert 0.5 < lower_middle < 0.75
    assert loop._floor == np.floor(lower_middle * 4096) / 4096
    # steps more alike than halfway from the floor to 1: the cap
    capped = LoopCloser(min_similarity=0.0)
    for c in codes:
        capped.step(c)
    assert capped._floor == 0.5


def test_a_high_frame_rate_still_closes():
    # Every frame held three times with a bit of sensor noise: the steps are nearly 1, and
    # the floor stops at halfway from the detector's floor to 1.
    for seed in range(3):
        rng = np.random.default_rng(30 + seed)
        a, b = walk(rng, 60), walk(rng, 60)
        run = a + b + [noisy(rng, x, flips=4) for x in a[:40]]
        held = [noisy(rng, x, flips=1) for x in run for _ in range(3)]
        m = build_map([_code(x) for x in held], settings=HULL, **DET)
        first = set(m.assignment[:180])
        assert sum(k in first for k in m.assignment[360:]) >= 90


@pytest.mark.parametrize("bad", [None, 1, "yes"])
def test_step_floor_must_be_a_bool(bad):
    with pytest.raises(TypeError, match="step_floor"):
        LoopCloser(step_floor=bad)
