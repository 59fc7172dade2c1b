"""The Rust sequence accumulation (hct._core.SequenceFilter) against the NumPy reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hct import _core
from reference import sequence_costs, sequence_stream


@st.composite
def cases(draw):
    m = draw(st.integers(1, 24))
    n_nodes = draw(st.integers(1, max(1, m)))
    # nodes mostly in runs (as a map makes them), sometimes revisited
    nodes = sorted(draw(st.lists(st.integers(0, n_nodes - 1), min_size=m, max_size=m)))
    if draw(st.booleans()):
        nodes = draw(st.permutations(nodes))
    sessions = sorted(draw(st.lists(st.integers(0, 2), min_size=m, max_size=m)))
    edges = draw(st.lists(st.tuples(st.integers(0, n_nodes - 1), st.integers(0, n_nodes - 1)), max_size=6))
    q = draw(st.integers(1, 12))
    # few distinct values: ties and flat rows happen
    level = st.sampled_from([0.0, 0.25, 0.5, 0.5, 1.0, 0.1 * draw(st.integers(0, 10))])
    dists = [draw(st.lists(level, min_size=m, max_size=m)) for _ in range(q)]
    gaps = [1] + draw(st.lists(st.integers(1, 30), min_size=q - 1, max_size=q - 1))
    return m, n_nodes, nodes, sessions, edges, dists, gaps, draw(st.integers(1, 6)), draw(st.integers(1, 3))


@settings(max_examples=120, deadline=None)
@given(cases())
def test_streaming_costs_equal_the_reference(case):
    m, n_nodes, nodes, sessions, edges, dists, gaps, length, max_step = case
    f = _core.SequenceFilter(nodes, sessions, edges, n_nodes, length=length, max_step=max_step, speed_prior=False)
    for k in range(len(dists)):
        f.push(np.asarray(dists[k], dtype=np.float64), gaps[k])
        want = sequence_costs(dists[: k + 1], gaps[: k + 1], nodes, sessions, edges, length=length, max_step=max_step)
        np.testing.assert_allclose(f.costs(), want, rtol=1e-9, atol=1e-9)
        assert f.rows == min(k + 1, length)


@st.composite
def runs(draw):
    """A query driving along a segment at a steady speed (sometimes stopping, sometimes
    skipping frames) over noisy distances: long enough for the speed prior to answer."""
    m = draw(st.integers(20, 40))
    sessions = sorted(draw(st.lists(st.integers(0, 1), min_size=m, max_size=m)))
    nodes = [j // draw(st.integers(2, 5)) for j in range(m)]
    edges = [(nodes[0], nodes[-1])] if draw(st.booleans()) else []
    speed = draw(st.sampled_from([-1.5, -1.0, -0.5, 0.5, 0.8, 1.0, 1.3, 2.0]))
    q = draw(st.integers(60, 110))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    gaps = [1] + [int(g) for g in rng.choice([1, 1, 1, 1, 2, 3], q - 1)]
    stop = draw(st.integers(0, q))  # the query stands still for 15 frames from here
    pos, dists = (m - 1 if speed < 0 else 0) + rng.normal(0, 0.5), []
    for k in range(q):
        if not stop <= k < stop + 15:
            pos = (pos + speed * gaps[k]) % m
        d = np.minimum(1.0, np.abs(np.arange(m) - pos) / 4) + rng.normal(0, draw(st.sampled_from([0.05, 0.3])), m)
        dists.append(np.round(d, 2))  # rounding makes ties
    return m, nodes, sessions, edges, dists, gaps, draw(st.integers(1, 12)), draw(st.integers(1, 3))


@settings(max_examples=40, deadline=None)
@given(runs())
def test_speed_prior_equals_the_reference(case):
    m, nodes, sessions, edges, dists, gaps, length, max_step = case
    n_nodes = max(nodes) + 1
    f = _core.SequenceFilter(nodes, sessions, edges, n_nodes, length=length, max_step=max_step)
    want = sequence_stream(dists, gaps, nodes, sessions, edges, length=length, max_step=max_step)
    for d, g, (costs, speed) in zip(dists, gaps, want):
        f.push(np.asarray(d, dtype=np.float64), g)
        np.testing.assert_allclose(f.costs(), costs, rtol=1e-9, atol=1e-9)
        assert (f.speed is None) == (speed is None) and (speed is None or abs(f.speed - speed) < 1e-12)


def _steady(speed, q, m=400, stop=None):
    """Distances of a query moving ``speed`` mapping frames per frame (standing still
    over the frames of ``stop``), plus a hub unit near every query."""
    rng = np.random.default_rng(3)
    out = []
    pos = 5.0
    for k in range(q):
        if stop is None or k not in stop:
            pos += speed
        d = np.minimum(1.0, np.abs(np.arange(m) - pos) / 3) + rng.normal(0, 0.2, m)
        d[200] = 0.3
        out.append(d)
    return out


def test_the_prior_measures_a_steady_run_and_lets_go_at_a_stop():
    f = _core.SequenceFilter([j // 10 for j in range(400)], [0] * 400, [], 40, length=10, max_step=2)
    speeds = []
    for d in _steady(1.5, 200, stop=range(120, 200)):
        f.push(d, 1)
        speeds.append(f.speed)
    assert all(s is None for s in speeds[:59])  # 50 local speeds need 60 answers
    assert all(s is not None and abs(s - 1.5) < 0.15 for s in speeds[70:120])
    assert all(s is None for s in speeds[170:])  # stopped: the DP answers again
    f.reset()
    assert f.speed is None and f.rows == 0


def test_the_prior_is_off_when_asked():
    f = _core.SequenceFilter([j // 10 for j in range(400)], [0] * 400, [], 40, length=10, max_step=2, speed_prior=False)
    for d in _steady(1.0, 120):
        f.push(d, 1)
        assert f.speed is None


def test_a_straight_run_wins_and_reset_forgets():
    f = _core.SequenceFilter(list(range(10)), [0] * 10, [], 10, length=4, max_step=2)
    for q in range(4):
        d = np.ones(10)
        d[2 + 2 * q] = 0.0  # the query moves at twice the mapping speed
        f.push(d, 1)
    assert int(np.argmin(f.costs())) == 8
    f.reset()
    assert f.rows == 0 and not f.costs().any()


@pytest.mark.parametrize("kwargs, words", [
    (dict(nodes=[], sessions=[], edges=[], n_nodes=0, length=2, max_step=1), "at least one mapping frame"),
    (dict(nodes=[0, 1], sessions=[0], edges=[], n_nodes=2, length=2, max_step=1), "sessions"),
    (dict(nodes=[0, 3], sessions=[0, 0], edges=[], n_nodes=2, length=2, max_step=1), "outside"),
    (dict(nodes=[0, 1], sessions=[0, 0], edges=[(0, 5)], n_nodes=2, length=2, max_step=1), "edge"),
    (dict(nodes=[0], sessions=[0], edges=[], n_nodes=1, length=0, max_step=1), "length"),
    (dict(nodes=[0], sessions=[0], edges=[], n_nodes=1, length=1, max_step=0), "max_step"),
])
def test_bad_arguments_raise_value_errors(kwargs, words):
    with pytest.raises(ValueError, match=words):
        _core.SequenceFilter(kwargs.pop("nodes"), kwargs.pop("sessions"), kwargs.pop("edges"), kwargs.pop("n_nodes"), **kwargs)


def test_bad_rows_raise_value_errors():
    f = _core.SequenceFilter([0, 1], [0, 0], [], 2, length=2, max_step=1)
    with pytest.raises(ValueError, match="expected 2"):
        f.push(np.zeros(3), 1)
    with pytest.raises(ValueError, match="not finite"):
        f.push(np.array([0.0, np.nan]), 1)
    with pytest.raises(ValueError, match="gap"):
        f.push(np.zeros(2), 0)
    assert f.rows == 0
