"""``hct map`` on what a new user gives it: warnings for suspicious node counts."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cli_run import run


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
    assert "raise --min-similarity" in err and "0.58" in err


def test_a_node_per_frame_warns(many_scenes, tmp_path, capsys):
    rc, _, err = run(capsys, "map", many_scenes, "--code", "grid", "--min-gap", "1", "-o", tmp_path / "m.hctmap", "-q")
    assert rc == 0
    assert "24 nodes from 24 frames" in err and "lower --min-similarity" in err


def test_a_plausible_map_does_not_warn(tmp_path, capsys):
    run_dir = _write_run(tmp_path / "r", 4, 6)
    rc, _, err = run(capsys, "map", run_dir, "--code", "grid", "-o", tmp_path / "m.hctmap")
    assert rc == 0 and "warning" not in err and "4 nodes" in err


def test_summary_says_1_node(one_scene, tmp_path, capsys):
    rc, _, err = run(capsys, "map", one_scene, "--code", "grid", "-o", tmp_path / "m.hctmap")
    assert rc == 0 and ", 1 node," in err and "1 nodes" not in err
