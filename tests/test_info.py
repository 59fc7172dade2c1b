"""``hct info MAP`` and ``repr(Map)``: what a map holds, for every code kind."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import hct
from cli_run import run
from hct.mask import RingMask
from hct.pipeline import Settings
from hct.topomap import Map, build_map


def _images(n=12, size=(96, 72), seed=0):
    rng = np.random.default_rng(seed)
    base = [rng.integers(0, 255, (size[1], size[0], 3), dtype=np.uint8) for _ in range(3)]
    return [base[i * 3 // n] for i in range(n)]  # three scenes of n/3 frames


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    out = tmp_path_factory.mktemp("maps")
    ring = RingMask(center=(48.0, 36.0), inner=8.0, outer=34.0)
    found = {}
    for kind, kw in (("grid", {}), ("panorama", {}), ("polar", {"mask": ring})):
        m = build_map(_images(), settings=Settings(code=kind, **kw), min_gap=2)
        path = out / f"{kind}.hctmap"
        m.save(path)
        m.save_json(out / f"{kind}.json")
        found[kind] = (m, path)
    return found


@pytest.mark.parametrize("kind", ["grid", "panorama", "polar"])
def test_info_map_text_and_json_agree_with_the_map(maps, kind, capsys):
    m, path = maps[kind]
    rc, out, err = run(capsys, "info", path)
    assert rc == 0 and err == ""
    first = out.splitlines()[0]
    assert f"{kind} code" in first and f"{len(m.nodes)} node" in first and "12 frames" in first
    assert "scene change: criterion distance, min_similarity" in out and "min gap 2" in out
    assert ("ring: centre (48.0, 36.0)" in out) == (kind == "polar")
    assert ("field: rows" in out) == (kind == "panorama")
    rc, out, _ = run(capsys, "info", path, "--json")
    doc = json.loads(out)
    assert doc["kind"] == kind and doc["format"] == "binary"
    assert (doc["nodes"], doc["edges"], doc["frames"], doc["sessions"]) == (len(m.nodes), len(m.edges), 12, 1)
    assert doc["bytes_per_node"] == pytest.approx(np.mean([len(bytes(n.code)) for n in m.nodes]))
    assert doc["parameters"] == json.loads(json.dumps(m.settings.options))
    assert doc["scene_change"]["threshold"]["min_similarity"] == m.detection["min_similarity"]
    assert doc["time_span"] is None and doc["poses"] == {"with_pose": 0, "of": 12, "counted_over": "frames"}
    assert doc["file_bytes"] == path.stat().st_size
    # The JSON map gives the same description.
    rc, out, _ = run(capsys, "info", path.with_suffix(".json"), "--json")
    doc_json = json.loads(out)
    assert doc_json["format"] == "json"
    for k in ("kind", "parameters", "nodes", "edges", "frames", "scene_change", "ring", "field", "bytes_per_node"):
        assert doc_json[k] == doc[k], k


def test_info_hull_map_with_poses_and_times(tmp_path, capsys):
    codes = [hct.Code.from_bits(["0101", "11"]), hct.Code.from_bits(["0011", "10"])]
    frames = [hct.FrameCode(index=i, code=codes[i // 3], timestamp=10.0 + i, pose=(i, 0.0, 0.0))
              for i in range(6)]
    m = build_map(frames, settings=Settings(code="hull"), criterion="paper")
    m.save(tmp_path / "h.hctmap")
    rc, out, _ = run(capsys, "info", tmp_path / "h.hctmap")
    assert rc == 0
    assert "hull code" in out and "detector sift" in out and "criterion paper, eta1 0.75, eta2 0.25" in out
    assert "time span: 10.000 .. 15.000 s (5.000 s)" in out and "poses: 6 of 6 frames" in out
    # Without the per-frame section the nodes give the span and poses.
    m.without_frames().save(tmp_path / "n.hctmap")
    rc, out, _ = run(capsys, "info", tmp_path / "n.hctmap", "--json")
    doc = json.loads(out)
    assert doc["frames"] == 0 and doc["poses"]["counted_over"] == "nodes"
    assert doc["poses"]["with_pose"] == doc["poses"]["of"] == len(m.nodes)


def test_info_of_a_map_never_lets_ffmpeg_print(maps):
    # A map file once reached cv2.VideoCapture, and FFmpeg printed about MP3 frames.
    _, path = maps["grid"]
    p = subprocess.run([sys.executable, "-m", "hct.cli", "info", str(path)], capture_output=True, text=True)
    assert p.returncode == 0 and p.stderr == ""


def test_info_of_a_corrupt_map_is_one_line(maps, tmp_path, capsys):
    _, path = maps["grid"]
    bad = tmp_path / "bad.hctmap"
    bad.write_bytes(path.read_bytes()[:40])
    rc, out, err = run(capsys, "info", bad)
    assert rc == 2 and out == "" and err.count("\n") == 1 and "bad.hctmap" in err


@pytest.mark.parametrize("kind", ["grid", "polar"])
def test_repr_of_a_map_shows_its_kind(maps, kind):
    m, _ = maps[kind]
    r = repr(m)
    assert f"code='{kind}'" in r and "detector" not in r
    assert f"cols={m.settings.options['cols']}" in r if kind == "grid" else "sectors=64" in r
    hull = build_map([hct.Code.from_bits(["01"])], settings=Settings(code="hull"))
    assert repr(hull).startswith("Map(1 node, 0 edges, 1 frame, code='hull', detector='sift'")


def test_probing_a_file_that_is_no_video_prints_one_line(tmp_path):
    # FFmpeg prints "moov atom not found" for a broken .mp4 unless hct quiets it.
    bad = tmp_path / "x.mp4"
    bad.write_bytes(np.random.default_rng(1).integers(0, 256, 3000, dtype=np.uint8).tobytes())
    p = subprocess.run([sys.executable, "-m", "hct.cli", "info", str(bad)], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and p.stderr.startswith("hct: error: ")
