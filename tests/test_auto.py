"""code="auto": one rule picks the code kind from the first frames, for the API and the
CLI alike; each kind's encoder behind one protocol; frames of another camera warned about."""

import glob
import warnings

import cv2
import numpy as np
import pytest

import hct
from cli_run import run
from realdata import DATA, needs
from hct.codes import ENCODERS, Choice, choose_kind, encoder_for
from hct.codes.choose import FRAMES
from hct.pipeline import CameraMismatchWarning, Settings, encode_frames
from hct.synth import FloorPlan, Lighting, Renderer, Tour, render_tour
from hct.topomap import Map, build_map

needs_data = needs()

#: Every image folder of the real data, and the kind its camera needs.
FOLDERS = [
    ("catadioptric", "polar"),           # a mirror camera
    ("corridor/ref", "grid"),            # circular fisheye: a bright disc without a dark centre
    ("corridor/query", "grid"),
    ("nordland/summer", "grid"),         # 2:1 front camera: the left and right edges do not meet
    ("nordland/winter", "grid"),
    ("pepper/offlinetest/imgs", "grid"),
    ("pepper/tmap/Edge_01", "grid"),
    ("tsunami/t0", "panorama"),          # 360-degree cylindrical panoramas
    ("tsunami/t1", "panorama"),
]


def _first(folder: str, n: int = FRAMES):
    files = sorted(glob.glob(str(DATA / folder / "*.jpg")) + glob.glob(str(DATA / folder / "*.png")))
    return [cv2.imread(f, cv2.IMREAD_UNCHANGED) for f in files[:n]]


@needs_data
@pytest.mark.parametrize("folder,kind", FOLDERS)
def test_choice_on_every_real_camera(folder, kind):
    choice = choose_kind(_first(folder))
    assert choice.kind == kind, str(choice)
    assert (choice.mask is not None) == (kind == "polar")


@needs_data
def test_cold_labels_have_no_images():
    # cold-labels holds place labels only: nothing there for code="auto" to judge.
    assert not glob.glob(str(DATA / "cold-labels" / "**" / "*.png"), recursive=True)
    assert not glob.glob(str(DATA / "cold-labels" / "**" / "*.jpg"), recursive=True)


@pytest.fixture(scope="module")
def plan():
    return FloorPlan.generate(seed=0)


@pytest.mark.parametrize("light", ["day", "night", "cloudy"])
def test_choice_on_demo_rings(plan, light):
    frames = render_tour(plan, Tour.mapping(plan, frames=40), size=(256, 192),
                         lighting=getattr(Lighting, light)(), seed=0)
    choice = choose_kind([frames.frame(i).image for i in range(0, 40, 5)])
    assert choice.kind == "polar", str(choice)
    ring = frames.ring
    assert abs(choice.mask.outer - ring.outer) < 3 and abs(choice.mask.inner - ring.inner) < 3


def test_choice_on_demo_panoramas(plan):
    r = Renderer(plan, size=(256, 192))
    poses = Tour.mapping(plan, frames=80).poses[::10]
    assert choose_kind([r.panorama(p) for p in poses]).kind == "panorama"


@pytest.mark.parametrize("image,words", [
    (np.zeros((240, 320, 3), np.uint8), "flat frames"),
    (np.full((64, 64), 65535, np.uint16), "flat frames"),
])
def test_choice_on_images_it_cannot_judge_says_why(image, words):
    choice = choose_kind([image])
    assert choice.kind == "grid" and words in choice.reason
    # ... and the pipeline encodes them with that choice, without a traceback.
    out = encode_frames([image])
    fc = next(out)
    assert fc.code.kind == "grid" and out.settings.chosen == choice.reason


def test_choice_refuses_frames_too_small_to_judge(capsys, tmp_path):
    tiny = np.zeros((1, 1), np.uint8)
    with pytest.raises(ValueError, match="1x1 frames are too small to judge.*--code grid"):
        choose_kind([tiny])
    with pytest.raises(ValueError, match="too small to judge"):
        build_map([tiny])
    cv2.imwrite(str(tmp_path / "tiny.png"), tiny)
    rc, _, err = run(capsys, "map", tmp_path / "tiny.png", "-o", tmp_path / "m.hctmap")
    assert rc == 2 and err.count("\n") == 1 and "too small to judge" in err
    # Given the kind, cells and a statistic that fit, it encodes; the two-scale default
    # needs even cells, at least 4 x 4, and says so.
    assert hct.encode_image(np.zeros((2, 4), np.uint8), kind="grid", cols=4, rows=2,
                            stat="structure+colour").kind == "grid"
    with pytest.raises(ValueError, match=r"two-scale.*4 x 2 cells.*structure\+colour"):
        hct.encode_image(np.zeros((2, 4), np.uint8), kind="grid", cols=4, rows=2)


def test_the_hint_for_small_frames_works_as_written(capsys, tmp_path):
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.random.default_rng(0).integers(0, 256, (6, 7, 3)).astype(np.uint8))
    rc, _, err = run(capsys, "encode", small)
    assert rc == 2 and "hct: --code grid --cells 4x4" in err
    rc, out, err = run(capsys, "encode", small, "--code", "grid", "--cells", "4x4")
    assert rc == 0 and len(out.split("\t")[1].strip()) == hct.encode_image(str(small), kind="grid", cols=4,
                                                                          rows=4).total_bits, err


def test_choice_refuses_what_is_not_frames():
    with pytest.raises(ValueError, match="at least one frame"):
        choose_kind([])
    with pytest.raises(ValueError, match="differ in size"):
        choose_kind([np.zeros((10, 10), np.uint8), np.zeros((12, 10), np.uint8)])
    with pytest.raises(TypeError, match="dtype"):
        choose_kind([np.zeros((10, 10), np.float32)])


def test_a_given_ring_means_polar():
    ring = hct.RingMask(center=(40.0, 30.0), inner=5.0, outer=25.0)
    c = choose_kind([np.zeros((60, 80), np.uint8)], mask=ring)
    assert (c.kind, c.mask) == ("polar", ring)


# ------------------------------------------------------------------ settings and maps
def test_settings_auto_resolves_and_records_the_choice():
    s = Settings()
    assert s.code == "auto" and s.options == {}
    with pytest.raises(ValueError, match="need a code kind"):
        Settings(code_options={"cols": 8})
    r = s.resolved(Choice("grid", "no mirror ring, aspect 4:3"))
    assert r.code == "grid" and r.chosen == "no mirror ring, aspect 4:3"
    assert Settings.from_dict(r.to_dict()) == r
    assert "chosen" not in Settings(code="grid").to_dict()  # older readers still load given kinds
    with pytest.raises(ValueError, match="only code='auto'"):
        r.resolved(Choice("polar", "x"))
    # The reason is recorded, not compared.
    Settings(code="grid").check_compatible(r)


def test_build_map_default_on_demo_rings_is_polar_with_the_ring(plan, tmp_path):
    frames = render_tour(plan, Tour.mapping(plan, frames=30), size=(256, 192), lighting=Lighting.day(), seed=0)
    m = build_map(frames)
    s = m.settings
    assert s.code == "polar" and s.mask is not None and s.chosen.startswith("mirror ring centre")
    m.save(tmp_path / "m.hctmap")
    again = Map.load(tmp_path / "m.hctmap")
    assert again.settings == s and again.settings.chosen == s.chosen
    assert Map.from_json(m.to_json()).settings.chosen == s.chosen


def test_precomputed_codes_need_their_kind():
    code = hct.encode_image(np.zeros((30, 40), np.uint8), kind="grid")
    with pytest.raises(hct.pipeline.SettingsMismatchError, match="code='auto' is for images"):
        list(encode_frames([code], Settings(), allow_codes=True))


# ------------------------------------------------------------------ the encoder protocol
def _image(kind):
    rng = np.random.default_rng(3)
    if kind == "panorama":
        return rng.integers(0, 255, (64, 256, 3), dtype=np.uint8)
    img = rng.integers(0, 255, (120, 160, 3), dtype=np.uint8)
    return img


@pytest.mark.parametrize("kind", sorted(ENCODERS))
def test_every_encoder_keeps_the_protocol(kind):
    ring = hct.RingMask(center=(80.0, 60.0), inner=10.0, outer=55.0)
    s = Settings(code=kind, mask=ring if kind in ("polar", "hull") else None, detector="orb")
    enc = encoder_for(s)
    assert enc.kind == kind and isinstance(enc.describe(), str) and kind in enc.describe()
    enc.prepare([])
    img = _image(kind)
    code, n = enc.encode(enc.pixels(img))
    assert code.kind == kind and (n is None) == (kind != "hull")
    opts = {"detector": "orb"} if kind == "hull" else {}
    assert code == hct.encode_image(img, kind=kind, mask=s.mask, **opts)
    assert next(encode_frames([img], s)).code == code
    if kind != "hull":
        with pytest.raises(TypeError, match="makes a hull code"):
            enc.encode_keypoints([], None)


def test_polar_ring_failures_name_the_way_out():
    flat = np.full((120, 160), 40, np.uint8)
    with pytest.raises(ValueError, match="--code grid"):
        list(encode_frames([flat], Settings(code="polar")))
    # A ring that leaves whole cells outside the image.
    off = hct.RingMask(center=(80.0, 10.0), inner=0.0, outer=70.0)
    with pytest.warns(hct.io.FrameSkippedWarning), pytest.raises(ValueError, match="covers no pixel.*--code grid"):
        list(encode_frames([flat], Settings(code="polar", mask=off)))


# ------------------------------------------------------------------ another camera
def _grid_map():
    rng = np.random.default_rng(0)
    return build_map([rng.integers(0, 255, (120, 160), dtype=np.uint8) for _ in range(3)], code="grid")


def test_panorama_against_a_map_of_4_3_frames_warns_once():
    m = _grid_map()
    pano = np.random.default_rng(1).integers(0, 255, (100, 500), dtype=np.uint8)
    with pytest.warns(CameraMismatchWarning) as rec:
        hct.Localizer(m).localize([pano, pano, pano])
    msgs = [str(w.message) for w in rec if w.category is CameraMismatchWarning]
    assert len(msgs) == 1 and "500x100" in msgs[0] and "160x120" in msgs[0] and "grid" in msgs[0]


def test_ring_frames_against_a_grid_map_warn(plan):
    frames = render_tour(plan, Tour.mapping(plan, frames=6), size=(256, 192), lighting=Lighting.day(), seed=0)
    imgs = [frames.frame(i).image for i in range(6)]
    m = build_map(imgs, code="grid")
    with pytest.warns(CameraMismatchWarning, match="look like polar frames .*settings are for grid census 24x12 cells.* of 256x192 frames"):
        hct.Localizer(m).localize(imgs)


def test_frames_of_the_maps_camera_do_not_warn():
    m = _grid_map()
    rng = np.random.default_rng(2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CameraMismatchWarning)
        hct.Localizer(m).localize([rng.integers(0, 255, (120, 160), dtype=np.uint8)])


# ------------------------------------------------------------------ API and CLI agree
@needs_data
def test_cli_and_api_choose_alike_on_corridor(capsys, tmp_path):
    folder = DATA / "corridor" / "ref"
    api = build_map(str(folder))
    out = tmp_path / "c.hctmap"
    rc, _, err = run(capsys, "map", folder, "-o", out, "-q")
    assert rc == 0, err
    cli = Map.load(out)
    assert api.settings.code == cli.settings.code == "grid"
    assert api.settings.chosen == cli.settings.chosen == "no mirror ring, aspect 4:3"
    assert api.codes == cli.codes
    rc, _, err = run(capsys, "map", folder, "-o", out, "--force")
    assert "hct map: code grid (auto: no mirror ring, aspect 4:3)" in err


@needs_data
@pytest.mark.parametrize("folder,kind", [("catadioptric", "polar"), ("pepper/tmap/Edge_06", "grid"),
                                         ("tsunami/t0", "panorama")])
def test_cli_map_without_code_works(capsys, tmp_path, folder, kind):
    out = tmp_path / "m.hctmap"
    rc, _, err = run(capsys, "map", DATA / folder, "-o", out, "--stop", "12")
    assert rc == 0, err
    assert f"hct map: code {kind} (auto: " in err
    assert Map.load(out).settings.code == kind


def test_cli_encode_and_show_choose_from_their_images(capsys, tmp_path, plan):
    frames = render_tour(plan, Tour.mapping(plan, frames=4), size=(256, 192), lighting=Lighting.day(), seed=0)
    paths = []
    for i in range(3):
        paths.append(tmp_path / f"ring{i}.png")
        cv2.imwrite(str(paths[-1]), frames.frame(i).image)
    rc, out, err = run(capsys, "encode", *paths, "--json")
    assert rc == 0 and "hct encode: code polar (auto: mirror ring centre" in err
    import json

    recs = json.loads(out)
    assert [r["kind"] for r in recs] == ["polar"] * 3 and recs[0]["mask"] == recs[2]["mask"]  # one ring for all
    rc, _, err = run(capsys, "show", paths[0], "-o", tmp_path / "s.png")
    assert rc == 0 and "hct show: polar (auto: mirror ring centre" in err
    rc, out, err = run(capsys, "encode", paths[0], "--code", "grid")
    assert rc == 0 and "auto" not in err and out.count("\t") == 1
