"""ROS 1 bags, ROS 2 bags (sqlite3, MCAP) and MCAP files as inputs, on real bags written
by rosbags' own writers from rendered demo frames."""

from __future__ import annotations

import math
import os
import sys
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest

pytest.importorskip("rosbags")

import hct  # noqa: E402
from cli_run import run  # noqa: E402
from hct.io import FrameSkippedWarning, read_sequence  # noqa: E402
from hct.io.ros import BagError, bag_info  # noqa: E402
from hct.synth import FloorPlan, Lighting, Tour, render_tour  # noqa: E402
from hct.synth.bag import DEFAULT_T0, write_bag  # noqa: E402
from hct.topomap import Map  # noqa: E402

STORAGES = {"ros1": "run.bag", "sqlite3": "run_db", "mcap": "run_mcap", "mcap-file": "run.mcap"}


def assert_one_line_error(rc, err, *words):
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("hct: error: "), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, err)


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".") or p.suffix in (".hctmap", ".tmp"))


@pytest.fixture(scope="module")
def plan():
    return FloorPlan.generate(seed=3)


@pytest.fixture(scope="module")
def frames(plan):
    return list(render_tour(plan, Tour.mapping(plan, frames=12), size=(96, 72), lighting=Lighting.day(), seed=1))


@pytest.fixture(scope="module")
def bags(frames, tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    out = {}
    for storage, name in STORAGES.items():
        write_bag(frames, root / name, storage=storage, odometry="/odom")
        out[storage] = root / name
    return out


def same_angle(a, b, tol=1e-9):
    return abs(math.atan2(math.sin(a - b), math.cos(a - b))) < tol


# --------------------------------------------------------------------------- round trips

@pytest.mark.parametrize("storage", list(STORAGES))
def test_round_trip_frames_stamps_poses(bags, frames, storage):
    seq = read_sequence(bags[storage], odometry="/odom")
    assert seq.kind == "bag" and len(seq) == len(frames) and seq.topic == "/camera/image_raw"
    got = list(seq)
    assert [f.index for f in got] == list(range(len(frames)))
    for f, src in zip(got, frames):
        assert np.array_equal(f.image, src.image)
        # The header stamp (not the receive time, 5 ms later).
        assert f.timestamp == pytest.approx(DEFAULT_T0 + src.timestamp, abs=1e-6)
        assert f.pose[:2] == pytest.approx(src.pose[:2], abs=1e-9)
        assert same_angle(f.pose[2], src.pose[2])
        assert f.path is None and f.label is None
    assert seq.skipped == []
    # Re-iterable, as other sources.
    assert len(list(seq)) == len(frames)


@pytest.mark.parametrize("encoding", ["mono8", "mono16", "rgb8", "rgba8", "bgra8"])
def test_raw_encodings(frames, tmp_path, encoding):
    bag = tmp_path / "enc.bag"
    write_bag(frames[:3], bag, encoding=encoding)
    got = list(read_sequence(bag))
    for f, src in zip(got, frames):
        if encoding.startswith("mono"):
            gray = cv2.cvtColor(src.image, cv2.COLOR_BGR2GRAY)
            assert np.array_equal(f.image, cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))
        else:
            assert np.array_equal(f.image, src.image)
    grey = list(read_sequence(bag, grayscale=True))
    assert grey[0].image.ndim == 2


@pytest.mark.parametrize("fmt", ["png", "jpeg"])
def test_compressed_images(frames, tmp_path, fmt):
    bag = tmp_path / "c"
    write_bag(frames[:4], bag, storage="mcap", compressed=fmt)
    seq = read_sequence(bag)
    assert seq.msgtype == "sensor_msgs/msg/CompressedImage"
    got = list(seq)
    assert len(got) == 4
    err = np.abs(got[1].image.astype(int) - frames[1].image.astype(int)).mean()
    assert err == 0 if fmt == "png" else err < 6


def test_zero_header_stamp_falls_back_to_receive_time(frames, tmp_path):
    bag = tmp_path / "z.bag"
    write_bag(frames[:3], bag, zero_stamps=True, latency=0.25)
    got = list(read_sequence(bag))
    assert [f.timestamp for f in got] == pytest.approx([DEFAULT_T0 + f.timestamp + 0.25 for f in frames[:3]], abs=1e-6)


@pytest.mark.parametrize("odom_type", ["nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped"])
def test_odometry_interpolated_at_stamps(frames, tmp_path, odom_type):
    ts = [f.timestamp for f in frames]
    # Odometry at its own times covering only the middle of the run: x = t, y = -2t, and a
    # yaw that turns through +-pi, so that the interpolation has to go the short way round.
    lo, hi = ts[2] - 0.3, ts[-3] + 0.4
    odo_t = np.linspace(lo, hi, 7)
    yaw = lambda t: math.pi - 0.5 + 0.05 * t  # noqa: E731
    poses = [(t, (t, -2 * t, math.atan2(math.sin(yaw(t)), math.cos(yaw(t))))) for t in odo_t]
    bag = tmp_path / "o.bag"
    write_bag(frames, bag, odometry="/pose", odometry_type=odom_type, poses=poses)
    got = list(read_sequence(bag, odometry="/pose"))
    for f, t in zip(got, ts):
        if not lo <= t <= hi:
            assert f.pose is None
            continue
        x, y, a = f.pose
        assert x == pytest.approx(t, abs=1e-6) and y == pytest.approx(-2 * t, abs=1e-6)
        assert same_angle(a, yaw(t), tol=1e-6)
    assert sum(f.pose is None for f in got) == 4


def test_selection_stride_range_and_time(bags, frames):
    bag = bags["ros1"]
    seq = read_sequence(bag, stride=3, start=1, stop=-1)
    assert len(seq) == 4 and [f.index for f in seq] == [1, 4, 7, 10]
    t = [DEFAULT_T0 + f.timestamp for f in frames]
    seq = read_sequence(bag, t_start=t[3], t_stop=t[8], stride=2)
    assert seq.length is None
    assert [f.index for f in seq] == [3, 5, 7]


# --------------------------------------------------------------------------- topics and bad input

def _write_custom(path: Path, topics: dict[str, tuple[str, list]], ros1: bool = True) -> None:
    """A bag with the given {topic: (msgtype, [messages])}, through rosbags' writers."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    writer = Writer1(path) if ros1 else Writer2(path, version=9)
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    with writer:
        for topic, (msgtype, msgs) in topics.items():
            conn = writer.add_connection(topic, msgtype, typestore=store)
            for i, msg in enumerate(msgs):
                writer.write(conn, 1_000_000_000 + i, ser(msg, msgtype))


def _string_msgs(n):
    from rosbags.typesys import Stores, get_typestore

    return [get_typestore(Stores.ROS1_NOETIC).types["std_msgs/msg/String"](data=f"m{i}") for i in range(n)]


@pytest.fixture
def two_topics(frames, tmp_path):
    a, b = tmp_path / "a.bag", tmp_path / "b.bag"
    write_bag(frames[:3], a, topic="/front/image")
    write_bag(frames[:5], b, topic="/rear/image", compressed="png")
    # Merge by writing a third bag from both: simpler, read their raw messages and write them again.
    from rosbags.rosbag1 import Reader, Writer

    out = tmp_path / "two.bag"
    with Writer(out) as w:
        for src in (a, b):
            with Reader(src) as r:
                conns = {c.id: w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, md5sum=c.digest)
                         for c in r.connections}
                for c, t, raw in r.messages():
                    w.write(conns[c.id], t, raw)
    return out


def test_topic_selection(two_topics, capsys):
    with pytest.raises(BagError, match=r"2 image topics.*/front/image \(sensor_msgs/msg/Image, 3 messages\)"
                                       r".*/rear/image \(sensor_msgs/msg/CompressedImage, 5 messages\)"):
        read_sequence(two_topics)
    assert len(read_sequence(two_topics, topic="/rear/image")) == 5
    assert len(list(read_sequence(two_topics, topic="/front/image"))) == 3
    with pytest.raises(BagError, match=r"no topic '/side/image'; its image topics: /front/image"):
        read_sequence(two_topics, topic="/side/image")
    rc, _, err = run(capsys, "map", two_topics, "-o", two_topics.parent / "x.hctmap")
    assert_one_line_error(rc, err, "--topic", "/front/image", "3 messages", "/rear/image", "5 messages")


def test_bad_inputs_are_one_line_errors_and_leave_no_file(frames, tmp_path, capsys):
    cases = {}
    # a bag with no image topic
    p = tmp_path / "noimage.bag"
    _write_custom(p, {"/chatter": ("std_msgs/msg/String", _string_msgs(3))})
    cases["no image topic"] = ([p], ["no image topic", "/chatter (std_msgs/msg/String, 3 messages)"])
    # an unsupported encoding, refused by name
    p = tmp_path / "bayer.bag"
    write_bag(frames[:2], p, encoding="bayer_rggb8")
    cases["encoding"] = ([p], ["'bayer_rggb8' is not supported", "mono8"])
    # an odometry topic of the wrong type
    p = tmp_path / "odom.bag"
    write_bag(frames[:2], p)
    cases["odometry type"] = ([p, "--odom", "/camera/image_raw"], ["odometry topic /camera/image_raw is sensor_msgs/msg/Image",
                                                                   "nav_msgs/msg/Odometry"])
    cases["odometry missing"] = ([p, "--odom", "/odom"], ["no odometry topic '/odom'"])
    # a topic name that does not exist
    cases["topic"] = ([p, "--topic", "/nope"], ["no topic '/nope'", "/camera/image_raw"])
    # a topic of another type
    q = tmp_path / "mixed.bag"
    _write_custom(q, {"/chatter": ("std_msgs/msg/String", _string_msgs(2))})
    cases["not an image topic"] = ([q, "--topic", "/chatter"], ["topic /chatter is std_msgs/msg/String"])
    # empty bags: ROS 1 without messages, ROS 2 with a topic but no messages, an empty file
    p = tmp_path / "empty.bag"
    _write_custom(p, {})
    cases["empty ros1"] = ([p], ["empty ROS 1 bag"])
    p = tmp_path / "empty2"
    _write_custom(p, {"/camera/image_raw": ("sensor_msgs/msg/Image", [])}, ros1=False)
    cases["empty ros2 topic"] = ([p], ["has no messages"])
    p = tmp_path / "zero.bag"
    p.write_bytes(b"")
    cases["empty file"] = ([p], ["seems to be empty"])
    # a directory that is not a bag, and one that lost its metadata.yaml
    p = tmp_path / "notabag"
    p.mkdir()
    (p / "notes.txt").write_text("hello")
    cases["folder"] = ([p], ["no images found", "ROS 2 bag"])
    p = tmp_path / "nometa"
    write_bag(frames[:2], p, storage="sqlite3")
    (p / "metadata.yaml").unlink()
    cases["folder without metadata"] = ([p], ["nometa.db3 but no metadata.yaml"])
    # bag options on a source that is not a bag
    img = tmp_path / "img.png"
    cv2.imwrite(str(img), frames[0].image)
    cases["topic on an image"] = ([img, "--topic", "/x"], ["select topics of a ROS bag", "--topic"])

    out = tmp_path / "out"
    out.mkdir()
    for name, (argv, words) in cases.items():
        target = out / f"{name.replace(' ', '_')}.hctmap"
        rc, _, err = run(capsys, "map", *argv, "-o", target, "-q")
        assert_one_line_error(rc, err, *words)
        assert not target.exists(), name
    assert leftovers(out) == []


def _truncated(src: Path, dst: Path, frac: float) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * frac)])
    return dst


@pytest.mark.parametrize("storage", ["ros1", "mcap-file", "mcap"])
def test_truncated_bag_clear_error_no_map(bags, tmp_path, capsys, storage):
    src = bags[storage]
    if src.is_dir():
        dst = tmp_path / "cut"
        dst.mkdir()
        (dst / "metadata.yaml").write_text((src / "metadata.yaml").read_text().replace(src.name, "cut"))
        _truncated(src / f"{src.name}.mcap", dst / "cut.mcap", 0.6)
    else:
        dst = _truncated(src, tmp_path / f"cut{src.suffix}", 0.6)
    with pytest.raises(BagError, match="truncated or corrupt"):
        read_sequence(dst)
    out = tmp_path / "m.hctmap"
    rc, _, err = run(capsys, "map", dst, "-o", out)
    assert_one_line_error(rc, err, str(dst), "truncated or corrupt")
    assert not out.exists() and leftovers(tmp_path) == []


def test_garbage_bag(tmp_path, capsys):
    p = tmp_path / "junk.bag"
    p.write_bytes(os.urandom(4096))
    rc, _, err = run(capsys, "info", p)
    assert_one_line_error(rc, err, "cannot read this ROS 1 bag")


def test_undecodable_frame_is_skipped_and_counted(frames, tmp_path):
    from rosbags.typesys import Stores, get_typestore

    types = get_typestore(Stores.ROS1_NOETIC).types
    ok, png = cv2.imencode(".png", frames[0].image)

    def msg(i, data):
        header = types["std_msgs/msg/Header"](seq=i, stamp=types["builtin_interfaces/msg/Time"](sec=10 + i, nanosec=0),
                                              frame_id="cam")
        return types["sensor_msgs/msg/CompressedImage"](header=header, format="png", data=data)

    bad = np.frombuffer(b"\x89PNG not really", np.uint8)
    p = tmp_path / "bad.bag"
    _write_custom(p, {"/cam": ("sensor_msgs/msg/CompressedImage", [msg(0, png.reshape(-1)), msg(1, bad),
                                                                    msg(2, png.reshape(-1))])})
    seq = read_sequence(p)
    with pytest.warns(FrameSkippedWarning, match="frame 1 skipped"):
        got = list(seq)
    assert [f.index for f in got] == [0, 2] and [s[0] for s in seq.skipped] == [1]
    assert got[1].timestamp == 12.0


def test_missing_rosbags_names_the_extra(bags, monkeypatch, capsys):
    for name in list(sys.modules):
        if name == "rosbags" or name.startswith("rosbags."):
            monkeypatch.setitem(sys.modules, name, None)
    from hct._extras import MissingExtraError

    with pytest.raises(MissingExtraError, match=r"pip install 'hull-census\[ros\]'"):
        read_sequence(bags["ros1"])
    rc, _, err = run(capsys, "info", bags["ros1"])
    assert_one_line_error(rc, err, "hull-census[ros]")


# --------------------------------------------------------------------------- CLI

def test_info_bag_and_folder(bags, frames, tmp_path, capsys):
    rc, out, err = run(capsys, "info", bags["mcap"])
    assert rc == 0, err
    assert "ROS 2 bag (mcap), 24 messages, 2 topics" in out
    assert "/camera/image_raw" in out and "sensor_msgs/msg/Image  12 [image]" in out
    assert "nav_msgs/msg/Odometry  12 [odometry]" in out
    import json

    rc, out, _ = run(capsys, "info", bags["ros1"], "--json")
    doc = json.loads(out)
    assert doc["kind"] == "ROS 1 bag" and {t["name"]: t["count"] for t in doc["topics"]} == {
        "/camera/image_raw": 12, "/odom": 12}
    assert doc["start"] == pytest.approx(DEFAULT_T0 + 0.005, abs=1e-6)
    info = bag_info(bags["sqlite3"])
    assert info.duration == pytest.approx(frames[-1].timestamp - frames[0].timestamp, abs=1e-6)

    from hct.synth import write_sequence

    write_sequence(iter(frames[:5]), tmp_path / "seq")
    rc, out, err = run(capsys, "info", tmp_path / "seq", "--json")
    doc = json.loads(out)
    assert rc == 0 and doc["kind"] == "cold" and doc["frames"] == 5 and (doc["width"], doc["height"]) == (96, 72)
    assert doc["duration"] == pytest.approx(frames[4].timestamp - frames[0].timestamp, abs=1e-3)


def test_encode_reads_bags(bags, capsys):
    rc, out, err = run(capsys, "encode", bags["ros1"], "--detector", "orb")
    assert rc == 0, err
    lines = out.splitlines()
    assert len(lines) == 12 and lines[3].startswith(f"{bags['ros1']}#3\t")


@pytest.fixture(scope="module")
def e2e_bags(plan, tmp_path_factory):
    root = tmp_path_factory.mktemp("e2e")
    write_bag(render_tour(plan, Tour.mapping(plan, frames=40), size=(192, 144), lighting=Lighting.day(), seed=1),
              root / "run.bag", odometry="/odom")
    write_bag(render_tour(plan, Tour.second(plan, frames=20), size=(192, 144), lighting=Lighting.night(), seed=2),
              root / "test.mcap", storage="mcap-file", compressed="jpeg", odometry="/odom",
              odometry_type="geometry_msgs/msg/PoseStamped")
    return root


def test_end_to_end_map_then_localize(e2e_bags, capsys):
    root = e2e_bags
    # ORB keeps the test fast; the detector does not matter to the reading.
    rc, _, err = run(capsys, "map", root / "run.bag", "--odom", "/odom", "-o", root / "run.hctmap", "-q",
                     "--detector", "orb")
    assert rc == 0, err
    m = Map.load(root / "run.hctmap")
    assert len(m) >= 2 and m.frames_read == 40
    assert all(f.pose is not None for f in m.frames) and all(n.pose is not None for n in m.nodes)
    assert m.frames[0].timestamp == pytest.approx(DEFAULT_T0, abs=1e-6)
    rc, _, err = run(capsys, "localize", root / "run.hctmap", root / "test.mcap", "--odom", "/odom",
                     "-o", root / "test.csv", "-q")
    assert rc == 0, err
    from hct.cli.results import read_results

    recs = read_results(root / "test.csv")
    assert len(recs) == 20 and all(r["pose"] is not None for r in recs)
    assert {r["node"] for r in recs} <= set(range(len(m)))
    # The poses are what 'hct plot' draws in metres (as for COLD; tested in test_cli).

