"""The map as a networkx graph (Map.to_networkx, hct.graph) and 'hct export'."""

from __future__ import annotations

import json
import sys
from collections import deque

import pytest

nx = pytest.importorskip("networkx")

import hct  # noqa: E402
from hct.cli import main  # noqa: E402
from hct.io import Frame  # noqa: E402
from hct.synth import FloorPlan, Lighting, Tour, render_tour  # noqa: E402
from hct.topomap import Map  # noqa: E402


@pytest.fixture(scope="module")
def demo_map():
    """A map of a rendered demo tour, with labels and poses (ORB keeps it fast)."""
    plan = FloorPlan.generate(seed=3)
    frames = [Frame(f.index, f.image, None, f.timestamp, f.pose, f.label)
              for f in render_tour(plan, Tour.mapping(plan, frames=50), size=(160, 120),
                                   lighting=Lighting.day(), seed=1)]
    m = hct.build_map(frames, detector="orb")
    assert len(m) >= 4 and len({n.label for n in m.nodes}) >= 2
    return m


def bfs_hops(m: Map, a: int, b: int) -> int:
    seen, todo = {a: 0}, deque([a])
    while todo:
        n = todo.popleft()
        for k in m.neighbours(n):
            if k not in seen:
                seen[k] = seen[n] + 1
                todo.append(k)
    return seen[b]


def test_nodes_and_edges(demo_map):
    g = demo_map.to_networkx()
    assert isinstance(g, nx.Graph) and not g.is_directed()
    assert sorted(g.nodes) == [n.id for n in demo_map.nodes]
    for n in demo_map.nodes:
        d = g.nodes[n.id]
        assert d["label"] == n.label and d["frame"] == n.frame and d["timestamp"] == n.timestamp
        assert d["pose"] == n.pose
        assert hct.Code.from_bytes(d["code"]) == n.code and isinstance(d["code"], bytes)
    assert {frozenset(e) for e in g.edges} == {frozenset(e) for e in demo_map.edges}
    # The mapping run passes each consecutive pair once.
    assert all(d["transitions"] == 1 for _, _, d in g.edges(data=True))
    assert all(d["distance"] > 0 for _, _, d in g.edges(data=True))
    assert g.graph["settings"]["detector"] == "orb"


def test_transitions_counted_from_the_assignment(demo_map):
    import dataclasses

    # A run that goes 0 -> 1 -> 0 -> 1 moves between the two nodes three times.
    n0, n1 = demo_map.nodes[:2]
    frames = demo_map.frames[:6]
    m = dataclasses.replace(demo_map, nodes=(n0, n1), edges=((0, 1),), assignment=(0, 0, 1, 0, 1, 1), frames=frames)
    assert m.to_networkx().edges[0, 1]["transitions"] == 3
    # Saved without its frames, each map edge counts once.
    assert m.without_frames().to_networkx().edges[0, 1]["transitions"] == 1


def test_shortest_path_between_labelled_nodes(demo_map):
    g = demo_map.to_networkx()
    first = demo_map.nodes[0]
    other = next(n for n in reversed(demo_map.nodes) if n.label != first.label)
    path = nx.shortest_path(g, first.id, other.id)
    assert path[0] == first.id and path[-1] == other.id
    edges = {frozenset(e) for e in demo_map.edges}
    assert all(frozenset(p) in edges for p in zip(path, path[1:]))
    assert len(path) - 1 == bfs_hops(demo_map, first.id, other.id)
    # In metres, along the same edges.
    metric = nx.shortest_path(g, first.id, other.id, weight="distance")
    assert all(frozenset(p) in edges for p in zip(metric, metric[1:]))
    assert g.nodes[other.id]["label"] == other.label


def test_export_graphml_and_json(demo_map, tmp_path, capsys):
    mp = tmp_path / "demo.hctmap"
    demo_map.save(mp)
    assert main(["export", str(mp), "-o", str(tmp_path / "demo.graphml")]) == 0
    assert main(["export", str(mp), "-o", str(tmp_path / "demo.json"), "-q"]) == 0
    err = capsys.readouterr().err
    assert "as graphml" in err and "written to" in err

    g = nx.read_graphml(tmp_path / "demo.graphml", node_type=int)
    doc = json.loads((tmp_path / "demo.json").read_text())
    try:
        h = nx.node_link_graph(doc, edges="links")
    except TypeError:  # networkx < 3.4
        h = nx.node_link_graph(doc)
    for graph in (g, h):
        assert sorted(graph.nodes) == list(range(len(demo_map)))
        assert {frozenset(e) for e in graph.edges} == {frozenset(e) for e in demo_map.edges}
        for n in demo_map.nodes:
            d = graph.nodes[n.id]
            assert d["label"] == n.label and d["frame"] == n.frame
            assert (d["x"], d["y"], d["yaw"]) == pytest.approx(n.pose)
            assert hct.Code.from_bytes(bytes.fromhex(d["code_hex"])) == n.code
            assert d["bits"] == " ".join(n.code.bits)
        assert json.loads(graph.graph["settings"])["detector"] == "orb"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.graphml", "demo.hctmap", "demo.json"]


def test_export_errors(demo_map, tmp_path, capsys):
    mp = tmp_path / "demo.hctmap"
    demo_map.save(mp)
    for argv, word in ((["export", mp, "-o", tmp_path / "g.gexf"], "cannot tell the format"),
                       (["export", tmp_path / "none.hctmap", "-o", tmp_path / "g.json"], "no such map file"),
                       (["export", mp, "-o", tmp_path / "missing" / "g.json"], "does not exist")):
        rc = main([str(a) for a in argv])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and word in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.hctmap"]


def test_missing_networkx_names_the_extra(demo_map, tmp_path, monkeypatch, capsys):
    from hct._extras import MissingExtraError

    monkeypatch.setitem(sys.modules, "networkx", None)
    with pytest.raises(MissingExtraError, match=r"hull-census\[graph\]"):
        demo_map.to_networkx()
    mp = tmp_path / "demo.hctmap"
    demo_map.save(mp)
    rc = main(["export", str(mp), "-o", str(tmp_path / "g.graphml")])
    err = capsys.readouterr().err
    assert rc == 2 and "pip install 'hull-census[graph]'" in err and "Traceback" not in err
