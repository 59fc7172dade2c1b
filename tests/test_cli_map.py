"""``hct map`` on what a new user gives it: warnings for suspicious node counts."""

from __future__ import annotations

import re

import cv2
import numpy as np
import pytest

from cli_run import run
from hct.scene import DEFAULT_MIN_SIMILARITY


def _write_run(folder, scenes, per_scene, seed=0):
    folder.mkdir()
    rng = np.random.default_rng(seed)
    k = 0
    for _ in range(scenes):
        small = rng.integers(0, 255, (6, 8, 3), dtype=np.uint8)
        img = cv2.resize(small, (96, 72), interpolation=cv2.INTER_CUBIC)
        for _ in range(per_scene):
            cv2.imwrite(str(folder / f"f{k:03d}.png"), img)
            k += 1
    return folder


@pytest.fixture(scope="module")
def one_scene(tmp_path_factory):
    return _write_run(tmp_path_factory.mktemp("one") / "run", 1, 24)


@pytest.fixture(scope="module")
def many_scenes(tmp_path_factory):
    return _write_run(tmp_path_factory.mktemp("many") / "run", 24, 1)


def test_one_node_from_many_frames_warns_naming_the_threshold(one_scene, tmp_path, capsys):
    rc, _, err = run(capsys, "map", one_scene, "--code", "grid", "-o", tmp_path / "m.hctmap", "-q")
    assert rc == 0
    assert err.startswith("hct: warning: 1 node from 24 frames") and err.count("\n") == 1
    assert "raise --min-similarity" in err and f"{DEFAULT_MIN_SIMILARITY['grid']}" in err


def test_a_node_per_frame_warns(many_scenes, tmp_path, capsys):
    rc, _, err = run(capsys, "map", many_scenes, "--code", "grid", "--min-gap", "1", "-o", tmp_path / "m.hctmap", "-q")
    assert rc == 0
    # 23 or 24: with the grid default of issue 16 one pair of these random scenes may be within the threshold
    assert re.search(r"\b2[34] nodes from 24 frames", err) and "lower --min-similarity" in err


def test_a_plausible_map_does_not_warn(tmp_path, capsys):
    run_dir = _write_run(tmp_path / "r", 4, 6)
    rc, _, err = run(capsys, "map", run_dir, "--code", "grid", "-o", tmp_path / "m.hctmap")
    assert rc == 0 and "warning" not in err and "4 nodes" in err


def test_summary_says_1_node(one_scene, tmp_path, capsys):
    rc, _, err = run(capsys, "map", one_scene, "--code", "grid", "-o", tmp_path / "m.hctmap")
    assert rc == 0 and ", 1 node," in err and "1 nodes" not in err


def test_several_folders_are_one_run_in_order(tmp_path, capsys, monkeypatch):
    a = _write_run(tmp_path / "a", 2, 6, seed=1)
    b = _write_run(tmp_path / "b", 2, 5, seed=2)
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(capsys, "map", a, b, "--code", "grid", "-q")
    assert rc == 0, err
    import hct

    m = hct.Map.load(tmp_path / "a.hctmap")  # the default name: the first input's
    assert [f.index for f in m.frames] == list(range(22))
    alone = [hct.Map.load(p) for p in _maps_of_each(tmp_path, capsys, a, b)]
    # Each input's frames give the same codes as when mapped alone, in order.
    assert [n.code for n in m.nodes][:1] == [alone[0].nodes[0].code]
    assert any(n.code == alone[1].nodes[0].code for n in m.nodes)


def _maps_of_each(tmp_path, capsys, *folders):
    out = []
    for i, folder in enumerate(folders):
        path = tmp_path / f"alone{i}.hctmap"
        rc, _, err = run(capsys, "map", folder, "--code", "grid", "-o", path, "-q")
        assert rc == 0, err
        out.append(path)
    return out


def test_start_stop_with_several_folders_is_refused(tmp_path, capsys):
    a = _write_run(tmp_path / "a", 1, 3)
    b = _write_run(tmp_path / "b", 1, 3, seed=5)
    rc, _, err = run(capsys, "map", a, b, "--code", "grid", "--start", "1", "-o", tmp_path / "m.hctmap")
    assert rc == 2 and "--start/--stop" in err and not (tmp_path / "m.hctmap").exists()


def test_map_never_overwrites_without_force(one_scene, tmp_path, capsys):
    out = tmp_path / "m.hctmap"
    out.write_bytes(b"precious")
    rc, _, err = run(capsys, "map", one_scene, "--code", "grid", "-o", out)
    assert rc == 2 and "--force" in err and err.count("\n") == 1
    assert out.read_bytes() == b"precious"
    rc, _, err = run(capsys, "map", one_scene, "--code", "grid", "-o", out, "--force", "-q")
    assert rc == 0 and out.read_bytes().startswith(b"HCTMAP\0")


def test_export_defaults_to_the_map_name(one_scene, tmp_path, capsys, monkeypatch):
    pytest.importorskip("networkx")
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(capsys, "map", one_scene, "--code", "grid", "-q")
    assert rc == 0 and (tmp_path / "run.hctmap").is_file()
    rc, _, err = run(capsys, "export", "run.hctmap")
    assert rc == 0 and (tmp_path / "run.graphml").is_file()
    rc, _, err = run(capsys, "export", "run.hctmap")
    assert rc == 2 and "--force" in err
    rc, _, err = run(capsys, "export", "run.hctmap", "--format", "json")
    assert rc == 0 and (tmp_path / "run.json").is_file()


def test_sessions_each_input_its_own_session(tmp_path, capsys):
    # 20 scenes: enough different places for the loop closer's z-score to find the revisit
    a = _write_run(tmp_path / "a", 20, 5, seed=1)
    b = _write_run(tmp_path / "b", 4, 5, seed=2)
    out = tmp_path / "ab.hctmap"
    rc, _, err = run(capsys, "map", a, b, a, "--sessions", "--code", "grid", "--min-gap", "1", "-o", out)
    assert rc == 0, err
    from hct.topomap import Map

    m = Map.load(out)
    assert [f.session for f in m.frames] == [0] * 100 + [1] * 20 + [2] * 100
    # The third session is the first run again: no new node, and its frames on the first run's nodes.
    assert len(m.nodes) == len(set(m.assignment[:120]))
    assert m.assignment[120:] == m.assignment[:100]
    assert "session 1" in err and "extended the map" in err
    rc, info, _ = run(capsys, "info", out)
    assert "220 frames, 3 sessions" in info.splitlines()[0]
    # Without --sessions the same inputs are one run.
    rc, _, _ = run(capsys, "map", a, b, "--code", "grid", "-o", tmp_path / "one.hctmap")
    assert {f.session for f in Map.load(tmp_path / "one.hctmap").frames} == {0}


def test_sessions_refuses_image_files_and_one_input(tmp_path, capsys):
    a = _write_run(tmp_path / "a", 2, 3)
    rc, _, err = run(capsys, "map", a, "--sessions", "-o", tmp_path / "x.hctmap")
    assert rc == 2 and "two or more INPUTs" in err and not (tmp_path / "x.hctmap").exists()
    files = sorted(str(p) for p in a.iterdir())
    rc, _, err = run(capsys, "map", *files, "--sessions", "-o", tmp_path / "x.hctmap")
    assert rc == 2 and "is an image file" in err and not (tmp_path / "x.hctmap").exists()
