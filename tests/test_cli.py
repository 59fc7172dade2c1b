"""The ``hct`` command line, run in-process through ``hct.cli.main`` (and once as a
subprocess), on real and synthetic images."""

from __future__ import annotations

import json
import subprocess
import sys
import types
from pathlib import Path

import cv2
import numpy as np
import pytest

import hct
from hct.cli import main
from cli_run import run
from hct.cli.results import format_records, read_records_text, read_results
from hct.topomap import Map
from realdata import DATA, needs

PEPPER = DATA / "pepper" / "tmap"
CATADIOPTRIC = DATA / "catadioptric" / "example.jpg"
CORRIDOR = DATA / "corridor"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

needs_data = needs()


def assert_input_error(rc, err, argv=()):
    assert rc == 2, (argv, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, (argv, err)
    assert lines[0].startswith("hct: error: "), (argv, err)
    assert "Traceback" not in err


def pepper_images(folder="Branch_17a", n=None):
    files = sorted((PEPPER / folder).glob("*.png"))
    return files[:n] if n else files


@pytest.fixture(scope="module")
def synth_runs(tmp_path_factory):
    """Two small synthetic COLD-layout runs (day mapping, night test), with poses and labels."""
    from hct.synth import FloorPlan, Lighting, Tour, render_tour, write_sequence

    root = tmp_path_factory.mktemp("synth")
    plan = FloorPlan.generate(seed=3)
    runs = {}
    for name, tour, light in (("map", Tour.mapping(plan, frames=60), Lighting.day()),
                              ("test", Tour.second(plan, frames=40), Lighting.night())):
        write_sequence(render_tour(plan, tour, size=(256, 192), lighting=light, seed=1), root / name)
        runs[name] = root / name
    return runs


# --------------------------------------------------------------------------- help

def test_module_help_subprocess():
    r = subprocess.run([sys.executable, "-m", "hct.cli", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    for cmd in ("encode", "map", "localize", "show", "plot", "demo", "eval"):
        assert cmd in r.stdout


def test_bad_input_subprocess_has_no_traceback():
    r = subprocess.run([sys.executable, "-m", "hct.cli", "encode", "/no/such/image.png"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and r.stderr.startswith("hct: error:")
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("cmd", ["encode", "map", "localize", "show", "plot", "demo", "eval"])
def test_every_command_has_help_with_example(capsys, cmd):
    rc, out, _ = run(capsys, cmd, "--help")
    assert rc == 0
    assert "example:" in out and f"hct {cmd}" in out


def test_no_command_and_version(capsys):
    rc, _, err = run(capsys)
    assert_input_error(rc, err)
    rc, out, _ = run(capsys, "--version")
    assert rc == 0 and out.startswith("hct ")


# --------------------------------------------------------------------------- encode

@needs_data
def test_encode_text_matches_library(capsys):
    files = pepper_images(n=3)
    rc, out, err = run(capsys, "encode", *files, "--code", "hull", "--detector", "orb")
    assert rc == 0, err
    lines = out.splitlines()
    assert len(lines) == 3
    for f, line in zip(files, lines):
        path, bits = line.split("\t")
        assert path == str(f)
        kps, desc = hct.extract(cv2.imread(str(f)), detector="orb")
        assert bits.split(" ") == list(hct.encode(kps, desc).bits)


@needs_data
def test_encode_json(capsys):
    f = pepper_images(n=1)[0]
    rc, out, _ = run(capsys, "encode", f, "--code", "hull", "--detector", "orb", "--layers", "all", "--json")
    assert rc == 0
    (rec,) = json.loads(out)
    assert set(rec) >= {"path", "bits", "lengths", "ranks", "n_keypoints", "hex"}
    code = hct.Code.from_bytes(bytes.fromhex(rec["hex"]))
    assert list(code.bits) == rec["bits"] and list(code.lengths) == rec["lengths"]
    assert rec["ranks"] == [b.count("1") for b in rec["bits"]]
    assert len(rec["bits"]) > 2 and rec["n_keypoints"] > 100


@needs_data
def test_encode_catadioptric_with_masks(capsys):
    rc, out, err = run(capsys, "encode", CATADIOPTRIC, "--code", "hull", "--detector", "orb", "--mask", "auto", "--json")
    assert rc == 0, err
    (rec,) = json.loads(out)
    cx, cy = rec["mask"]["center"]
    assert 800 < cx < 1150 and 400 < cy < 700
    rc, out2, _ = run(capsys, "encode", CATADIOPTRIC, "--code", "hull", "--detector", "orb", "--mask", "980,554,240,590", "--json")
    assert rc == 0 and json.loads(out2)[0]["mask"]["outer"] == 590.0


@needs_data
def test_encode_corridor_sift(capsys):
    files = sorted((CORRIDOR / "ref").glob("*.jpg"))[:2]
    rc, out, _ = run(capsys, "encode", *files, "--code", "hull", "--layers", "3")
    assert rc == 0
    assert all(len(line.split("\t")[1].split(" ")) <= 3 for line in out.splitlines())


def test_encode_synthetic(capsys, synth_runs):
    f = sorted((synth_runs["map"] / "omni_cam").iterdir())[0]
    rc, out, _ = run(capsys, "encode", f, "--code", "hull", "--detector", "orb", "--mask", "auto")
    assert rc == 0 and out.count("\t") == 1


# --------------------------------------------------------------------------- map / localize / plot

@needs_data
def test_map_localize_plot_corridor(capsys, tmp_path):
    mp = tmp_path / "ref.hctmap"
    rc, out, err = run(capsys, "map", CORRIDOR / "ref", "-o", mp, "--code", "hull", "--detector", "orb", "--criterion", "distance",
                       "--min-similarity", "0.6", "--min-gap", "3", "--stride", "2", "--json", tmp_path / "ref.json")
    assert rc == 0, err
    summary = err.strip().splitlines()[-1]
    assert "56 frames read" in summary and "0 skipped" in summary and "nodes" in summary
    assert "bytes" in summary and "frames/s" in summary
    m = Map.load(mp)
    assert len(m.assignment) == 56 and len(m) >= 1
    assert f"{mp.stat().st_size} bytes" in summary
    assert json.loads((tmp_path / "ref.json").read_text())

    res = tmp_path / "q.csv"
    rc, out, err = run(capsys, "localize", mp, CORRIDOR / "query", "--stop", "30", "-o", res, "--k", "2")
    assert rc == 0, err
    assert "30 frames" in err and "no true labels" in err
    recs = read_results(res)
    assert len(recs) == 30 and [r["frame"] for r in recs] == list(range(30))
    assert all(0 <= r["node"] < len(m) and len(r["top_k"]) == min(2, len(m)) for r in recs)

    # The same as JSON on stdout.
    rc, out, err = run(capsys, "localize", mp, CORRIDOR / "query", "--stop", "5", "--format", "json", "-q")
    assert rc == 0 and err == ""
    data = json.loads(out)
    assert len(data) == 5 and {"frame", "node", "score", "top_k"} <= set(data[0])
    assert [d["node"] for d in data] == [r["node"] for r in recs[:5]]

    png = tmp_path / "map.png"
    rc, _, err = run(capsys, "plot", mp, res, "-o", png)
    assert rc == 0, err
    assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 10000


@needs_data
def test_map_pepper_image_paths(capsys, tmp_path):
    files = pepper_images("Branch_17a") + pepper_images("Branch_17c")
    mp = tmp_path / "p.hctmap"
    rc, _, err = run(capsys, "map", *files, "-o", mp, "--code", "hull", "--detector", "orb", "--criterion", "distance",
                     "--min-gap", "2")
    assert rc == 0, err
    assert f"{len(files)} frames read" in err
    rc, out, err = run(capsys, "localize", mp, *pepper_images("Branch_17a", n=3))
    assert rc == 0 and len(out.splitlines()) == 4  # header + 3 rows


def test_map_localize_plot_synthetic_with_labels(capsys, tmp_path, synth_runs):
    mp = tmp_path / "s.hctmap"
    rc, _, err = run(capsys, "map", synth_runs["map"], "-o", mp, "--code", "hull", "--detector", "orb", "--mask", "auto",
                     "--criterion", "distance", "--min-similarity", "0.6", "--min-gap", "4")
    assert rc == 0, err
    assert "ring mask" in err and "60 frames read" in err
    res = tmp_path / "t.json"
    rc, out, err = run(capsys, "localize", mp, synth_runs["test"], "--filter", "hmm", "-o", res)
    assert rc == 0, err
    assert out == ""
    assert "correct labels" in err.splitlines()[-1] and "%" in err.splitlines()[-1]
    recs = read_results(res)
    assert len(recs) == 40 and all(r["true_label"] for r in recs) and all(r["pose"] for r in recs)
    rc, _, err = run(capsys, "localize", mp, synth_runs["test"], "--rule", "paper", "--stride", "4", "-q",
                     "-o", tmp_path / "t.csv")
    assert rc == 0 and len(read_results(tmp_path / "t.csv")) == 10
    png = tmp_path / "s.png"
    rc, _, err = run(capsys, "plot", mp, res, "-o", png)
    assert rc == 0, err
    assert png.read_bytes()[:8] == PNG_MAGIC
    rc, _, _ = run(capsys, "plot", mp, "-o", tmp_path / "only_map.png")
    assert rc == 0
    # Only the outputs, no temporary files left behind.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["only_map.png", "s.hctmap", "s.png", "t.csv", "t.json"]


# --------------------------------------------------------------------------- show

@needs_data
def test_show_catadioptric(capsys, tmp_path):
    out = tmp_path / "cata.png"
    rc, _, err = run(capsys, "show", CATADIOPTRIC, "-o", out, "--code", "hull", "--detector", "orb", "--mask", "auto")
    assert rc == 0, err
    img = cv2.imread(str(out))
    assert img.shape[1] == 1920 and img.shape[0] > 1080


@needs_data
def test_show_pepper_and_corridor(capsys, tmp_path):
    rc, _, _ = run(capsys, "show", pepper_images(n=1)[0], "-o", tmp_path / "p.png", "--code", "hull", "--detector", "orb",
                   "--layers", "3", "--scale", "1", "--no-legend")
    assert rc == 0 and cv2.imread(str(tmp_path / "p.png")).shape == (240, 320, 3)
    rc, _, _ = run(capsys, "show", CORRIDOR / "ref" / "0000000.jpg", "-o", tmp_path / "c.png", "--code", "hull",
                   "--no-keypoints")
    assert rc == 0 and cv2.imread(str(tmp_path / "c.png")).shape[1] == 640


def test_show_synthetic(capsys, tmp_path, synth_runs):
    f = sorted((synth_runs["test"] / "omni_cam").iterdir())[5]
    rc, _, err = run(capsys, "show", f, "-o", tmp_path / "s.png", "--code", "hull", "--detector", "orb",
                     "--mask", "128,96,20,90")
    assert rc == 0, err
    assert (tmp_path / "s.png").read_bytes()[:8] == PNG_MAGIC


# --------------------------------------------------------------------------- demo / eval wiring

def test_demo_and_eval_call_the_modules(capsys, monkeypatch):
    calls = {}
    demo = types.ModuleType("hct.demo")
    demo.run = lambda **kw: calls.setdefault("demo", kw) and "demo summary"
    ev = types.ModuleType("hct.eval")
    ev.run = lambda **kw: calls.setdefault("eval", kw) and None
    monkeypatch.setitem(sys.modules, "hct.demo", demo)
    monkeypatch.setitem(sys.modules, "hct.eval", ev)
    rc, out, _ = run(capsys, "demo", "-o", "/tmp/x", "--frames", "50", "--seed", "2")
    assert rc == 0 and out.strip() == "demo summary"
    assert calls["demo"] == {"out_dir": "/tmp/x", "frames": 50, "seed": 2, "progress": True}
    rc, _, _ = run(capsys, "eval", "-o", "/tmp/y", "--data-dir", "/d", "--quick")
    assert rc == 0 and calls["eval"] == {"out_dir": "/tmp/y", "data_dir": "/d", "quick": True, "jobs": 2}


def test_demo_missing_module(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "hct.demo", None)  # import fails as if absent
    rc, _, err = run(capsys, "demo")
    assert_input_error(rc, err)
    assert "hct.demo" in err


# --------------------------------------------------------------------------- bad inputs

@pytest.fixture
def corrupt_map(tmp_path):
    p = tmp_path / "bad.hctmap"
    p.write_bytes(b"this is not a map file at all" * 3)
    return p


BAD_MASKS = ["1,2,3", "a,b,c,d", "1,2,50,10", "1,2,-3,10", "10,10,0,0", "nan,1,2,3", "circle"]


@pytest.mark.parametrize("mask", BAD_MASKS)
def test_bad_mask_strings(capsys, mask):
    rc, _, err = run(capsys, "encode", "whatever.png", "--code", "hull", "--mask", mask)
    assert_input_error(rc, err)
    assert "--mask" in err


@needs_data
def test_input_errors(capsys, tmp_path, corrupt_map):
    img = pepper_images(n=1)[0]
    notimage = tmp_path / "x.png"
    notimage.write_text("hello")
    empty = tmp_path / "empty"
    empty.mkdir()
    good_csv = tmp_path / "r.csv"
    good_csv.write_text("frame,node\n0,0\n")
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("a,b\n1,2\n")
    cases = [
        ("encode", "/no/such/file.png"),
        ("encode", notimage),
        ("encode", tmp_path),
        ("encode", img, "--detector", "nosuch"),
        ("encode", img, "--layers", "0"),
        ("encode", img, "--layers", "two"),
        ("encode", img, "--strength", "bogus"),
        ("encode", img, "--bogus-option"),
        ("map", "/no/such/folder", "-o", tmp_path / "m.hctmap"),
        ("map", empty, "-o", tmp_path / "m.hctmap"),
        ("map", img, "-o", good_csv),  # exists, and no --force
        ("map", img, "-o", tmp_path / "no" / "dir" / "m.hctmap"),
        ("map", img, "-o", tmp_path / "m.hctmap", "--eta1", "-1"),
        ("map", img, "-o", tmp_path / "m.hctmap", "--stride", "0"),
        ("localize", "/no/such.hctmap", img),
        ("localize", corrupt_map, img),
        ("localize", img, img),  # an image is not a map
        ("plot", corrupt_map, "-o", tmp_path / "p.png"),
        ("plot", "/no/such.hctmap", "-o", tmp_path / "p.png"),
        ("show", "/no/such.png", "-o", tmp_path / "s.png"),
        ("show", img, "-o", tmp_path / "s.png", "--scale", "0"),
        ("show", img, "-o", tmp_path / "missing" / "s.png"),
        ("frobnicate",),
    ]
    for argv in cases:
        rc, _, err = run(capsys, *argv)
        assert_input_error(rc, err, argv)
    assert not (tmp_path / "s.png").exists() and not (tmp_path / "p.png").exists()


@needs_data
def test_bad_results_file(capsys, tmp_path, synth_runs):
    mp = tmp_path / "m.hctmap"
    files = pepper_images(n=4)
    assert run(capsys, "map", *files, "-o", mp, "--code", "hull", "--detector", "orb", "-q")[0] == 0
    for name, text in (("a.csv", "a,b\n1,2\n"), ("b.json", "{not json"), ("c.csv", "frame,node\nx,1\n")):
        (tmp_path / name).write_text(text)
        rc, _, err = run(capsys, "plot", mp, tmp_path / name, "-o", tmp_path / "p.png")
        assert_input_error(rc, err)
    rc, _, err = run(capsys, "plot", mp, tmp_path / "missing.csv", "-o", tmp_path / "p.png")
    assert_input_error(rc, err)


@needs_data
def test_unavailable_surf(capsys):
    try:
        hct.extract(np.zeros((32, 32), np.uint8), detector="surf")
        pytest.skip("this OpenCV build has SURF")
    except hct.DetectorUnavailableError:
        pass
    rc, _, err = run(capsys, "encode", pepper_images(n=1)[0], "--code", "hull", "--detector", "surf")
    assert_input_error(rc, err)
    assert "SURF" in err


def test_debug_shows_the_exception(capsys):
    with pytest.raises(FileNotFoundError):
        main(["--debug", "encode", "/no/such/file.png"])
    with pytest.raises(FileNotFoundError):
        main(["encode", "/no/such/file.png", "--debug"])


def test_unexpected_error_is_one_line_with_status_1(capsys, monkeypatch):
    import hct.cli.encode as commands

    def boom(args):
        raise RuntimeError("something broke")

    monkeypatch.setattr(commands, "run_encode", boom)
    rc, _, err = run(capsys, "encode", "x.png")
    assert rc == 1
    assert err.strip().count("\n") == 0 and "internal error" in err and "--debug" in err
    assert "Traceback" not in err


# --------------------------------------------------------------------------- results files

def test_results_round_trip():
    recs = [
        {"frame": 0, "node": 2, "score": 0.75, "label": "CR", "true_label": "CR", "timestamp": 1.5,
         "pose": (1.0, 2.0, 0.5), "top_k": [(2, 0.75), (1, 0.5)], "path": "a b.png"},
        {"frame": 1, "node": 1, "score": 0.5, "label": "KT", "true_label": "CR", "timestamp": None,
         "pose": None, "top_k": [], "path": None},
        {"frame": 2, "node": 0, "score": 0.25, "label": None, "true_label": None},
    ]
    for fmt in ("csv", "json"):
        back = read_records_text(format_records(recs, fmt), fmt)
        assert [r["correct"] for r in back] == [True, False, None]
        assert back[0]["pose"] == [1.0, 2.0, 0.5] and back[1]["pose"] is None
        assert back[0]["top_k"] == [(2, 0.75), (1, 0.5)] and back[1]["top_k"] == []
        assert back[0]["path"] == "a b.png" and back[0]["timestamp"] == 1.5
        assert [r["node"] for r in back] == [2, 1, 0]
    with pytest.raises(ValueError):
        read_records_text("[1, 2]", "json")


def test_cli_package_has_no_import_circle():
    # Verbs import only the shared module (and the results helpers); the shared
    # module imports no verb, so any verb can be imported first, alone.
    import ast

    import hct.cli.verbs as verbs

    folder = Path(verbs.__file__).parent
    verb_modules = {name for name, _ in verbs.COMMANDS}
    for path in folder.glob("*.py"):
        tree = ast.parse(path.read_text())
        local = {node.module.split(".")[0] for node in ast.walk(tree)
                 if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module}
        if path.stem in ("common", "results") or path.stem in verb_modules:
            assert not local & verb_modules, f"{path.name} imports a verb: {local & verb_modules}"
