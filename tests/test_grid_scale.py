"""The grid kind's working scale (scale="auto"; docs/design.md, "The grid kind's working scale")."""

import json

import cv2
import numpy as np
import pytest

import hct
from hct.codes import grid
from hct.codes.grid import scale_of
from hct.pipeline import Settings
from hct.topomap import Map, build_map


def frame(w: int, h: int, seed: int = 0) -> np.ndarray:
    """A smooth random BGR frame (blurred noise: structure at several sizes)."""
    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, (h // 8 + 1, w // 8 + 1, 3), dtype=np.uint8)
    img = cv2.resize(img, (w, h), interpolation=cv2.INTER_CUBIC)
    return np.ascontiguousarray(img + rng.integers(0, 8, img.shape, dtype=np.uint8))


def area(img: np.ndarray, f: int) -> np.ndarray:
    h, w = img.shape[:2]
    return cv2.resize(img[: h // f * f, : w // f * f], (w // f, h // f), interpolation=cv2.INTER_AREA)


@pytest.mark.parametrize("w, h, f", [(640, 480, 2), (1280, 720, 4), (1920, 1080, 8), (645, 483, 2)])
def test_a_large_frame_is_coded_as_its_area_average(w, h, f):
    img = frame(w, h)
    assert scale_of("auto", (0, 0, w, h), 24, 12) == f
    c = hct.encode_image(img, kind="grid")
    # exactly the code of the area-averaged frame at full resolution
    assert c == hct.encode_image(area(img, f), kind="grid", scale=1)
    assert c == hct.encode_image(img, kind="grid", scale=f)
    assert c != hct.encode_image(img, kind="grid", scale=1)


@pytest.mark.parametrize("w, h", [(64, 32), (160, 120), (320, 240), (383, 500), (1000, 191)])
def test_frames_whose_cells_are_below_16_px_are_not_reduced(w, h):
    # Every dev set's frames are here (Nordland 64x32, Corridor 160x120, Pepper 320x240):
    # their codes are the ones the defaults were chosen on.
    img = frame(w, h, seed=1)
    assert scale_of("auto", (0, 0, w, h), 24, 12) == 1
    assert hct.encode_image(img, kind="grid") == hct.encode_image(img, kind="grid", scale=1)


def test_the_scale_follows_the_field_and_the_cells():
    assert scale_of("auto", (0, 0, 640, 480), 24, 12) == 2
    assert scale_of("auto", (0, 0, 640, 480), 12, 6) == 4  # fewer, larger cells
    assert scale_of("auto", (100, 0, 420, 480), 24, 12) == 1  # a 320-wide field
    assert scale_of("auto", (0, 0, 100_000, 100_000), 24, 12) == 16  # the largest factor
    img = frame(640, 480, seed=2)
    field = (40, 20, 600, 460)
    x0, y0, x1, y1 = field
    c = grid.encode(img, field=field)
    assert c == grid.encode(area(img[y0:y1, x0:x1], 2), scale=1)


@pytest.mark.parametrize("bad", [3, 0, 32, -2, 1.5, "half", None, True])
def test_bad_scales_are_refused(bad):
    with pytest.raises(ValueError, match="scale"):
        hct.encode_image(frame(64, 48), kind="grid", scale=bad)
    with pytest.raises(ValueError, match="scale"):
        Settings(code="grid", code_options={"scale": bad})


def test_a_scale_that_leaves_fewer_pixels_than_cells_is_refused():
    with pytest.raises(ValueError, match="scale 16 leaves 10x7 pixels"):
        hct.encode_image(frame(160, 120), kind="grid", scale=16)


def test_uint16_and_gray_frames_are_reduced_alike():
    img = frame(640, 480, seed=3)
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    assert hct.encode_image(gray, kind="grid") == hct.encode_image(area(gray, 2), kind="grid", scale=1)
    deep = img.astype(np.uint16) * 256
    assert hct.encode_image(deep, kind="grid") == hct.encode_image(area(deep, 2), kind="grid", scale=1)


def test_maps_record_the_scale_and_old_maps_stay_full_resolution(tmp_path):
    frames = [frame(640, 480, seed=s) for s in range(4)]
    m = build_map(frames, settings=Settings(code="grid"))
    assert m.settings.options["scale"] == "auto"
    m.save(tmp_path / "m.hctmap")
    assert Map.load(tmp_path / "m.hctmap").settings == m.settings
    assert Map.from_json(m.to_json()).settings == m.settings
    # Settings written before the option existed: their codes were full resolution.
    d = m.settings.to_dict()
    del d["code_options"]["scale"]
    assert Settings.from_dict(d).options["scale"] == 1
    doc = json.loads(m.to_json())
    del doc["settings"]["code_options"]["scale"]
    old = Map.from_json(json.dumps(doc))
    assert old.settings.options["scale"] == 1
    # ... so a query is encoded as the map's frames were, at full resolution
    full = hct.encode_image(frames[0], kind="grid", scale=1)
    assert hct.encode_image(frames[0], kind="grid", **old.settings.options) == full


def test_hct_map_reduce_sets_the_scale(tmp_path, capsys):
    from cli_run import run

    folder = tmp_path / "frames"
    folder.mkdir()
    for s in range(4):
        cv2.imwrite(str(folder / f"{s:03d}.png"), frame(640, 480, seed=s))
    for reduce, want in (("1", 1), ("4", 4), (None, "auto")):
        out = tmp_path / f"m{reduce}.hctmap"
        rc, _, err = run(capsys, "map", folder, "-o", out, "--code", "grid", *(["--reduce", reduce] if reduce else []))
        assert rc == 0, err
        m = Map.load(out)
        assert m.settings.options["scale"] == want
        assert m.frame_codes[0] == hct.encode_image(frame(640, 480, seed=0), kind="grid", scale=want)
    rc, _, err = run(capsys, "map", folder, "-o", tmp_path / "x.hctmap", "--code", "polar", "--reduce", "2")
    assert rc != 0 and "--reduce is for --code grid" in err
    assert not (tmp_path / "x.hctmap").exists()


def test_extend_accepts_the_maps_own_options_and_refuses_others(tmp_path, capsys):
    from cli_run import run

    folder = tmp_path / "frames"
    folder.mkdir()
    for s in range(4):
        cv2.imwrite(str(folder / f"{s:03d}.png"), frame(640, 480, seed=10 + s))
    old = tmp_path / "old.hctmap"
    assert run(capsys, "map", folder, "-o", old, "--code", "grid", "--reduce", "1")[0] == 0
    for k, same in enumerate((["--reduce", "1"], ["--cells", "24x12"], [])):
        rc, _, err = run(capsys, "map", folder, "--extend", old, "-o", tmp_path / f"new{k}.hctmap", *same)
        assert rc == 0, (same, err)
    for other in (["--reduce", "2"], ["--cells", "16x8"]):
        out = tmp_path / f"x{other[1]}.hctmap"
        rc, _, err = run(capsys, "map", folder, "--extend", old, "-o", out, *other)
        assert rc != 0 and "differs from the map's" in err and not out.exists()


def test_a_gain_change_flips_few_bits_of_a_reduced_frame_and_none_at_full_resolution():
    # The block means are rounded (OpenCV's area average), so a gain is exact only at
    # scale 1; on reduced frames it may flip a near-tie (README, docs/design.md).
    flips = []
    for s in range(5):
        img = frame(640, 480, seed=100 + s)
        for g in (2, 3, 257):
            bright = img.astype(np.uint16) * g
            assert hct.encode_image(bright, kind="grid", scale=1) == hct.encode_image(img, kind="grid", scale=1)
            flips.append(hct.distance(hct.encode_image(bright, kind="grid"), hct.encode_image(img, kind="grid")))
    assert max(flips) <= 16  # under 1 % of the 1,884 bits
