"""``--mask none`` means no mask for every code kind, and a failed ring search names
the way out that works (``--code grid`` for a camera without a mirror)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cli_run import run


@pytest.fixture(scope="module")
def plain_frames(tmp_path_factory):
    # An ordinary camera: smooth random scenes, no mirror ring anywhere.
    folder = tmp_path_factory.mktemp("plain")
    rng = np.random.default_rng(3)
    for i in range(8):
        small = rng.integers(0, 255, (6, 8, 3), dtype=np.uint8)
        img = cv2.resize(small, (160, 120), interpolation=cv2.INTER_CUBIC)
        cv2.imwrite(str(folder / f"f{i:02d}.png"), img)
    return folder


@pytest.mark.parametrize("kind", ["polar", "hull", "grid", "panorama"])
def test_map_with_mask_none_works_for_every_kind(plain_frames, kind, tmp_path, capsys):
    out = tmp_path / "m.hctmap"
    rc, _, err = run(capsys, "map", plain_frames, "--code", kind, "--mask", "none", "-o", out,
                     "--detector", "orb")
    assert rc == 0, err
    import hct

    m = hct.Map.load(out)
    assert m.settings.code == kind
    if kind == "polar":  # no mirror mask: the disc inscribed in the image
        assert (m.settings.mask.center, m.settings.mask.inner, m.settings.mask.outer) == ((80.0, 60.0), 0.0, 60.0)
    else:
        assert m.settings.mask is None


def test_encode_polar_mask_none_is_the_inscribed_disc(plain_frames, capsys):
    img = str(sorted(plain_frames.iterdir())[0])
    rc, none_out, err = run(capsys, "encode", img, "--code", "polar", "--mask", "none")
    assert rc == 0, err
    rc, disc_out, _ = run(capsys, "encode", img, "--code", "polar", "--mask", "80,60,0,60")
    assert rc == 0 and none_out == disc_out


@pytest.mark.parametrize("verb", ["encode", "show"])
def test_mask_none_for_grid_and_hull(plain_frames, verb, tmp_path, capsys):
    img = str(sorted(plain_frames.iterdir())[0])
    for kind in ("grid", "hull"):
        extra = ["-o", str(tmp_path / f"{kind}.png")] if verb == "show" else []
        rc, _, err = run(capsys, verb, img, "--code", kind, "--mask", "none", "--detector", "orb", *extra)
        assert rc == 0, err


def test_failed_ring_search_names_the_way_out(plain_frames, tmp_path, capsys):
    rc, out, err = run(capsys, "map", plain_frames, "--code", "polar", "-o", tmp_path / "m.hctmap")
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert "--code grid" in err and "--mask none" in err
    assert not (tmp_path / "m.hctmap").exists()
