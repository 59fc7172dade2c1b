"""Maps that grow: build_map(frames, extend=old) and hct map --extend."""

import os

import numpy as np
import pytest

import hct
from cli_run import run
from hct.pipeline import Settings
from hct.topomap import build_map
from test_closure import DET, HULL, _code, noisy, walk


def _codes(bits):
    return [_code(x) for x in bits]


def test_a_map_extended_with_its_own_run_adds_no_node():
    rng = np.random.default_rng(4)
    codes = _codes(walk(rng, 120))
    old = build_map(codes, settings=HULL, **DET)
    new = build_map(codes, extend=old, **DET)
    assert len(new) == len(old)
    assert new.nodes == old.nodes
    assert new.assignment[len(codes):] == old.assignment
    assert [f.session for f in new.frames] == [0] * 120 + [1] * 120
    assert new.frames[:120] == old.frames


def test_old_nodes_are_kept_bit_exact_and_new_places_make_new_nodes():
    rng = np.random.default_rng(5)
    a, b = walk(rng, 80), walk(rng, 80)
    labelled = [hct.pipeline.FrameCode(i, c, label=f"a{i // 20}") for i, c in enumerate(_codes(a))]
    old = build_map(labelled, settings=HULL, **DET)
    # The second session drives the first stretch again (with noise), then somewhere new.
    second = [noisy(rng, x) for x in a[:50]] + b
    new = build_map(_codes(second), extend=old, **DET)
    assert new.nodes[:len(old)] == old.nodes
    assert [bytes(n.code) for n in new.nodes[:len(old)]] == [bytes(n.code) for n in old.nodes]
    assert new.labels[:len(old)] == old.labels
    assert set(old.edges) <= set(new.edges)
    on = new.assignment[len(a):]
    assert all(k < len(old) for k in on[5:50])          # the known stretch: old nodes
    assert all(k >= len(old) for k in on[60:])          # the new stretch: new nodes
    assert len(new) > len(old)
    assert new.frames_read == old.frames_read + len(second)
    # A map that grew loads back the same, sessions included.
    assert hct.Map.from_bytes(new.to_bytes()) == new
    assert hct.Map.from_json(new.to_json()) == new


def test_a_map_grows_session_after_session():
    rng = np.random.default_rng(6)
    a = walk(rng, 60)
    m = build_map(_codes(a), settings=HULL, **DET)
    for _ in range(2):
        m = build_map(_codes([noisy(rng, x) for x in a]), extend=m, **DET)
    assert sorted({f.session for f in m.frames}) == [0, 1, 2]


def test_other_settings_or_detection_are_refused():
    rng = np.random.default_rng(7)
    old = build_map(_codes(walk(rng, 20)), settings=HULL, **DET)
    with pytest.raises(ValueError, match="code='grid' differs from the map's code='hull'"):
        build_map(_codes(walk(rng, 5)), extend=old, code="grid", **DET)
    with pytest.raises(ValueError, match="other settings"):
        build_map(_codes(walk(rng, 5)), extend=old, settings=Settings(code="hull", layers=3), **DET)
    with pytest.raises(ValueError, match="min_similarity"):
        build_map(_codes(walk(rng, 5)), extend=old, criterion="distance", min_similarity=0.5)
    with pytest.raises(ValueError, match="without its frames"):
        build_map(_codes(walk(rng, 5)), extend=old.without_frames(), **DET)
    with pytest.raises(TypeError, match="extend must be a hct.Map"):
        build_map(_codes(walk(rng, 5)), extend="old.hctmap", **DET)


def test_codes_of_another_kind_are_refused():
    rng = np.random.default_rng(8)
    old = build_map(_codes(walk(rng, 20)), settings=HULL, **DET)
    grid = hct.encode_image(rng.integers(0, 255, (48, 64), dtype=np.uint8), kind="grid")
    with pytest.raises(ValueError):
        build_map([grid] * 3, extend=old, **DET)


# --------------------------------------------------------------------------- CLI

@pytest.fixture(scope="module")
def frames_dir(tmp_path_factory):
    from hct.synth import FloorPlan, Lighting, Tour, render_tour, write_sequence

    root = tmp_path_factory.mktemp("grow")
    plan = FloorPlan.generate(seed=2)
    write_sequence(render_tour(plan, Tour.mapping(plan, frames=50), size=(192, 144), lighting=Lighting.day(), seed=0),
                   root / "run")
    return root / "run"


def assert_one_line_error(rc, err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("hct: error: "), err


def test_cli_extend_with_its_own_run(capsys, tmp_path, frames_dir):
    old = tmp_path / "old.hctmap"
    rc, _, err = run(capsys, "map", frames_dir, "-o", old, "--code", "grid")
    assert rc == 0, err
    assert "loop closure" in err
    rc, _, err = run(capsys, "map", frames_dir, "--extend", old, "-o", tmp_path / "new.hctmap")
    assert rc == 0, err
    a, b = hct.Map.load(old), hct.Map.load(tmp_path / "new.hctmap")
    assert len(b) == len(a) and b.nodes == a.nodes
    assert "0 new nodes" in err and f"{len(b.frames) // 2} of {len(b.frames) // 2} frames on old nodes" in err
    # Replacing the old map in place: allowed when -o names it, and atomic.
    rc, _, err = run(capsys, "map", frames_dir, "--extend", old, "-o", old)
    assert rc == 0, err
    assert {f.session for f in hct.Map.load(old).frames} == {0, 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.hctmap", "old.hctmap"]


def test_cli_extend_bad_input(capsys, tmp_path, frames_dir):
    old = tmp_path / "old.hctmap"
    assert run(capsys, "map", frames_dir, "-o", old, "--code", "grid")[0] == 0
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "new.hctmap"
    # a map of another kind
    rc, _, err = run(capsys, "map", frames_dir, "--extend", old, "--code", "polar", "-o", out)
    assert_one_line_error(rc, err)
    assert "code" in err and "grid" in err
    # a corrupt map
    bad = tmp_path / "bad.hctmap"
    bad.write_bytes(old.read_bytes()[:-9] + b"garbage!!")
    rc, _, err = run(capsys, "map", frames_dir, "--extend", bad, "-o", out)
    assert_one_line_error(rc, err)
    # -o reaching the old map through a link
    link = tmp_path / "link.hctmap"
    os.symlink(old, link)
    rc, _, err = run(capsys, "map", frames_dir, "--extend", old, "-o", link)
    assert_one_line_error(rc, err)
    assert "another path" in err
    # --json naming the old map
    rc, _, err = run(capsys, "map", frames_dir, "--extend", old, "-o", out, "--json", old)
    assert_one_line_error(rc, err)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(before + ["bad.hctmap", "link.hctmap"])
    assert hct.Map.load(old).frames[-1].session == 0


def test_cli_extend_refuses_the_default_output_when_it_is_the_old_map(capsys, tmp_path, frames_dir, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run(capsys, "map", frames_dir, "--code", "grid")[0] == 0  # -> run.hctmap, the default name
    before = (tmp_path / "run.hctmap").read_bytes()
    rc, _, err = run(capsys, "map", frames_dir, "--extend", "run.hctmap")
    assert_one_line_error(rc, err)
    assert "default output" in err
    assert (tmp_path / "run.hctmap").read_bytes() == before
    # another existing file still needs --force
    (tmp_path / "other.hctmap").write_bytes(before)
    rc, _, err = run(capsys, "map", frames_dir, "--extend", "run.hctmap", "-o", "other.hctmap")
    assert_one_line_error(rc, err)
    assert run(capsys, "map", frames_dir, "--extend", "run.hctmap", "-o", "other.hctmap", "--force")[0] == 0


def test_a_map_without_frame_codes_grows_from_its_node_codes():
    from pathlib import Path

    old = hct.Map.load(Path(__file__).parent / "fixtures" / "v1-grid-frames.hctmap")  # format 1: no frame codes
    assert not old.has_frame_codes
    codes = [c for c in old.codes for _ in range(3)]
    det = {k: old.detection[k] for k in ("criterion", "min_similarity", "min_gap")}
    new = build_map(codes, extend=old, **det)
    assert new.nodes[:len(old)] == old.nodes and new.frames[:len(old.frames)] == old.frames
    assert [f.session for f in new.frames[len(old.frames):]] == [1] * len(codes)
    # The first frame is an old node's code: the session starts on that node.
    assert new.assignment[len(old.frames)] == 0


def test_cli_extend_from_a_json_map_and_plot_by_session(capsys, tmp_path, frames_dir):
    old_json = tmp_path / "old.json"
    assert run(capsys, "map", frames_dir, "-o", tmp_path / "old.hctmap", "--json", old_json, "--code", "grid")[0] == 0
    rc, _, err = run(capsys, "map", frames_dir, "--extend", old_json, "-o", tmp_path / "new.hctmap")
    assert rc == 0, err
    new = hct.Map.load(tmp_path / "new.hctmap")
    assert {f.session for f in new.frames} == {0, 1}
    from hct.plot import plot_map

    fig = plot_map(new)
    assert fig.axes[0].get_title().startswith("map of 2 sessions")
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()][:2] == [
        "session 0 (50 frames)", "session 1 (50 frames)"]
    rc, _, err = run(capsys, "plot", tmp_path / "new.hctmap", "-o", tmp_path / "new.png")
    assert rc == 0 and (tmp_path / "new.png").read_bytes()[:4] == b"\x89PNG"


def test_plot_draws_loop_closure_edges():
    from hct.plot import LOOP_COLOUR, plot_map
    from hct.pipeline import FrameCode

    rng = np.random.default_rng(0)
    a, b = walk(rng, 60), walk(rng, 60)
    bits = a + b + [noisy(rng, x) for x in a[::-1][:40]]
    poses = [(i * 0.1, 0.0, 0.0) for i in range(60)] + [(6.0, 0.1 * i, 0.0) for i in range(60)] + \
            [((59 - i) * 0.1, 0.05, 0.0) for i in range(40)]
    m = build_map([FrameCode(i, _code(x), pose=p) for i, (x, p) in enumerate(zip(bits, poses))], settings=HULL, **DET)
    assert m.loop_edges
    ax = plot_map(m).axes[0]
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--" and ln.get_color() == LOOP_COLOUR]
    assert len(dashed) == len(m.loop_edges)
    assert "loop closure" in ax.get_title()
