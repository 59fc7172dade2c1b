"""Defects a user-journey audit found where the command line and the Python API (or two
commands) disagreed, each pinned by a test."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

import hct
from cli_run import run


def textured(seed: int, shape=(96, 128)) -> np.ndarray:
    """Random blocks, upscaled: corners for every detector."""
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (shape[0] // 8, shape[1] // 8)).astype(np.uint8)
    return cv2.resize(small, (shape[1], shape[0]), interpolation=cv2.INTER_NEAREST)


@pytest.fixture
def folder(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    for i in range(6):
        cv2.imwrite(str(d / f"{i:03d}.png"), cv2.cvtColor(textured(i), cv2.COLOR_GRAY2BGR))
    return d


def test_the_paper_criterion_on_census_codes_is_refused_before_any_frame():
    def frames():
        raise AssertionError("no frame may be read")
        yield

    with pytest.raises(ValueError, match="criterion 'paper'.*hull codes only.*grid codes.*--criterion distance"):
        hct.build_map(frames(), code="grid", criterion="paper")


def test_the_paper_criterion_on_auto_chosen_census_codes_is_a_clear_error(capsys, folder, tmp_path):
    with pytest.raises(ValueError, match="hull codes only, and these are grid codes"):
        hct.build_map(str(folder), criterion="paper")
    out = tmp_path / "m.hctmap"
    rc, _, err = run(capsys, "map", folder, "--criterion", "paper", "-o", out)
    assert rc == 2 and "hull codes only" in err and "internal error" not in err
    assert not out.exists()
    # hull codes still take it
    m = hct.build_map(str(folder), code="hull", detector="orb", criterion="paper")
    assert m.detection["criterion"] == "paper"


def test_a_16_bit_image_gives_the_hull_code_its_file_gives_through_the_cli(capsys, tmp_path):
    img8 = textured(3, (192, 256))
    low = np.random.default_rng(4).integers(0, 256, img8.shape).astype(np.uint16)
    img16 = (img8.astype(np.uint16) << 8) | low  # its high byte is img8
    path = tmp_path / "g16.png"
    cv2.imwrite(str(path), img16)
    kps16, _ = hct.extract(img16, detector="orb")
    kps8, _ = hct.extract(img8, detector="orb")
    assert len(kps8) > 10 and [k.pt for k in kps16] == [k.pt for k in kps8]
    api = hct.encode_image(str(path), kind="hull", detector="orb")
    assert api == hct.encode_image(img16, kind="hull", detector="orb")
    rc, out, _ = run(capsys, "encode", path, "--code", "hull", "--detector", "orb")
    assert rc == 0 and out.split("\t")[1].split() == list(api.bits)


def test_info_on_a_broken_map_file_names_the_map_problem(capsys, tmp_path):
    junk, empty = tmp_path / "junk.hctmap", tmp_path / "zero.hctmap"
    junk.write_bytes(np.random.default_rng(0).integers(0, 256, 100, dtype=np.uint8).tobytes())
    empty.write_bytes(b"")
    rc, _, err = run(capsys, "info", junk)
    assert rc == 2 and "not an HCT map file" in err and "video" not in err
    rc, _, err = run(capsys, "info", empty)
    assert rc == 2 and "empty file" in err


def test_info_gives_a_video_the_span_of_its_frames(capsys, tmp_path):
    path = tmp_path / "v id.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (128, 96))
    for i in range(20):
        w.write(cv2.cvtColor(textured(i), cv2.COLOR_GRAY2BGR))
    w.release()
    rc, out, _ = run(capsys, "info", path, "--json")
    assert rc == 0
    doc = json.loads(out)
    assert doc["frames"] == 20 and doc["end"] == pytest.approx(1.9) and doc["duration"] == pytest.approx(1.9)
    stamps = [f.timestamp for f in hct.io.read_sequence(str(path))]
    assert stamps[-1] - stamps[0] == pytest.approx(doc["duration"])


@pytest.mark.parametrize("verb", ["encode", "show"])
def test_help_names_auto_as_the_default_kind(capsys, verb):
    rc, out, _ = run(capsys, verb, "--help")
    text = " ".join(out.split())
    assert rc == 0
    assert "--code auto, the default" in text and "polar, the default" not in text


def test_every_verb_reads_the_json_map_that_hct_map_writes(capsys, folder, tmp_path):
    jmap, bmap = tmp_path / "m.json", tmp_path / "m.hctmap"
    rc, _, err = run(capsys, "map", folder, "--json", jmap, "-o", bmap, "-q")
    assert rc == 0, err
    rc, from_json, err = run(capsys, "localize", jmap, folder, "-q")
    assert rc == 0, err
    rc, from_binary, _ = run(capsys, "localize", bmap, folder, "-q")
    assert from_json == from_binary and len(from_json.splitlines()) == 7
    rc, _, err = run(capsys, "plot", jmap, "-o", tmp_path / "p.png")
    assert rc == 0 and (tmp_path / "p.png").stat().st_size > 0, err
    rc, _, err = run(capsys, "export", jmap, "-o", tmp_path / "g.graphml")
    assert rc == 0 and "<graphml" in (tmp_path / "g.graphml").read_text(), err


def test_an_extension_reports_the_frames_of_its_own_run(capsys, folder, tmp_path):
    old, new = tmp_path / "old.hctmap", tmp_path / "new.hctmap"
    assert run(capsys, "map", folder, "-o", old)[0] == 0
    more = tmp_path / "more"
    more.mkdir()
    for i in range(4):
        cv2.imwrite(str(more / f"{i:03d}.png"), cv2.cvtColor(textured(50 + i), cv2.COLOR_GRAY2BGR))
    rc, out, err = run(capsys, "map", more, "--extend", old, "-o", new)
    assert rc == 0, err
    summary = [ln for ln in (out + err).splitlines() if "frames read" in ln]
    assert len(summary) == 1 and "4 frames read, 0 skipped" in summary[0], summary
    assert hct.Map.load(str(new)).frames_read == 10  # the map itself counts both sessions


@pytest.mark.parametrize("name, magic", [("p.svg", b"<?xml"), ("p.pdf", b"%PDF"), ("p.jpg", b"\xff\xd8"),
                                         ("p.png", b"\x89PNG"), ("p.plot", b"\x89PNG")])
def test_a_plot_is_written_in_the_format_its_name_asks_for(capsys, folder, tmp_path, name, magic):
    m = tmp_path / "m.hctmap"
    assert run(capsys, "map", folder, "-o", m, "-q")[0] == 0
    rc, _, err = run(capsys, "plot", m, "-o", tmp_path / name)
    assert rc == 0, err
    assert (tmp_path / name).read_bytes().startswith(magic)


def test_plot_refuses_results_of_another_map(capsys, folder, tmp_path):
    big, small, res = tmp_path / "big.hctmap", tmp_path / "small.hctmap", tmp_path / "r.csv"
    assert run(capsys, "map", folder, "--min-similarity", "0.99", "--min-gap", "1", "-o", big, "-q")[0] == 0
    assert run(capsys, "map", folder, "--stop", "1", "-o", small, "-q")[0] == 0
    assert len(hct.Map.load(str(big)).nodes) > 1 == len(hct.Map.load(str(small)).nodes)
    assert run(capsys, "localize", big, folder, "-o", res, "-q")[0] == 0
    rc, _, err = run(capsys, "plot", big, res, "-o", tmp_path / "ok.png")
    assert rc == 0, err
    rc, _, err = run(capsys, "plot", small, res, "-o", tmp_path / "bad.png")
    assert rc == 2 and "localised against another map" in err and not (tmp_path / "bad.png").exists()


def test_the_plot_title_does_not_deny_the_true_labels_it_draws():
    from hct.plot import _rate_text

    unjudged = [{"correct": None, "true_label": "kitchen"}, {"correct": None, "true_label": None}]
    assert _rate_text(unjudged) == "true labels, but no node labels to judge"
    assert _rate_text([{"correct": None, "true_label": None}]) == "no true labels"
    assert _rate_text([{"correct": True, "true_label": "a"}, {"correct": False, "true_label": "b"}]).startswith(
        "correct labels 50.0% (1/2)")


def test_the_matrix_plot_refuses_results_of_another_input(capsys, folder, tmp_path):
    m, res = tmp_path / "m.hctmap", tmp_path / "r.csv"
    assert run(capsys, "map", folder, "-o", m, "-q")[0] == 0
    assert run(capsys, "localize", m, folder, "-o", res, "-q")[0] == 0
    other = tmp_path / "other"
    other.mkdir()
    for i in range(6):
        cv2.imwrite(str(other / f"frame{i}.png"), cv2.cvtColor(textured(80 + i), cv2.COLOR_GRAY2BGR))
    rc, _, err = run(capsys, "plot", m, res, "--matrix", folder, "-o", tmp_path / "ok.png", "-q")
    assert rc == 0, err
    rc, _, err = run(capsys, "plot", m, res, "--matrix", other, "-o", tmp_path / "bad.png", "-q")
    assert rc == 2 and "made from another input" in err and not (tmp_path / "bad.png").exists()
