"""Tests for hct.io: the Frame type, read_sequence over every source kind, COLD."""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hct.io as hio
from hct.io import Frame, FrameSkippedWarning, parse_cold_name, read_places, read_sequence
from hct.io import sources as hsources
from realdata import DATA, require

COLD_LABELS = DATA / "cold-labels"

# From cold-labels/PROVENANCE.txt: frames, the room labels that occur, and the
# number of room transitions (label changes between consecutive lines).
COLD_EXPECTED = {
    "freiburg/seq1_cloudy1": (1459, ["CR-A", "TL-A", "PA-A", "2PO1-A", "ST-A"], 8),
    "freiburg/seq2_cloudy1": (2146, ["CR-A", "PA-A", "2PO1-A", "TL-A", "LO-A", "ST-A", "1PO-A", "2PO2-A"], 14),
    "freiburg/seq3_cloudy1": (2236, ["CR-B", "2PO-B", "1PO-B", "TL-B", "ST-B"], 8),
    "ljubljana/seq1_cloudy1": (2112, ["CR", "LAB", "TL", "2PO", "PA"], 8),
    "ljubljana/seq2_cloudy1": (2267, ["CR", "LAB", "PA", "TL", "2PO", "KT"], 11),
    "saarbruecken/seq1_cloudy1": (997, ["CR-A", "PA-A", "2PO-A"], 4),
    "saarbruecken/seq2_cloudy1": (2815, ["CR-A", "TR-A", "CNR-A", "RL-A", "PA-A", "1PO-A", "2PO-A", "TL-A"], 14),
    "saarbruecken/seq3_cloudy1": (858, ["CR-B", "TL-B", "1PO-B", "PA-B"], 6),
    "saarbruecken/seq4_cloudy1": (1371, ["CR-B", "TL-B", "KT-B", "1PO-B", "PA-B"], 8),
}


# --------------------------------------------------------------------------- #
# fixture generators (everything is built in tmp_path at test time)

def _img(value: int, shape=(24, 32)) -> np.ndarray:
    """A BGR image whose mean identifies it (value) even after JPEG."""
    img = np.full((*shape, 3), value, np.uint8)
    img[2:6, 2:6] = 255 - value  # a little structure so encoders do real work
    return img


def _mean_id(img: np.ndarray) -> float:
    return float(img[8:, 8:].mean())


def _write(path: Path, value: int) -> Path:
    assert cv2.imwrite(str(path), _img(value)), path
    return path


def _corrupt(path: Path) -> Path:
    path.write_bytes(b"this is not an image\x00\x01\x02" * 10)
    return path


def _truncated_jpeg(path: Path, value: int = 128) -> Path:
    ok, buf = cv2.imencode(".jpg", (np.random.default_rng(value).random((40, 50, 3)) * 255).astype(np.uint8))
    assert ok
    data = buf.tobytes()
    path.write_bytes(data[: len(data) // 2])
    return path


# Real-looking COLD names: the first three come from freiburg/seq1, the x22
# form (no fraction) from ljubljana/seq1; the rest follow the same pattern.
COLD_FIXTURE = [
    # (name, label)
    ("t1152886489.631946_x0.200554_y0.000158_a0.000639.jpeg", "CR-A"),
    ("t1152886489.835959_x0.200554_y0.000160_a0.000644.jpeg", "CR-A"),
    ("t1152886490.040076_x0.205133_y0.000557_a0.002507.jpeg", "CR-A"),
    ("t1152886490.243962_x0.251311_y-0.000912_a-0.012263.jpeg", "CR-A"),  # corrupt below
    ("t1152886490.448102_x22_y-1.57571_a-1.60816.jpeg", "TL-A"),
    ("t1152886490.652071_x-0.377813_y-0.041222_a-0.104031.jpeg", "TL-A"),
    ("t1152886490.855893_x-1.403366_y-2.911702_a3.041234.jpeg", "PA-A"),
    ("t1152886491.059974_x-12.094218_y-3.520064_a-3.129887.jpeg", "PA-A"),
]
COLD_CORRUPT = 3


def make_cold(root: Path, *, corrupt: int | None = COLD_CORRUPT, std_cam: bool = True,
              missing: int | None = None) -> Path:
    """A COLD-shaped sequence folder: omni_cam/, std_cam/, localization/places.lst.

    Frame i has grey level 20 * i + 10 in omni_cam and 20 * i + 15 in std_cam.
    """
    seq = root / "seq1_cloudy1"
    (seq / "omni_cam").mkdir(parents=True)
    (seq / "localization").mkdir()
    if std_cam:
        (seq / "std_cam").mkdir()
    for i, (name, _) in enumerate(COLD_FIXTURE):
        if i == missing:
            continue
        if i == corrupt:
            _corrupt(seq / "omni_cam" / name)
        else:
            _write(seq / "omni_cam" / name, 20 * i + 10)
        if std_cam:
            _write(seq / "std_cam" / name, 20 * i + 15)
    # places.lst is in time order; the directory listing order is arbitrary.
    (seq / "localization" / "places.lst").write_text(
        "".join(f"{n} {lab}\n" for n, lab in COLD_FIXTURE)
    )
    return seq


def _iterate(seq):
    """All frames of seq, with the FrameSkippedWarnings it raised."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        frames = list(seq)
    skipped_warnings = [w for w in rec if issubclass(w.category, FrameSkippedWarning)]
    return frames, skipped_warnings


# --------------------------------------------------------------------------- #
# COLD names and labels

def test_parse_cold_name_example():
    assert parse_cold_name("t1152886489.631946_x0.200554_y0.000158_a0.000639.jpeg") == (
        1152886489.631946, 0.200554, 0.000158, 0.000639)


def test_parse_cold_name_negative_integer_and_directory():
    assert parse_cold_name("t1152886491.268246_x0.526275_y-0.002074_a-0.032673.jpeg") == (
        1152886491.268246, 0.526275, -0.002074, -0.032673)
    # Occurs in ljubljana/seq1: an integer coordinate without a fraction.
    assert parse_cold_name("t1151922718.314922_x22_y-1.57571_a-1.60816.jpeg") == (
        1151922718.314922, 22.0, -1.57571, -1.60816)
    assert parse_cold_name(Path("seq/omni_cam") / "t1.5_x-2_y3.25_a-0.5.jpeg") == (1.5, -2.0, 3.25, -0.5)
    assert parse_cold_name("t1.5_x1e-05_y3_a0.JPEG") == (1.5, 1e-05, 3.0, 0.0)


@settings(max_examples=300, deadline=None)
@given(
    t=st.floats(0, 4e9, allow_nan=False),
    xya=st.tuples(*[st.floats(-1e4, 1e4, allow_nan=False)] * 3),
    ext=st.sampled_from(["jpeg", "jpg", "JPEG", "png"]),
)
def test_parse_cold_name_roundtrip(t, xya, ext):
    # repr() gives the shortest string that reads back to the same float.
    x, y, a = xya
    name = f"t{t!r}_x{x!r}_y{y!r}_a{a!r}.{ext}"
    assert parse_cold_name(name) == (t, x, y, a)


@pytest.mark.parametrize("bad", [
    "",
    "image0001.jpeg",
    "t1152886489.631946_x0.2_y0.1.jpeg",              # no heading
    "t1152886489.631946_x0.2_y0.1_a0.3",              # no extension
    "t1152886489.631946_x0.2_y0.1_a0.3.txt",
    "t1152886489.631946_y0.1_x0.2_a0.3.jpeg",         # fields out of order
    "t1152886489.631946_x--0.2_y0.1_a0.3.jpeg",
    "t1152886489.631946_x0.2_y0.1_a0.3.jpeg.bak",
    "x1152886489.631946_x0.2_y0.1_a0.3.jpeg",
    "t_x0.2_y0.1_a0.3.jpeg",
])
def test_parse_cold_name_malformed(bad):
    with pytest.raises(ValueError, match="COLD"):
        parse_cold_name(bad)


def _real_places():
    require(COLD_LABELS)
    return {key: COLD_LABELS / key / "localization" / "places.lst" for key in COLD_EXPECTED}


def test_read_places_all_real_label_files():
    files = _real_places()
    total = 0
    for key, path in files.items():
        n_frames, labels, transitions = COLD_EXPECTED[key]
        rows = read_places(path)
        assert len(rows) == n_frames, key
        total += len(rows)
        assert {lab for _, lab in rows} == set(labels), key
        changes = sum(1 for a, b in zip(rows, rows[1:]) if a[1] != b[1])
        assert changes == transitions, key
        parsed = [parse_cold_name(name) for name, _ in rows]
        times = [p[0] for p in parsed]
        assert all(b > a for a, b in zip(times, times[1:])), f"{key}: timestamps not increasing"
        assert all(all(math.isfinite(v) for v in p) for p in parsed)
        # Headings are radians in (-pi, pi]; positions within a building.
        assert all(-math.pi - 1e-3 <= p[3] <= math.pi + 1e-3 for p in parsed), key
        assert all(abs(p[1]) < 200 and abs(p[2]) < 200 for p in parsed), key
        # The folder form gives the same rows.
        assert read_places(path.parent.parent) == rows
    assert total == 16261


def test_read_places_real_contains_negative_and_integer_fields():
    files = _real_places()
    names = [n for p in files.values() for n, _ in read_places(p)]
    assert any("_y-" in n for n in names) and any("_a-" in n for n in names) and any("_x-" in n for n in names)
    assert "t1151922718.314922_x22_y-1.57571_a-1.60816.jpeg" in names


def test_read_places_errors(tmp_path):
    good = "t1.0_x0_y0_a0.jpeg CR\n"
    f = tmp_path / "places.lst"
    f.write_text(good + "\n" + "t2.0_x0_y0_a0.jpeg CR extra\n")
    with pytest.raises(ValueError, match=r"places\.lst, line 3: expected 2 fields"):
        read_places(f)
    f.write_text(good + "t2.0_x0_y0.jpeg CR\n")
    with pytest.raises(ValueError, match=r"places\.lst, line 2: not a COLD image name"):
        read_places(f)
    f.write_text(good + "lonely\n")
    with pytest.raises(ValueError, match="line 2"):
        read_places(f)
    f.write_bytes(b"\xff\xfe\x00garbage\x89PNG\n")
    with pytest.raises(ValueError, match="line 1: not ASCII"):
        read_places(f)
    with pytest.raises(FileNotFoundError, match="nope"):
        read_places(tmp_path / "nope" / "places.lst")
    # Blank lines and CRLF endings are fine.
    f.write_bytes(b"\r\nt1.0_x0_y0_a0.jpeg CR\r\n\r\nt2.0_x1_y0_a0.jpeg PA\r\n")
    assert read_places(f) == [("t1.0_x0_y0_a0.jpeg", "CR"), ("t2.0_x1_y0_a0.jpeg", "PA")]


# --------------------------------------------------------------------------- #
# COLD sequences

def test_cold_sequence_labels_poses_timestamps_and_corrupt_frame(tmp_path):
    seq_dir = make_cold(tmp_path)
    seq = read_sequence(seq_dir)
    assert seq.kind == "cold" and seq.camera == "omni_cam"
    assert len(seq) == len(COLD_FIXTURE)
    frames, warned = _iterate(seq)
    assert [f.index for f in frames] == [i for i in range(len(COLD_FIXTURE)) if i != COLD_CORRUPT]
    corrupt_path = str(seq_dir / "omni_cam" / COLD_FIXTURE[COLD_CORRUPT][0])
    assert len(seq.skipped) == 1
    idx, path, reason = seq.skipped[0]
    assert (idx, path) == (COLD_CORRUPT, corrupt_path) and reason
    assert len(warned) == 1 and corrupt_path in str(warned[0].message)
    for f in frames:
        name, label = COLD_FIXTURE[f.index]
        t, x, y, a = parse_cold_name(name)
        assert f.label == label
        assert f.timestamp == t
        assert f.pose == (x, y, a)
        assert f.path == str(seq_dir / "omni_cam" / name)
        assert f.image.dtype == np.uint8 and f.image.shape == (24, 32, 3)
        assert abs(_mean_id(f.image) - (20 * f.index + 10)) < 4
    ts = [f.timestamp for f in frames]
    assert ts == sorted(ts)


def test_cold_stride_range_time_camera(tmp_path):
    seq_dir = make_cold(tmp_path)
    times = [parse_cold_name(n)[0] for n, _ in COLD_FIXTURE]

    seq = read_sequence(seq_dir, stride=2)
    assert len(seq) == 4
    frames, warned = _iterate(seq)
    assert [f.index for f in frames] == [0, 2, 4, 6]
    assert seq.skipped == [] and warned == []

    seq = read_sequence(seq_dir, stride=3)  # 0, 3 (corrupt), 6
    frames, warned = _iterate(seq)
    assert [f.index for f in frames] == [0, 6]
    assert [s[0] for s in seq.skipped] == [3] and len(warned) == 1

    frames, _ = _iterate(read_sequence(seq_dir, start=4, stop=7))
    assert [f.index for f in frames] == [4, 5, 6]
    frames, _ = _iterate(read_sequence(seq_dir, start=-2))
    assert [f.index for f in frames] == [6, 7]

    # Half-open [t_start, t_stop), on the files' own Unix clock.
    seq = read_sequence(seq_dir, t_start=times[2], t_stop=times[6])
    assert len(seq) == 4
    frames, _ = _iterate(seq)
    assert [f.index for f in frames] == [2, 4, 5]
    assert [s[0] for s in seq.skipped] == [3]
    frames, _ = _iterate(read_sequence(seq_dir, t_start=times[5], stride=2))
    assert [f.index for f in frames] == [5, 7]
    frames, _ = _iterate(read_sequence(seq_dir, t_stop=times[1] + 0.01, grayscale=True))
    assert [f.index for f in frames] == [0, 1] and frames[0].image.ndim == 2
    with pytest.raises(ValueError, match="selects no frame"):
        read_sequence(seq_dir, t_start=0.0, t_stop=60.0)  # relative seconds on a Unix clock

    seq = read_sequence(seq_dir, camera="std_cam")
    assert seq.camera == "std_cam"
    frames, warned = _iterate(seq)
    assert len(frames) == len(COLD_FIXTURE) and warned == []
    assert all(abs(_mean_id(f.image) - (20 * f.index + 15)) < 4 for f in frames)
    assert frames[4].label == "TL-A" and frames[4].pose == (22.0, -1.57571, -1.60816)
    with pytest.raises(ValueError, match="camera"):
        read_sequence(seq_dir, camera="left_cam")
    # The camera argument is ignored by non-COLD sources (callers may always pass it).
    assert len(read_sequence(seq_dir / "omni_cam" / COLD_FIXTURE[0][0], camera="std_cam")) == 1


def test_cold_only_std_cam(tmp_path):
    seq_dir = make_cold(tmp_path, corrupt=None)
    for p in (seq_dir / "omni_cam").iterdir():
        p.unlink()
    (seq_dir / "omni_cam").rmdir()
    with pytest.raises(FileNotFoundError, match="camera='std_cam'"):
        read_sequence(seq_dir)
    assert len(read_sequence(seq_dir, camera="std_cam")) == len(COLD_FIXTURE)


def test_cold_camera_folder_given_directly(tmp_path):
    seq_dir = make_cold(tmp_path, corrupt=None)
    seq = read_sequence(seq_dir / "std_cam")
    assert seq.kind == "cold" and seq.camera == "std_cam"
    frames, _ = _iterate(seq)
    assert [f.label for f in frames] == [lab for _, lab in COLD_FIXTURE]


def test_cold_missing_image_is_skipped_keeping_indices(tmp_path):
    seq_dir = make_cold(tmp_path, corrupt=None, std_cam=False, missing=5)
    seq = read_sequence(seq_dir)
    assert len(seq) == 8
    frames, warned = _iterate(seq)
    assert [f.index for f in frames] == [0, 1, 2, 3, 4, 6, 7]
    assert frames[5].label == COLD_FIXTURE[6][1]
    assert seq.skipped[0][0] == 5 and "missing" in seq.skipped[0][2] and len(warned) == 1


def test_cold_without_labels_and_stray_files(tmp_path):
    seq_dir = make_cold(tmp_path, corrupt=None)
    (seq_dir / "localization" / "places.lst").unlink()
    _write(seq_dir / "omni_cam" / "thumbnail.jpeg", 3)
    with pytest.warns(UserWarning, match="not a COLD image name"):
        seq = read_sequence(seq_dir)
    frames, _ = _iterate(seq)
    assert len(frames) == 8 and all(f.label is None for f in frames)
    assert all(f.pose is not None for f in frames)


def test_cold_labels_only_folder_is_a_clear_error(tmp_path):
    seq = tmp_path / "seq"
    (seq / "localization").mkdir(parents=True)
    (seq / "localization" / "places.lst").write_text("t1.0_x0_y0_a0.jpeg CR\n")
    with pytest.raises(ValueError, match="omni_cam"):
        read_sequence(seq)
    real = COLD_LABELS / "freiburg" / "seq1_cloudy1"
    if real.is_dir():
        with pytest.raises(ValueError, match="omni_cam"):
            read_sequence(real)
    (seq / "omni_cam").mkdir()
    with pytest.raises(ValueError, match="no COLD images"):
        read_sequence(seq)


# --------------------------------------------------------------------------- #
# folders and path lists

def test_folder_natural_sort_and_filtering(tmp_path):
    d = tmp_path / "frames"
    d.mkdir()
    values = {"img10.png": 100, "img2.jpg": 20, "img1.JPEG": 10, "IMG3.PNG": 30, "img2b.bmp": 25,
              "img0011.tif": 110}
    for name, v in values.items():
        _write(d / name, v)
    (d / "notes.txt").write_text("not an image")
    (d / ".hidden.jpg").write_bytes(b"AppleDouble junk")
    (d / "sub.png").mkdir()  # a folder with an image-like name
    seq = read_sequence(d)
    assert seq.kind == "folder" and len(seq) == 6
    frames, warned = _iterate(seq)
    assert warned == []
    assert [os.path.basename(f.path) for f in frames] == [
        "img1.JPEG", "img2.jpg", "img2b.bmp", "IMG3.PNG", "img10.png", "img0011.tif"]
    assert [f.index for f in frames] == list(range(6))
    for f in frames:
        assert abs(_mean_id(f.image) - values[os.path.basename(f.path)]) < 4
        assert f.timestamp is None and f.pose is None and f.label is None
    frames, _ = _iterate(read_sequence(d, stride=2, start=1))
    assert [os.path.basename(f.path) for f in frames] == ["img2.jpg", "IMG3.PNG", "img0011.tif"]
    with pytest.raises(ValueError, match="timestamps"):
        read_sequence(d, t_start=1.0)


def test_natural_key():
    names = ["a10", "a2", "A1", "a01", "b", "a2x", ""]
    # Numbers by value, text without case; equal keys fall back to the raw string.
    assert sorted(names, key=hio.natural_key) == ["", "A1", "a01", "a2", "a2x", "a10", "b"]


def test_all_extensions_read(tmp_path):
    for ext in hio.IMAGE_EXTENSIONS:
        p = tmp_path / f"x{ext.upper()}"
        if cv2.imwrite(str(tmp_path / f"x{ext}"), _img(60)):
            os.replace(tmp_path / f"x{ext}", p)
    frames, warned = _iterate(read_sequence(tmp_path))
    assert warned == [] and len(frames) >= 8  # webp may be missing from some builds
    assert all(abs(_mean_id(f.image) - 60) < 6 for f in frames)


def test_explicit_path_list_keeps_order(tmp_path):
    paths = [_write(tmp_path / f"f{i}.png", v) for i, v in enumerate([50, 10, 90])]
    order = [paths[2], str(paths[0]), paths[1], paths[2]]
    seq = read_sequence(order)
    assert seq.kind == "paths" and len(seq) == 4
    frames, _ = _iterate(seq)
    assert [f.path for f in frames] == [str(p) for p in order]
    assert [round(_mean_id(f.image)) for f in frames] == [90, 50, 10, 90]
    frames, _ = _iterate(read_sequence(tuple(order), stride=2, grayscale=True))
    assert [f.index for f in frames] == [0, 2] and frames[0].image.shape == (24, 32)
    with pytest.raises(FileNotFoundError, match="ghost.png"):
        read_sequence([paths[0], tmp_path / "ghost.png"])
    with pytest.raises(TypeError, match="only paths or only"):
        read_sequence([paths[0], _img(3)])
    with pytest.raises(ValueError, match="empty"):
        read_sequence([])


def test_single_image_file(tmp_path):
    p = _write(tmp_path / "one.png", 77)
    frames, _ = _iterate(read_sequence(p))
    assert len(frames) == 1 and frames[0].path == str(p)


def test_cold_names_in_a_plain_list_give_timestamps(tmp_path):
    names = [n for n, _ in COLD_FIXTURE[:3]]
    paths = [_write(tmp_path / n, 40) for n in names]
    frames, _ = _iterate(read_sequence(paths))
    assert [f.timestamp for f in frames] == [parse_cold_name(n)[0] for n in names]
    assert all(f.label is None for f in frames)
    t1 = parse_cold_name(names[1])[0]
    frames, _ = _iterate(read_sequence(tmp_path, t_start=t1))
    assert len(frames) == 2


def test_corrupt_files_are_skipped_and_counted(tmp_path):
    _write(tmp_path / "a1.png", 10)
    _corrupt(tmp_path / "a2.png")
    (tmp_path / "a3.jpg").write_bytes(b"")
    _truncated_jpeg(tmp_path / "a4.jpg")
    _write(tmp_path / "a5.jpg", 50)
    seq = read_sequence(tmp_path)
    assert len(seq) == 5
    frames, warned = _iterate(seq)
    assert [f.index for f in frames] == [0, 4]
    assert [s[0] for s in seq.skipped] == [1, 2, 3]
    assert [os.path.basename(s[1]) for s in seq.skipped] == ["a2.png", "a3.jpg", "a4.jpg"]
    reasons = [s[2] for s in seq.skipped]
    assert "empty" in reasons[1] and "truncated" in reasons[2]
    assert len(warned) == 3 and all(issubclass(w.category, FrameSkippedWarning) for w in warned)
    # A new iteration starts a new list (no double counting).
    _iterate(seq)
    assert len(seq.skipped) == 3


def test_sequence_is_lazy(tmp_path):
    from hct.io.sources import _READ_AHEAD

    n = _READ_AHEAD + 4
    for i in range(n):
        _write(tmp_path / f"f{i}.png", 10 * i)
    seq = read_sequence(tmp_path)
    it = iter(seq)
    first = next(it)
    assert first.index == 0 and seq.skipped == []
    # Files are decoded at most _READ_AHEAD frames ahead of the consumer: one further
    # away, removed now, is skipped when reached.
    gone = _READ_AHEAD + 2
    (tmp_path / f"f{gone}.png").unlink()
    with pytest.warns(FrameSkippedWarning):
        rest = list(it)
    assert [f.index for f in rest] == [i for i in range(1, n) if i != gone]
    assert seq.skipped[0][0] == gone and seq.skipped[0][2].startswith("cannot read")


def test_missing_and_empty_sources(tmp_path):
    with pytest.raises(FileNotFoundError, match="no_such_dir"):
        read_sequence(tmp_path / "no_such_dir")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="empty.*no images"):
        read_sequence(empty)
    (empty / "readme.txt").write_text("x")
    with pytest.raises(ValueError, match="no images"):
        read_sequence(empty)
    with pytest.raises(ValueError, match="camera must be one of"):
        read_sequence(empty, camera="left_cam")


def test_argument_checks(tmp_path):
    _write(tmp_path / "a.png", 1)
    with pytest.raises(ValueError, match="stride"):
        read_sequence(tmp_path, stride=0)
    with pytest.raises(TypeError, match="stride"):
        read_sequence(tmp_path, stride=1.5)
    with pytest.raises(TypeError, match="start"):
        read_sequence(tmp_path, start="1")
    with pytest.raises(ValueError, match="NaN"):
        read_sequence(tmp_path, t_stop=float("nan"))
    with pytest.raises(TypeError, match="unsupported source"):
        read_sequence(42)
    with pytest.raises(TypeError, match="unsupported source"):
        read_sequence(b"frames/")


# --------------------------------------------------------------------------- #
# video

def _write_video(path: Path, n: int, fps: float = 10.0) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (64, 48))
    assert writer.isOpened(), "MJPG/AVI writer unavailable in this cv2 build"
    for i in range(n):
        writer.write(np.full((48, 64, 3), 10 + 15 * i, np.uint8))
    writer.release()
    return path


def test_video_roundtrip(tmp_path):
    path = _write_video(tmp_path / "clip.avi", 12)
    seq = read_sequence(path)
    assert seq.kind == "video" and len(seq) == 12
    frames, warned = _iterate(seq)
    assert warned == [] and len(frames) == 12
    assert [f.index for f in frames] == list(range(12))
    assert all(f.path is None and f.image.shape == (48, 64, 3) for f in frames)
    assert [round(float(f.image.mean())) for f in frames] == pytest.approx(
        [10 + 15 * i for i in range(12)], abs=3)
    assert [f.timestamp for f in frames] == pytest.approx([i / 10 for i in range(12)], abs=1e-6)

    seq = read_sequence(path, stride=5)
    assert len(seq) == 3
    assert [f.index for f in seq] == [0, 5, 10]
    seq = read_sequence(path, start=3, stop=9, stride=2, grayscale=True)
    assert len(seq) == 3
    frames = list(seq)
    assert [f.index for f in frames] == [3, 5, 7] and frames[0].image.ndim == 2
    # Time ranges use seconds from the start of the video; length unknown then.
    seq = read_sequence(path, t_start=0.25, t_stop=0.75)
    assert seq.length is None
    with pytest.raises(TypeError):
        len(seq)
    assert [f.index for f in seq] == [3, 4, 5, 6, 7]
    # Re-iterable: the video is reopened.
    assert [f.index for f in seq] == [3, 4, 5, 6, 7]
    with pytest.raises(ValueError, match="negative"):
        read_sequence(path, start=-2)


def test_unreadable_video(tmp_path):
    bad = tmp_path / "broken.avi"
    bad.write_bytes(b"definitely not a video" * 50)
    with pytest.raises(ValueError, match="broken.avi"):
        read_sequence(bad)
    with pytest.raises(FileNotFoundError, match="absent.mp4"):
        read_sequence(tmp_path / "absent.mp4")


def test_video_frame_that_fails_to_decode_is_skipped(tmp_path, monkeypatch):
    path = _write_video(tmp_path / "clip.avi", 4)
    real = cv2.VideoCapture

    class FlakyCapture:
        """The real capture, except that frame 2 cannot be retrieved."""

        def __init__(self, *a):
            self._cap = real(*a)
            self._pos = -1

        def grab(self):
            ok = self._cap.grab()
            self._pos += ok
            return ok

        def retrieve(self):
            if self._pos == 2:
                return False, None
            return self._cap.retrieve()

        def __getattr__(self, name):
            return getattr(self._cap, name)

    monkeypatch.setattr(hsources.cv2, "VideoCapture", FlakyCapture)
    seq = read_sequence(path)
    frames, warned = _iterate(seq)
    assert [f.index for f in frames] == [0, 1, 3]
    assert seq.skipped == [(2, None, "video frame could not be decoded")] and len(warned) == 1


# --------------------------------------------------------------------------- #
# arrays

def test_array_sources():
    imgs = [_img(10 * i) for i in range(5)]
    seq = read_sequence(imgs, stride=2)
    assert seq.kind == "arrays" and len(seq) == 3
    frames = list(seq)
    assert [f.index for f in frames] == [0, 2, 4]
    assert frames[1].image is imgs[2]  # no copy
    assert all(f.path is None and f.timestamp is None for f in frames)

    gen = (im for im in imgs)
    seq = read_sequence(gen, start=1, stop=4)
    with pytest.raises(TypeError):
        len(seq)
    assert [f.index for f in seq] == [1, 2, 3]

    stack = np.stack([im[:, :, 0] for im in imgs])  # (N, H, W)
    frames = list(read_sequence(stack, start=-2))
    assert [f.index for f in frames] == [3, 4] and frames[0].image.shape == (24, 32)
    frames = list(read_sequence(np.stack(imgs), grayscale=True))
    assert len(frames) == 5 and frames[0].image.ndim == 2

    frames = list(read_sequence([np.zeros((5, 6, 4), np.uint8), np.zeros((5, 6, 1), np.uint8)]))
    assert frames[0].image.shape == (5, 6, 3) and frames[1].image.shape == (5, 6)

    seq = read_sequence([imgs[0], None, imgs[1]])
    frames, warned = _iterate(seq)
    assert [f.index for f in frames] == [0, 2] and seq.skipped == [(1, None, "frame is None")]
    assert len(warned) == 1

    with pytest.raises(ValueError, match="wrap a single image"):
        read_sequence(imgs[0])
    with pytest.raises(ValueError, match="timestamps"):
        read_sequence(imgs, t_start=0.0)
    with pytest.raises(TypeError, match="uint8"):
        list(read_sequence([np.zeros((4, 4), np.float32)]))
    with pytest.raises(TypeError, match="numpy array"):
        list(read_sequence(iter([imgs[0], "x.png"])))


# --------------------------------------------------------------------------- #
# Frame

def test_frame_type():
    img = np.zeros((4, 6, 3), np.uint8)
    f = Frame(index=3, image=img, path="a.png", timestamp=1.5, pose=(1.0, 2.0, 0.5), label="CR")
    assert f.shape == (4, 6, 3)
    assert "image" not in repr(f) and "CR" in repr(f)
    with pytest.raises(AttributeError):
        f.index = 4
    assert f != Frame(3, img, "a.png", 1.5, (1.0, 2.0, 0.5), "CR")  # identity semantics
    assert len({f, f}) == 1
    with pytest.raises(TypeError, match="uint8"):
        Frame(0, img.astype(np.float32), None, None, None, None)
    with pytest.raises(ValueError, match="shape"):
        Frame(0, np.zeros((4, 6, 2), np.uint8), None, None, None, None)
    with pytest.raises(ValueError, match=">= 0"):
        Frame(-1, img, None, None, None, None)


# --------------------------------------------------------------------------- #
# folder listings: cached per process, never stale


def test_folder_listing_is_reused_and_sees_every_change(tmp_path, monkeypatch):
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(6):
        _write(folder / f"img{i}.png", 10 * i)
    calls = []
    real = hsources._list_images
    monkeypatch.setattr(hsources, "_list_images", lambda p: calls.append(p) or real(p))
    assert [f.index for f in read_sequence(folder, start=0, stop=3)] == [0, 1, 2]
    assert [f.index for f in read_sequence(folder, start=3)] == [3, 4, 5]
    assert len(calls) == 1  # the second range reused the listing
    _write(folder / "img10.png", 200)
    assert len(read_sequence(folder)) == 7 and len(calls) == 2
    os.rename(folder / "img0.png", folder / "img99.png")
    seq = read_sequence(folder)
    assert [Path(f.path).name for f in seq][-1] == "img99.png" and len(calls) == 3
    (folder / "img3.png").unlink()
    assert len(read_sequence(folder)) == 6


def test_cold_listing_sees_a_new_places_file(tmp_path):
    seq = make_cold(tmp_path, corrupt=None, std_cam=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        before = [f.label for f in read_sequence(seq)]
        places = seq / "localization" / "places.lst"
        lines = places.read_text().splitlines()
        places.write_text("".join(f"{ln.split()[0]} ROOM{i}\n" for i, ln in enumerate(lines)))
        after = [f.label for f in read_sequence(seq)]
    assert after == [f"ROOM{i}" for i in range(len(lines))] != before
