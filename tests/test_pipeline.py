"""hct.pipeline: Settings, compatibility checks, and encode_frames over every frame form."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np
import pytest

import hct
from hct.io import Frame, FrameSkippedWarning, read_sequence
from hct.mask import RingMask
from hct.pipeline import FrameCode, Settings, SettingsMismatchError, SettingsWarning, encode_frames


def textured(seed: int, shape=(120, 160)) -> np.ndarray:
    """A smooth random texture: plenty of blob and corner keypoints, deterministic."""
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (shape[0] // 6, shape[1] // 6)).astype(np.uint8)
    return cv2.resize(small, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)


def direct_code(img, settings: Settings):
    kps, desc = hct.extract(img, detector=settings.detector, mask=settings.mask, max_features=settings.max_features)
    return hct.encode(kps, desc, layers=settings.layers, strength=settings.strength)


ORB = Settings(code="hull", detector="orb")


# --------------------------------------------------------------------------- Settings
def test_settings_defaults_are_the_library_defaults():
    s = Settings(code="hull")
    assert (s.detector, s.strength, s.layers) == (hct.DEFAULT_DETECTOR, hct.DEFAULT_STRENGTH, hct.DEFAULT_LAYERS)
    assert s.version == hct.__version__
    assert s.mask is None and s.image_size is None and s.max_features is None


@pytest.mark.parametrize(
    "kw, exc",
    [
        ({"detector": "nope"}, ValueError),
        ({"detector": 3}, TypeError),
        ({"strength": "brightness"}, ValueError),
        ({"strength": [1.0, 2.0]}, ValueError),
        ({"layers": 0}, ValueError),
        ({"layers": "some"}, ValueError),
        ({"layers": 2.0}, TypeError),
        ({"layers": True}, TypeError),
        ({"max_features": 0}, ValueError),
        ({"image_size": (512,)}, ValueError),
        ({"image_size": (512, -1)}, ValueError),
        ({"mask": "ring"}, TypeError),
    ],
)
def test_settings_reject_bad_values(kw, exc):
    with pytest.raises(exc):
        Settings(**kw)


def test_settings_normalise_and_round_trip():
    mask = RingMask((80.0, 60.0), 10.0, 55.0)
    s = Settings(code="hull", detector="ORB", layers=np.int64(3), max_features=500, mask=mask.to_dict(), image_size=[160, 120])
    assert s.detector == "orb" and s.layers == 3 and type(s.layers) is int
    assert s.mask == mask and s.image_size == (160, 120)
    assert Settings.from_dict(s.to_dict()) == s
    assert hash(s) == hash(Settings.from_dict(s.to_dict()))
    with pytest.raises(ValueError, match="unknown settings field"):
        Settings.from_dict({**s.to_dict(), "colour": "red"})


def test_check_compatible_names_every_hard_field():
    ref = Settings(code="hull", detector="sift", strength="response", layers=2)
    other = Settings(code="hull", detector="orb", strength="size", layers=3)
    with pytest.raises(SettingsMismatchError) as err:
        ref.check_compatible(other)
    msg = str(err.value)
    for name in ("detector", "strength", "layers"):
        assert name in msg
    assert err.value.fields == ("detector", "strength", "layers")
    assert isinstance(err.value, ValueError)
    with pytest.raises(SettingsMismatchError, match="layers") as err:
        ref.check_compatible(Settings(code="hull", layers="all"))
    assert err.value.fields == ("layers",)


def test_check_compatible_soft_fields_warn_or_raise_when_strict():
    ref = Settings(code="hull", max_features=500, image_size=(320, 240))
    with pytest.warns(SettingsWarning, match="max_features"):
        ref.check_compatible(Settings(code="hull", max_features=800))
    with pytest.raises(SettingsMismatchError, match="image_size"):
        ref.check_compatible(Settings(code="hull", max_features=500, image_size=(640, 480)), strict=True)
    # An unknown image size matches any; the library version is never compared.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref.check_compatible(Settings(code="hull", max_features=500, version="9.9.9"))


# --------------------------------------------------------------------------- frame forms
def test_every_frame_form_gives_the_same_code(tmp_path):
    img = textured(1)
    path = tmp_path / "a.png"
    cv2.imwrite(str(path), img)
    kps, desc = hct.extract(img, detector="orb")
    expected = direct_code(img, ORB)
    assert expected.total_bits > 0
    frames = [img, str(path), path, Frame(7, img, str(path), 1.5, (1.0, 2.0, 0.5), "lab"), (kps, desc)]
    out = list(encode_frames(frames, ORB))
    assert [fc.code for fc in out] == [expected] * 5
    assert [fc.index for fc in out] == [0, 1, 2, 7, 4]
    assert out[3] == FrameCode(7, expected, len(kps), 1.5, (1.0, 2.0, 0.5), "lab", str(path))
    assert out[1].path == str(path) and out[0].path is None
    assert all(fc.n_keypoints == len(kps) for fc in out)


def test_frame_like_objects_are_accepted():
    @dataclass
    class MyFrame:  # like hct.synth.SynthFrame: index, image, label, pose, timestamp; no path
        index: int
        image: np.ndarray
        label: str
        pose: tuple
        timestamp: float

    img = textured(9)
    (fc,) = list(encode_frames([MyFrame(4, img, "hall", (1.0, 2.0, 3.0), 0.5)], ORB))
    assert fc == FrameCode(4, direct_code(img, ORB), fc.n_keypoints, 0.5, (1.0, 2.0, 3.0), "hall", None)


def test_colour_and_grey_images_agree():
    grey = textured(2)
    bgr = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    a, b = encode_frames([grey, bgr], ORB)
    assert a.code == b.code


def test_array_stack_and_sequence_sources(tmp_path):
    imgs = np.stack([textured(s) for s in range(3)])
    codes = [fc.code for fc in encode_frames(imgs, ORB)]
    assert codes == [direct_code(i, ORB) for i in imgs]
    for i, im in enumerate(imgs):
        cv2.imwrite(str(tmp_path / f"img{i}.png"), im)
    seq_codes = [fc.code for fc in encode_frames(read_sequence(tmp_path), ORB)]
    folder_codes = [fc.code for fc in encode_frames(str(tmp_path), ORB)]
    assert seq_codes == codes == folder_codes


def test_single_image_must_be_wrapped():
    with pytest.raises(ValueError, match="wrap a single image"):
        encode_frames(np.zeros((60, 80, 3), np.uint8), ORB)
    with pytest.raises(TypeError, match="wrap a single frame"):
        encode_frames(hct.Code.from_bits(["01"]), ORB)


def test_unreadable_frames_are_skipped_and_counted(tmp_path):
    good = tmp_path / "good.png"
    cv2.imwrite(str(good), textured(3))
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    empty = tmp_path / "empty.jpg"
    empty.write_bytes(b"")
    frames = [str(good), str(tmp_path / "missing.png"), None, str(broken), str(empty), np.zeros((0, 5), np.uint8), str(tmp_path), str(good)]
    with pytest.warns(FrameSkippedWarning) as rec:
        stream = encode_frames(frames, ORB)
        out = list(stream)
    assert [fc.index for fc in out] == [0, 7]
    assert stream.read == 2
    assert [s[0] for s in stream.skipped] == [1, 2, 3, 4, 5, 6]
    reasons = dict((i, r) for i, _, r in stream.skipped)
    assert "no such file" in reasons[1] and "None" in reasons[2] and "folder" in reasons[6]
    assert len(rec) == 6
    assert all(str(tmp_path) in s[1] for s in stream.skipped if s[0] not in (2, 5))


def test_sequence_skips_are_counted_once(tmp_path):
    cv2.imwrite(str(tmp_path / "img0.png"), textured(4))
    (tmp_path / "img1.png").write_bytes(b"garbage")
    cv2.imwrite(str(tmp_path / "img2.png"), textured(5))
    with pytest.warns(FrameSkippedWarning) as rec:
        stream = encode_frames(read_sequence(tmp_path), ORB)
        out = list(stream)
    assert [fc.index for fc in out] == [0, 2]
    assert [s[0] for s in stream.skipped] == [1]
    assert len([w for w in rec if issubclass(w.category, FrameSkippedWarning)]) == 1


def test_missing_folder_fails_at_the_call(tmp_path):
    with pytest.raises(FileNotFoundError):
        encode_frames(tmp_path / "nope", ORB)


def test_bad_frame_type_is_an_error():
    with pytest.raises(TypeError, match="unsupported frame type"):
        list(encode_frames([3.5], ORB))


def test_codes_need_declared_settings():
    c = hct.Code.from_bits(["0110"])
    with pytest.raises(TypeError, match="settings"):
        list(encode_frames([c], ORB))
    out = list(encode_frames([c, FrameCode(9, c, label="x")], ORB, allow_codes=True))
    assert out == [FrameCode(0, c), FrameCode(9, c, label="x")]


def test_image_size_resizes_before_detection():
    img = textured(6, (240, 320))
    s = Settings(code="hull", detector="orb", image_size=(160, 120))
    stream = encode_frames([img], s)
    (fc,) = list(stream)
    small = cv2.resize(img, (160, 120), interpolation=cv2.INTER_AREA)
    assert fc.code == direct_code(small, ORB)
    assert fc.code != direct_code(img, ORB)
    assert stream.image_size == (160, 120)


def test_mask_restricts_keypoints():
    img = textured(7, (240, 320))
    mask = RingMask((160.0, 120.0), 30.0, 100.0)
    s = Settings(code="hull", detector="orb", mask=mask)
    (fc,) = list(encode_frames([img], s))
    kps, desc = hct.extract(img, detector="orb", mask=mask)
    assert fc.code == hct.encode(kps, desc)
    assert fc.n_keypoints == len(kps) < len(hct.extract(img, detector="orb")[0])


def test_default_detector_and_layers_are_used():
    img = textured(8, (240, 320))
    s = Settings(code="hull", layers=3)
    (fc,) = list(encode_frames([img], s))
    assert fc.code == direct_code(img, s)
    assert fc.code.num_layers == 3


def test_encoding_is_lazy():
    made = []

    def gen():
        for i in range(5):
            made.append(i)
            yield textured(i)

    stream = encode_frames(gen(), ORB)
    assert made == []
    next(stream)
    assert made == [0]
    next(stream)
    assert made == [0, 1]


def test_progress_bar_goes_to_stderr(capsys):
    list(encode_frames([textured(0), textured(1)], ORB, progress=True))
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "frame" in captured.err


def test_video_source_and_video_inside_a_list(tmp_path):
    path = str(tmp_path / "run.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 5, (160, 120))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for i in range(4):
        writer.write(cv2.cvtColor(textured(i), cv2.COLOR_GRAY2BGR))
    writer.release()
    stream = encode_frames(path, ORB)
    assert [fc.index for fc in stream] == [0, 1, 2, 3]
    # A video among image frames is not silently reduced to its first frame.
    with pytest.warns(FrameSkippedWarning, match="video"):
        stream = encode_frames([path, textured(0)], ORB)
        out = list(stream)
    assert [fc.index for fc in out] == [1] and stream.skipped[0][0] == 0
