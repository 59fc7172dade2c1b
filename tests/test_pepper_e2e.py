"""End to end on real images: the Pepper robot's topological map data (QUT).

Mapping run: the seven ``Edge_XY`` folders of the forward loop PepperHome -> Harvey ->
Rob1 -> Peter -> ROb2 -> Cartman -> Belinda -> PepperHome (tmap/conf.txt), in route
order, every other keyframe; each frame is labelled by its segment ("Harvey-Rob1"),
so the folder boundaries are the known place transitions. Query runs: the keyframes in
between (same route, labelled the same way) and the 67 reference keyframes of
``offlinetest/kfls`` (grey, unlabelled). Default detector (SIFT), 320x240 frames; about
20-30 s on two cores.

The checks are about consistency (every frame gets a node, scores in range, files round
trip, the loaded map gives the same answers), not about the recognition rate: on this
perspective-camera data HCT codes are barely better than chance (PAPER-NOTES 14), and
that is measured by the evaluation, not asserted here.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import hct
from hct.io import Frame, read_sequence
from hct.localize import Localizer
from hct.mapfile import sizes
from hct.pipeline import Settings, encode_frames
from hct.topomap import Map, build_map
from realdata import DATA as REAL
from realdata import needs

DATA = REAL / "pepper"
TMAP = DATA / "tmap"

pytestmark = [needs("pepper", "tmap", "conf.txt"), pytest.mark.slow]  # end to end on the real data


def read_conf():
    nodes, edges, section = {}, {}, None
    for line in (TMAP / "conf.txt").read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] in ("Nodes", "Edges", "Branches"):
            section = parts[0]
        elif section == "Nodes":
            nodes[int(parts[1])] = parts[0]
        elif section == "Edges":
            edges[parts[0]] = (int(parts[1]), int(parts[2]))
    return nodes, edges


def forward_loop():
    """Edge folders of the loop 0 -> 1 -> ... -> 6 -> 0, with their segment labels."""
    nodes, edges = read_conf()
    by_ends = {ends: name for name, ends in edges.items()}
    route, here = [], 0
    while True:
        nxt = here + 1 if (here, here + 1) in by_ends else 0
        name = by_ends[(here, nxt)]
        route.append((name, f"{nodes[here]}-{nodes[nxt]}"))
        here = nxt
        if here == 0:
            return route


def route_frames(parity):
    """Lazily read frames of the forward loop; position-based indices over the whole route."""
    pos = 0
    for folder, label in forward_loop():
        for f in read_sequence(TMAP / folder):
            if pos % 2 == parity:
                yield Frame(pos, f.image, f.path, None, None, label)
            pos += 1


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    m = build_map(route_frames(0), code="hull", criterion="distance")
    path = tmp_path_factory.mktemp("pepper") / "pepper.hctmap"
    size = m.save(path)
    return m, path, size


def test_route_matches_conf():
    route = forward_loop()
    assert [name for name, _ in route] == ["Edge_01", "Edge_12", "Edge_23", "Edge_34", "Edge_45", "Edge_56", "Edge_60"]
    assert route[0][1] == "PepperHome-Harvey" and route[-1][1] == "Belinda-PepperHome"


def test_map_is_consistent(built):
    m, _, _ = built
    n_route = sum(len(read_sequence(TMAP / f)) for f, _ in forward_loop())
    assert m.frames_read == (n_route + 1) // 2 and m.frames_skipped == 0
    assert m.settings == Settings(code="hull", image_size=(320, 240), version=hct.__version__)
    assert m.detection["criterion"] == "distance"
    assert len(m) >= 2
    # Assignment: non-decreasing, each node starts at its own frame.
    assert list(m.assignment) == sorted(m.assignment)
    starts = [m.frames[i].index for i in range(len(m.frames)) if i == 0 or m.assignment[i] != m.assignment[i - 1]]
    assert starts == [n.frame for n in m.nodes]
    assert m.edges == tuple((i, i + 1) for i in range(len(m) - 1))
    labels = {lab for _, lab in forward_loop()}
    for node in m.nodes:
        mine = [f.label for f, a in zip(m.frames, m.assignment) if a == node.id]
        assert node.label in labels
        assert mine.count(node.label) == max(mine.count(x) for x in set(mine))
        assert node.code.num_layers == 2


def test_saved_map_round_trips(built, tmp_path):
    m, path, size = built
    loaded = Map.load(path)
    assert loaded == m
    assert size == sizes(m) and size.total == path.stat().st_size
    assert size.frames > 0 and size.map < 60 * len(m) + 400
    m.save_json(tmp_path / "pepper.json")
    assert Map.load_json(tmp_path / "pepper.json") == m


def test_building_from_precomputed_codes_gives_the_same_map(built):
    m, _, _ = built
    codes = list(encode_frames(route_frames(0), m.settings))
    again = build_map(codes, settings=m.settings, criterion="distance")
    assert again == m
    # The paper's own criterion on the same codes: it works, with however few nodes.
    paper = build_map(codes, settings=m.settings)
    assert len(paper) >= 1 and len(paper.assignment) == len(codes)


@pytest.mark.parametrize("rule, filt", [("hamming", None), ("paper", "hmm")])
def test_localise_between_keyframes(built, rule, filt):
    m, path, _ = built
    loaded = Map.load(path)
    a = Localizer(m, rule=rule, filter=filt, k=3).localize(route_frames(1))
    b = Localizer(loaded, rule=rule, filter=filt, k=3).localize(route_frames(1))
    assert a == b
    n_route = sum(len(read_sequence(TMAP / f)) for f, _ in forward_loop())
    assert len(a) == n_route // 2 and a.frames_skipped == 0
    labels = {lab for _, lab in forward_loop()}
    for r in a:
        assert r.frame % 2 == 1
        assert 0 <= r.node < len(m)
        assert r.label == m.nodes[r.node].label
        assert r.true_label in labels
        assert 0.0 <= r.score <= 1.0
        assert len(r.top_k) == min(3, len(m)) and r.top_k[0][0] == r.node
        assert len({j for j, _ in r.top_k}) == len(r.top_k)
        if filt is None:
            assert [s for _, s in r.top_k] == sorted((s for _, s in r.top_k), reverse=True)
    acc = a.label_accuracy()
    assert acc is not None and 0.0 <= acc <= 1.0


def test_localise_offline_keyframes(built):
    m, path, _ = built
    kfls = read_sequence(DATA / "offlinetest" / "kfls")
    res = Localizer(Map.load(path), filter="hmm").localize(kfls)
    assert len(res) == len(kfls) == 67
    assert [r.frame for r in res] == list(range(67))
    assert [Path(r.path).name for r in res][:2] == ["imgx_00050.png", "imgx_00057.png"]
    assert all(r.true_label is None and r.correct is None for r in res)
    assert all(0 <= r.node < len(m) and 0.0 <= r.score <= 1.0 for r in res)
    assert res.label_accuracy() is None
