"""Hostile inputs, round 2 (issue 19): each test is one of the issue's reproducers, made
self-contained, plus the classes behind them. Rules: docs/reliability.md."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

import hct
from cli_run import run
from sigint import feel_ctrl_c

rosbags = pytest.importorskip("rosbags")

from rosbags.typesys import Stores, get_typestore  # noqa: E402

ROS1 = get_typestore(Stores.ROS1_NOETIC)
ROS2 = get_typestore(Stores.ROS2_HUMBLE)


def header(T, i, sec, ros1=True):
    stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=0)
    kw = {"seq": i} if ros1 else {}
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id="c", **kw)


def image_msg(T, i, sec, img, *, ros1=True, step=None):
    h, w = img.shape[:2]
    return T["sensor_msgs/msg/Image"](
        header=header(T, i, sec, ros1), height=h, width=w, encoding="bgr8" if img.ndim == 3 else "mono8",
        is_bigendian=0, step=img.strides[0] if step is None else step, data=img.reshape(-1))


def noise(h=72, w=96, seed=0):
    return np.random.default_rng(seed).integers(0, 255, (h, w, 3), np.uint8)


def odometry_msg(T, i, x, yaw):
    q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    p = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.0), orientation=q)
    z = np.zeros(36)
    v = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    tw = T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](linear=v, angular=v), covariance=z)
    return T["nav_msgs/msg/Odometry"](header=header(T, i, 10 + i), child_frame_id="b",
                                      pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=p, covariance=z), twist=tw)


# --------------------------------------------------------------------------- D3, D4: bag messages


def test_a_huge_step_is_not_padded_to(tmp_path):
    from rosbags.rosbag1 import Writer

    T = ROS1.types
    path = tmp_path / "step.bag"
    m = T["sensor_msgs/msg/Image"](header=header(T, 0, 1), height=1, width=1, encoding="mono8",
                                   is_bigendian=0, step=2**32 - 1, data=np.array([7], np.uint8))
    two = T["sensor_msgs/msg/Image"](header=header(T, 1, 2), height=2, width=3, encoding="mono8",
                                     is_bigendian=0, step=5, data=np.arange(8, dtype=np.uint8))  # last row unpadded
    with Writer(path) as w:
        c = w.add_connection("/cam", "sensor_msgs/msg/Image", typestore=ROS1)
        w.write(c, 10**9, ROS1.serialize_ros1(m, "sensor_msgs/msg/Image"))
        w.write(c, 2 * 10**9, ROS1.serialize_ros1(two, "sensor_msgs/msg/Image"))
    frames = list(hct.read_sequence(path, grayscale=True))
    assert frames[0].image.tolist() == [[7]]                       # one byte, no 4 GB row
    assert frames[1].image.tolist() == [[0, 1, 2], [5, 6, 7]]     # strided rows, last one short


def test_one_nan_yaw_stays_in_its_own_frame(tmp_path):
    from rosbags.rosbag1 import Writer

    T = ROS1.types
    path = tmp_path / "nanyaw.bag"
    with Writer(path) as w:
        ci = w.add_connection("/cam", "sensor_msgs/msg/Image", typestore=ROS1)
        co = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ROS1)
        for i in range(8):
            w.write(ci, (10 + i) * 10**9, ROS1.serialize_ros1(image_msg(T, i, 10 + i, noise()), "sensor_msgs/msg/Image"))
            yaw = float("nan") if i == 2 else 0.1 * i
            w.write(co, (10 + i) * 10**9, ROS1.serialize_ros1(odometry_msg(T, i, float(i), yaw), "nav_msgs/msg/Odometry"))
    poses = [f.pose for f in hct.read_sequence(path, odometry="/odom")]
    assert math.isnan(poses[2][2])
    for i in (0, 1, 3, 4, 5, 6, 7):
        assert poses[i][2] == pytest.approx(0.1 * i)


def test_pose_track_unwraps_around_non_finite_yaws():
    from hct.io.ros import PoseTrack

    track = PoseTrack([0, 1, 2, 3], [(0, 0, 3.0), (0, 0, float("nan")), (0, 0, -3.0), (0, 0, float("inf"))])
    assert abs(track.at(2.0)[2] + 3.0) < 1e-9
    assert track.yaw[2] == pytest.approx(2 * math.pi - 3.0)      # unwrapped past the NaN
    assert math.isnan(track.at(1.0)[2])


# --------------------------------------------------------------------------- D1, D6, D11: hct.Index


def test_from_packed_reserves_only_what_the_bytes_can_hold():
    # One valid 16384-bit code and a million empty offsets after it once reserved
    # 2 KB per offset before decoding the second code; under a 2 GB address-space
    # limit that is an abort. Now the decoding error comes first.
    child = (
        "import resource, numpy as np, hct\n"
        "resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))\n"
        "img = np.random.default_rng(0).integers(0, 255, (17, 1024), np.uint8)\n"
        "b = bytes(hct.encode_image(img, kind='grid', cols=1024, rows=17, stat='mean', planes=[(1, 0)]))\n"
        "off = np.full(1_000_001, len(b), np.int64); off[0] = 0\n"
        "try:\n"
        "    hct.Index.from_packed(np.frombuffer(b, np.uint8), off)\n"
        "except hct.CodeDecodeError as e:\n"
        "    print('refused:', e)\n"
    )
    r = _python(child)
    assert r.returncode == 0, r.stderr
    assert "refused: code 1 of the packed buffer" in r.stdout


def test_from_packed_still_reads_many_census_codes():
    rng = np.random.default_rng(1)
    codes = [hct.encode_image(rng.integers(0, 255, (24, 32), np.uint8), kind="grid", cols=8, rows=6)
             for _ in range(5)]
    data = np.frombuffer(b"".join(map(bytes, codes)), np.uint8)
    off = np.cumsum([0] + [len(bytes(c)) for c in codes]).astype(np.int64)
    ix = hct.Index.from_packed(data, off)
    assert len(ix) == 5 and ix.kind == "grid" and [ix[i] for i in range(5)] == codes


@pytest.mark.parametrize("k", [2**63, 2**64, 10**40])
def test_any_k_beyond_int64_returns_every_code(k):
    c = hct.encode_image(np.zeros((8, 8), np.uint8), kind="grid", cols=4, rows=4)
    ix = hct.Index([c, c])
    ids, d = ix.search(c, k=k)
    assert ids.tolist() == [0, 1]
    ids, d = ix.search_batch([c], k=np.uint64(2**63))
    assert ids.shape == (1, 2)


@pytest.mark.parametrize("k", [-1, -2**63 - 1, -10**40])
def test_negative_k_of_any_size_is_a_value_error(k):
    c = hct.Code.from_bits(["0011"])
    with pytest.raises(ValueError, match="k must be at least 0"):
        hct.Index([c]).search(c, k=k)


def test_cli_search_takes_k_beyond_int64(tmp_path, capsys):
    import cv2

    src = tmp_path / "src"
    src.mkdir()
    rng = np.random.default_rng(0)
    for i in range(3):
        cv2.imwrite(str(src / f"f{i}.png"), rng.integers(0, 255, (60, 80, 3), np.uint8))
    assert run(capsys, "archive", src, "-o", tmp_path / "a", "--code", "grid", "-q")[0] == 0
    rc, out, err = run(capsys, "search", tmp_path / "a", src / "f1.png", "-k", 2**63)
    assert rc == 0, err
    assert [ln.split()[0] for ln in out.splitlines()[2:]] == ["1", "2", "3"]   # every frame


def _busy_index(rounds: int = 4):
    """An index, a long batch search on it, and an add queued behind that search."""
    import threading
    import time

    rng = np.random.default_rng(0)
    ring = hct.RingMask(center=(80.0, 60.0), inner=15.0, outer=55.0)
    codes = [hct.encode_image(rng.integers(0, 255, (120, 160, 3), np.uint8), kind="polar", mask=ring)
             for _ in range(20)]
    data = np.frombuffer(b"".join(map(bytes, codes)) * 20000, np.uint8)
    size = len(bytes(codes[0]))
    ix = hct.Index.from_packed(data, np.arange(0, len(data) + 1, size, dtype=np.int64))
    # Size the batch from a timed one, so it lasts about 3 s on an idle or a loaded machine.
    t = time.perf_counter()
    ix.search_batch(codes, 5)
    rounds = max(rounds, int(3.0 / max(time.perf_counter() - t, 1e-3)))
    search = threading.Thread(target=lambda: ix.search_batch(codes * rounds, 5))
    add = threading.Thread(target=lambda: (time.sleep(0.2), ix.add(codes[0])))
    search.start()
    add.start()
    time.sleep(0.4)
    return ix, search, add


def test_len_and_kind_do_not_wait_for_a_queued_writer():
    import time

    ix, search, add = _busy_index()
    busy = search.is_alive()
    t = time.perf_counter()
    n, kind = len(ix), ix.kind
    took = time.perf_counter() - t
    search.join()
    add.join()
    assert busy, "the search ended too soon to test anything"
    assert took < 0.5 and n == 400000 and kind == "polar"     # it waited seconds before
    assert len(ix) == 400001


def test_getitem_waits_without_the_gil_and_lets_ctrl_c_through():
    # In a child process: a SIGINT that came after the wait ended would hit pytest itself.
    import os
    import signal
    import subprocess
    import sys
    import time

    child = (
        "import sys, threading, time, numpy as np\n"
        f"sys.path.insert(0, {os.path.dirname(os.path.abspath(__file__))!r})\n"
        "from test_hostile2 import _busy_index\n"
        "ix, search, add = _busy_index(rounds=12)\n"
        "ticks = []\n"
        "threading.Thread(target=lambda: [ticks.append(time.perf_counter()) or time.sleep(0.01) for _ in range(40)],"
        " daemon=True).start()\n"
        "print('busy' if search.is_alive() else 'idle', flush=True)\n"
        "t = time.perf_counter()\n"
        "try:\n"
        "    ix[0]\n"
        "    print('returned', flush=True)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', time.perf_counter() - t, max(np.diff(ticks)), flush=True)\n"
        "import os; os._exit(0)  # not waiting for the search to end\n"
    )
    p = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, text=True, preexec_fn=feel_ctrl_c)
    state = p.stdout.readline().strip()
    time.sleep(0.3)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    assert state == "busy", "the search ended too soon to test anything"
    assert out.startswith("interrupted"), out     # "returned": the wait ignored Ctrl-C until the search ended
    word, took, gap = out.split()
    assert word == "interrupted" and float(took) < 2.0, out     # the search alone takes seconds
    assert float(gap) < 0.5        # another Python thread kept running (it stalled 3-5 s before)


def _python(code: str):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


# --------------------------------------------------------------------------- D7: FIFOs as inputs


def _fifo(path):
    import os

    os.mkfifo(path)
    return path


@pytest.mark.parametrize("name", ["x.mp4", "x.db3", "x.jpg", "x.bag", "x.mcap"])
@pytest.mark.parametrize("verb", ["map", "info"])
def test_a_fifo_input_is_refused_at_once(tmp_path, capsys, name, verb):
    fifo = _fifo(tmp_path / name)
    argv = [verb, fifo] + (["-o", tmp_path / "o.hctmap", "-q"] if verb == "map" else [])
    rc, out, err = run(capsys, *argv)      # would block forever on open
    assert rc == 2, err
    assert "named pipe" in err and len(err.strip().splitlines()) == 1


def test_a_fifo_in_a_path_list_or_a_bag_folder_is_refused(tmp_path):
    import cv2

    import hct.io.ros  # a lazy submodule: imported here, not by whichever test ran before

    img = tmp_path / "a.png"
    cv2.imwrite(str(img), noise())
    with pytest.raises(ValueError, match="named pipe"):
        hct.read_sequence([img, _fifo(tmp_path / "b.png")])
    bag = tmp_path / "bag"
    bag.mkdir()
    _fifo(bag / "metadata.yaml")
    with pytest.raises(hct.io.ros.BagError, match="named pipe"):
        hct.read_sequence(bag)


def test_a_fifo_swapped_in_for_a_listed_image_is_skipped_not_waited_on(tmp_path):
    import os

    import cv2

    paths = [tmp_path / f"f{i}.png" for i in range(3)]
    for p in paths:
        cv2.imwrite(str(p), noise())
    seq = hct.read_sequence(paths)
    os.unlink(paths[1])
    _fifo(paths[1])
    with pytest.warns(hct.io.FrameSkippedWarning, match="named pipe"):
        frames = list(seq)
    assert [f.index for f in frames] == [0, 2] and len(seq.skipped) == 1


def test_a_fifo_named_like_a_partition_is_refused_by_name(tmp_path, capsys):
    import cv2

    src = tmp_path / "src"
    src.mkdir()
    for i in range(3):
        cv2.imwrite(str(src / f"f{i}.png"), noise(seed=i))
    out = tmp_path / "a"
    assert run(capsys, "archive", src, "-o", out, "--code", "grid", "-q")[0] == 0
    part = next(out.glob("*.parquet"))
    part.unlink()
    _fifo(part)
    for argv in (["archive", src, "-o", out, "--code", "grid", "-q"], ["search", out, src / "f0.png"]):
        rc, _, err = run(capsys, *argv)
        assert rc == 2 and part.name in err and "pipe" in err, err


# --------------------------------------------------------------------------- D8: XML and JSON text


def _map_with_label(label, pose=(0.0, 0.0, 0.0)):
    rng = np.random.default_rng(0)
    frames = [hct.Frame(i, rng.integers(0, 255, (60, 80, 3), np.uint8), None, float(i), pose, label)
              for i in range(3)]
    return hct.build_map(frames, code="grid")


@pytest.mark.parametrize("label", ["CR\x01A", "a\x00b", "esc\x1b", "x\ufffe", "lone\udcff"])
def test_graphml_refuses_text_xml_cannot_hold(tmp_path, label):
    from hct.graph import export

    m = _map_with_label(label)
    with pytest.raises(ValueError, match="XML cannot hold"):
        export(m, tmp_path / "m.graphml")
    assert not (tmp_path / "m.graphml").exists()
    # JSON can carry every str: it reads back to the same label.
    import json

    export(m, tmp_path / "m.json")
    doc = json.loads((tmp_path / "m.json").read_bytes())
    assert {n["label"] for n in doc["nodes"]} == {label}


def test_graphml_with_unusual_but_valid_text_reads_back(tmp_path):
    nx = pytest.importorskip("networkx")
    from hct.graph import export

    export(_map_with_label("Küche <&> \"tab\t\""), tmp_path / "m.graphml")
    g = nx.read_graphml(tmp_path / "m.graphml")
    assert {d["label"] for _, d in g.nodes(data=True)} == {"Küche <&> \"tab\t\""}


def test_json_export_writes_null_for_non_finite_poses(tmp_path):
    import json

    from hct.graph import export

    export(_map_with_label("a", pose=(float("nan"), float("inf"), 0.0)), tmp_path / "m.json")
    text = (tmp_path / "m.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    node = json.loads(text)["nodes"][0]
    assert node["x"] is None and node["y"] is None and node["yaw"] == 0.0


def test_cold_label_with_a_control_character_is_refused_by_the_reader(tmp_path):
    import cv2

    (tmp_path / "omni_cam").mkdir()
    (tmp_path / "localization").mkdir()
    name = "t1152886489.000000_x0.100000_y0.000000_a0.000000.jpeg"
    cv2.imwrite(str(tmp_path / "omni_cam" / name), noise())
    (tmp_path / "localization" / "places.lst").write_bytes(f"{name} CR\x01A\n".encode())
    with pytest.raises(ValueError, match="line 1: label .* control character"):
        hct.read_sequence(tmp_path)


# --------------------------------------------------------------------------- D5, D9: archives


def _frames_folder(folder, n=4, size=(60, 80)):
    import cv2

    folder.mkdir()
    for i in range(n):
        cv2.imwrite(str(folder / f"f{i}.png"), noise(*size, seed=i))
    return folder


def _archive_worker(src, out, code, go, q):
    go.wait()
    import hct.dask

    try:
        hct.dask.encode_archive([src], out, settings=hct.Settings(code=code), partition_frames=1, progress=False)
        q.put((code, "ok"))
    except Exception as exc:
        q.put((code, type(exc).__name__))


def test_two_runs_with_other_settings_into_one_new_folder_one_is_refused(tmp_path):
    import multiprocessing as mp

    import pyarrow.parquet as pq

    pytest.importorskip("hct.dask")
    src = _frames_folder(tmp_path / "src", n=6)
    ctx = mp.get_context("fork")
    for attempt in range(3):
        out, q, go = tmp_path / f"race{attempt}", ctx.Queue(), ctx.Event()
        ps = [ctx.Process(target=_archive_worker, args=(src, out, code, go, q)) for code in ("grid", "panorama")]
        for p in ps:
            p.start()
        go.set()
        for p in ps:
            p.join(60)
        res = dict(q.get(timeout=5) for _ in ps)
        assert sorted(res.values()) == ["ArchiveMismatchError", "ok"], res
        kinds = {hct.Code.from_bytes(pq.read_table(f, columns=["code"]).column(0)[0].as_py()).kind
                 for f in out.glob("*.parquet")}
        assert kinds == {next(c for c, r in res.items() if r == "ok")}


def test_create_atomic_lets_exactly_one_creator_win(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    from hct._atomic import create_atomic

    target = tmp_path / "m.json"

    def create(i):
        try:
            create_atomic(target, f"writer {i}".encode() * 1000)
            return i
        except FileExistsError:
            return None

    with ThreadPoolExecutor(8) as ex:
        winners = [w for w in ex.map(create, range(16)) if w is not None]
    assert len(winners) == 1
    assert target.read_bytes() == f"writer {winners[0]}".encode() * 1000
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]      # no temporaries left


def test_archive_of_a_folder_with_a_non_utf8_name(tmp_path, capsys):
    import os

    pytest.importorskip("hct.dask")
    src = _frames_folder(tmp_path / "src", n=3)
    os.rename(os.fsencode(src / "f0.png"), os.fsencode(src) + b"/g\xff0.png")
    rc, _, err = run(capsys, "archive", src, "-o", tmp_path / "a", "--code", "grid", "-q")
    assert rc == 0, err
    import hct.dask

    paths = hct.dask.read_archive(tmp_path / "a", ["path"]).column(0).to_pylist()
    assert len(paths) == 3 and paths[2].endswith("/g\\xff0.png")     # the byte, escaped


def test_a_failed_first_run_leaves_no_manifest_and_a_corrected_run_is_accepted(tmp_path):
    pytest.importorskip("hct.dask")
    import hct.dask

    src = _frames_folder(tmp_path / "src", n=3, size=(240, 320))
    out = tmp_path / "a"
    bad = hct.Settings(code="polar", mask=hct.RingMask(center=(500.0, 500.0), inner=10.0, outer=40.0))
    with pytest.raises(ValueError):
        hct.dask.encode_archive([src], out, settings=bad, progress=False)
    assert not out.exists()                 # the run made the folder; nothing of it is left
    out.mkdir()
    with pytest.raises(ValueError):
        hct.dask.encode_archive([src], out, settings=bad, progress=False)
    assert sorted(p.name for p in out.iterdir()) == []      # the folder was there: it stays, empty
    good = hct.Settings(code="polar", mask=hct.RingMask(center=(160.0, 120.0), inner=30.0, outer=110.0))
    s = hct.dask.encode_archive([src], out, settings=good, progress=False)
    assert s.frames == 3


def test_a_manifest_without_partitions_binds_nothing(tmp_path):
    pytest.importorskip("hct.dask")
    import hct.dask
    from hct.dask.manifest import MANIFEST

    src = _frames_folder(tmp_path / "src", n=3)
    out = tmp_path / "a"
    hct.dask.encode_archive([src], out, settings=hct.Settings(code="grid"), progress=False)
    for p in out.glob("*.parquet"):
        p.unlink()                          # as a run of an older hct that failed early left it
    s = hct.dask.encode_archive([src], out, settings=hct.Settings(code="panorama"), progress=False)
    assert s.frames == 3 and hct.dask.load_manifest(out).settings.code == "panorama"
    # With a partition written, the manifest binds: other settings are refused.
    with pytest.raises(hct.dask.ArchiveMismatchError):
        hct.dask.encode_archive([src], out, settings=hct.Settings(code="grid"), progress=False)
    assert (out / MANIFEST).exists()


# --------------------------------------------------------------------------- D2, D10: damaged bags


def _mcap_bag(folder, n=30):
    from rosbags.rosbag2 import StoragePlugin, Writer

    T = ROS2.types
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/cam", "sensor_msgs/msg/Image", typestore=ROS2)
        for i in range(n):
            msg = image_msg(T, i, 10 + i, noise(24, 32, seed=i), ros1=False)
            w.write(c, (10 + i) * 10**9, ROS2.serialize_cdr(msg, "sensor_msgs/msg/Image"))
    return folder


def _shorten_message_record(data: bytearray, which: int) -> None:
    """Shorten the length field of message record `which` of the first chunk by one."""
    import struct

    pos = 8
    while data[pos] != 0x06:                                  # the chunk record
        pos += 9 + struct.unpack("<Q", data[pos + 1:pos + 9])[0]
    q = pos + 41 + struct.unpack("<I", data[pos + 37:pos + 41])[0] + 8
    seen = 0
    while True:
        op, ln = data[q], struct.unpack("<Q", data[q + 1:q + 9])[0]
        if op == 0x05:
            seen += 1
            if seen == which:
                data[q + 1:q + 9] = struct.pack("<Q", ln - 1)
                return
        q += 9 + ln


def test_a_damaged_mcap_chunk_loses_no_frame_silently(tmp_path):
    import warnings

    bag = _mcap_bag(tmp_path / "bag")
    data = bytearray(next(bag.glob("*.mcap")).read_bytes())
    _shorten_message_record(data, 8)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    seq = hct.read_sequence(bad)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = list(seq)
    assert len(got) + len(seq.skipped) == len(seq) == 30
    assert len(got) < 30
    lost = [str(w.message) for w in caught if "message lost" in str(w.message)]
    assert lost and "promises 30 messages" in lost[0]
    # Every frame number from the damage on is named.
    assert sorted(s[0] for s in seq.skipped) == list(range(len(got), 30))


def test_lost_messages_in_a_time_range_fail_the_read(tmp_path):
    bag = _mcap_bag(tmp_path / "bag")
    data = bytearray(next(bag.glob("*.mcap")).read_bytes())
    _shorten_message_record(data, 8)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(hct.io.ros.BagError, match="message lost"):
            list(hct.read_sequence(bad, t_start=0.0))


def test_a_stride_and_stop_count_only_the_lost_frames_selected(tmp_path):
    import warnings

    bag = _mcap_bag(tmp_path / "bag")
    data = bytearray(next(bag.glob("*.mcap")).read_bytes())
    _shorten_message_record(data, 8)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    seq = hct.read_sequence(bad, stride=3, stop=20)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = list(seq)
    assert len(got) + len(seq.skipped) == len(seq) == 7
    assert all(s[0] % 3 == 0 and s[0] < 20 for s in seq.skipped)


@pytest.mark.parametrize("field, value", [("name: /cam", "name: 5"), ("name: /cam", "name: [x]"),
                                          ("type: sensor_msgs/msg/Image", "type: [x]")])
def test_metadata_yaml_with_a_non_string_topic_is_refused(tmp_path, capsys, field, value):
    bag = _mcap_bag(tmp_path / "bag", n=3)
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    assert field in text
    meta.write_text(text.replace(field, value))
    rc, _, err = run(capsys, "info", bag)
    assert rc == 2 and "is not a non-empty string" in err, err
    rc, _, err = run(capsys, "map", bag, "-o", tmp_path / "m.hctmap", "--code", "grid", "-q")
    assert rc == 2 and "is not a non-empty string" in err, err


# --------------------------------------------------------------------------- D12: a frame too small


def test_one_frame_too_small_for_the_cells_is_skipped_and_named(tmp_path, capsys):
    import cv2

    src = tmp_path / "run"
    src.mkdir()
    for i in range(8):
        img = noise(seed=i) if i != 5 else np.zeros((4, 4, 3), np.uint8)
        cv2.imwrite(str(src / f"f{i:02d}.png"), img)
    rc, out, err = run(capsys, "map", src, "-o", tmp_path / "m.hctmap", "--code", "grid")
    assert rc == 0, err
    assert "f05.png" in err and "covers no pixel" in err
    m = hct.Map.load(tmp_path / "m.hctmap")
    assert m.frames_skipped == 1 and m.frames_read == 7


def test_settings_errors_of_census_codes_still_fail_at_once():
    with pytest.raises(ValueError):
        list(hct.encode_frames([noise()], hct.Settings(code="grid", code_options={"cols": 0})))


def test_when_no_frame_fits_the_cells_the_run_fails():
    ring = hct.RingMask(center=(500.0, 500.0), inner=10.0, outer=40.0)
    with pytest.warns(hct.io.FrameSkippedWarning), pytest.raises(ValueError, match="covers no pixel"):
        list(hct.encode_frames([noise(), noise(seed=1)], hct.Settings(code="polar", mask=ring)))


# --------------------------------------------------------------------------- strict JSON


def test_map_json_is_strict_json_and_reloads(tmp_path):
    import json

    m = _map_with_label("a", pose=(float("nan"), float("inf"), 0.5))
    text = hct.mapfile.to_json(m)

    def refuse(token):
        raise ValueError(f"non-strict token {token}")

    doc = json.loads(text, parse_constant=refuse)
    assert doc["nodes"][0]["pose"] == [None, None, 0.5]
    back = hct.mapfile.from_json(text, cls=hct.Map)
    x, y, yaw = back.nodes[0].pose
    assert math.isnan(x) and math.isnan(y) and yaw == 0.5


def test_strict_dumps_nests():
    from hct._json import dumps

    assert dumps({"a": (1.0, [float("-inf")]), "b": float("nan"), "c": 2}) == '{"a": [1.0, [null]], "b": null, "c": 2}'


# --------------------------------------------------------------------------- tampered archives


@pytest.fixture()
def archive(tmp_path):
    pytest.importorskip("hct.dask")
    import hct.dask

    src = _frames_folder(tmp_path / "src", n=4)
    out = tmp_path / "a"
    hct.dask.encode_archive([src], out, settings=hct.Settings(code="grid"), partition_frames=2, progress=False)
    return out, src


def _query(src):
    return hct.encode_image(str(src / "f0.png"), kind="grid")


def _edit_manifest(out, change):
    import json

    from hct.dask.manifest import MANIFEST

    doc = json.loads((out / MANIFEST).read_text())
    change(doc)
    (out / MANIFEST).write_text(json.dumps(doc))


@pytest.mark.parametrize("change, words", [
    (lambda d: d["partitions"].clear(), "no partitions"),
    (lambda d: d["partitions"].append(d["partitions"][0]), "listed 2 times"),
    (lambda d: d["partitions"].reverse(), "not in archive order"),
    (lambda d: d["partitions"][0].update(path="/elsewhere"), "not that source"),
    (lambda d: d.update(partition_frames=0), "not positive"),
])
def test_a_tampered_manifest_is_refused(archive, change, words):
    import hct.dask

    out, src = archive
    _edit_manifest(out, change)
    with pytest.raises(hct.dask.ArchiveError, match=words):
        hct.dask.search(out, [_query(src)], 2)


def _rewrite_partition(path, table, metadata=None):
    import pyarrow.parquet as pq

    if metadata is not None:
        table = table.replace_schema_metadata(metadata)
    pq.write_table(table, path)


def test_a_partition_with_duplicated_rows_is_refused_naming_it(archive):
    import pyarrow as pa
    import pyarrow.parquet as pq

    import hct.dask

    out, src = archive
    part = sorted(out.glob("*.parquet"))[0]
    t = pq.read_table(part)
    _rewrite_partition(part, pa.concat_tables([t] * 4), t.schema.metadata)
    for call in (lambda: hct.dask.search(out, [_query(src)], 2), lambda: hct.dask.read_archive(out),
                 lambda: hct.dask.encode_archive([src], out, settings=hct.Settings(code="grid"),
                                                 partition_frames=2, progress=False)):
        with pytest.raises(hct.dask.ArchiveError, match=f"{part.name}: 8 rows, more than"):
            call()


def test_a_negative_skipped_count_is_refused(archive):
    import pyarrow.parquet as pq

    import hct.dask

    out, src = archive
    part = sorted(out.glob("*.parquet"))[0]
    _rewrite_partition(part, pq.read_table(part), {b"hct.skipped": b"-5"})
    with pytest.raises(hct.dask.ArchiveError, match="bad hct.skipped"):
        hct.dask.encode_archive([src], out, settings=hct.Settings(code="grid"), partition_frames=2, progress=False)


def test_a_partition_of_other_parameters_is_named(archive):
    import pyarrow as pa
    import pyarrow.parquet as pq

    import hct.dask

    out, src = archive
    part = sorted(out.glob("*.parquet"))[1]
    t = pq.read_table(part)
    other = [bytes(hct.encode_image(str(src / "f0.png"), kind="grid", cols=8, rows=4))] * t.num_rows
    _rewrite_partition(part, t.set_column(0, "code", pa.array(other, pa.binary())), t.schema.metadata)
    for call in (lambda: hct.dask.search(out, [_query(src)], 2), lambda: hct.dask.archive_index(out)):
        with pytest.raises(hct.dask.ArchiveError, match=part.name):
            call()


# --------------------------------------------------------------------------- frame pixels, layouts


def _jpeg_claiming(width, height):
    import struct

    import cv2

    ok, buf = cv2.imencode(".jpg", noise(8, 8))
    data = bytearray(buf.tobytes())
    pos = 2
    while data[pos + 1] not in (0xC0, 0xC2):
        pos += 2 + struct.unpack(">H", data[pos + 2:pos + 4])[0]
    data[pos + 5:pos + 9] = struct.pack(">HH", height, width)
    return bytes(data)


def test_a_jpeg_claiming_too_many_pixels_is_refused_from_its_header(tmp_path):
    import time

    from hct.io.header import header_size

    data = _jpeg_claiming(20000, 20000)
    assert header_size(data) == (20000, 20000)
    path = tmp_path / "big.jpg"
    path.write_bytes(data)
    t = time.perf_counter()
    with pytest.raises(ValueError, match="MAX_FRAME_PIXELS"):
        hct.encode_image(str(path), kind="grid")
    seq = hct.read_sequence([path, path])
    with pytest.warns(hct.io.FrameSkippedWarning, match="20000x20000 pixels, more than the limit"):
        assert list(seq) == []
    assert time.perf_counter() - t < 1.0 and len(seq.skipped) == 2


def test_header_sizes_of_png_and_bmp():
    import cv2

    from hct.io.header import header_size

    img = noise(7, 11)
    for ext in (".png", ".bmp", ".jpg"):
        assert header_size(cv2.imencode(ext, img)[1].tobytes()) == (11, 7)
    assert header_size(b"GIF89a") is None and header_size(b"\xff\xd8\xff") is None


def test_an_image_array_over_the_pixel_limit_is_refused_without_decoding():
    from hct.limits import MAX_FRAME_PIXELS

    big = np.lib.stride_tricks.as_strided(np.zeros(1, np.uint8), shape=(MAX_FRAME_PIXELS // 1000 + 1, 1000),
                                          strides=(0, 0))
    with pytest.raises(ValueError, match="MAX_FRAME_PIXELS"):
        hct.encode_image(big, kind="grid")


def test_the_bit_limit_is_checked_before_a_layout_is_built():
    import time

    from hct.codes import census

    img = np.zeros((4000, 4000), np.uint8)
    before = len(census._layouts._items)
    t = time.perf_counter()
    with pytest.raises(ValueError, match="16384"):
        hct.encode_image(img, kind="grid", cols=1024, rows=1024)
    assert time.perf_counter() - t < 0.5                 # building that layout takes seconds
    assert len(census._layouts._items) == before        # and nothing was cached


def test_a_failed_layout_is_not_cached():
    from hct.codes import census

    before = len(census._layouts._items)
    ring = hct.RingMask(center=(500.0, 500.0), inner=10.0, outer=40.0)
    for _ in range(3):
        with pytest.raises(ValueError, match="covers no pixel"):
            hct.encode_image(noise(), kind="polar", mask=ring)
    assert len(census._layouts._items) == before


def test_ctrl_c_interrupts_building_a_large_ring_layout():
    import signal
    import subprocess
    import sys
    import time

    code = ("from hct import _core\nprint('go', flush=True)\n"
            "_core.polar_layout(11000, 11000, (5500.0, 5500.0), 500.0, 5400.0, 4, 64)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=feel_ctrl_c)
    assert proc.stdout.readline().strip() == b"go"
    time.sleep(0.5)
    t = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert time.perf_counter() - t < 1.5 and b"KeyboardInterrupt" in err


# --------------------------------------------------------------------------- small API holes


def test_big_endian_uint16_images_encode_as_native_ones():
    img = np.random.default_rng(0).integers(0, 65535, (60, 80), np.uint16)
    assert hct.encode_image(img.astype(">u2"), kind="grid") == hct.encode_image(img, kind="grid")


@pytest.mark.parametrize("options", [{"rows": (10**400, 1)}, {"rows": "01"}, {"rows": (0.1, float("inf"))}])
def test_bad_panorama_rows_are_value_errors(options):
    with pytest.raises(ValueError, match="rows"):
        hct.encode_image(noise(64, 256), kind="panorama", **options)


@pytest.mark.parametrize("field", [(0, 0, float("inf"), 60), (0, 0, 10**400, 60), "0080", (0, 0, 40.5, 60)])
def test_bad_grid_fields_are_value_errors(field):
    from hct.codes import grid

    with pytest.raises(ValueError, match="field"):
        grid.encode(noise(60, 80), field=field)


def test_a_whole_float_field_is_accepted():
    from hct.codes import grid

    img = noise(60, 80)
    assert grid.encode(img, field=(0, 0, 80.0, 60)) == hct.encode_image(img, kind="grid")


def test_planes_from_an_iterator_are_validated():
    with pytest.raises(ValueError, match="planes"):
        hct.encode_image(noise(60, 80), kind="grid", planes=iter([(0.7, 1)]))
    c = hct.encode_image(noise(60, 80), kind="grid", planes=iter([(1, 0)]))
    assert c == hct.encode_image(noise(60, 80), kind="grid", planes=[(1, 0)])


def test_encode_image_of_a_folder_or_a_fifo_says_what_it_is(tmp_path):
    with pytest.raises(ValueError, match="is a folder, not an image file"):
        hct.encode_image(str(tmp_path), kind="grid")
    with pytest.raises(ValueError, match="named pipe"):
        hct.encode_image(str(_fifo(tmp_path / "x.png")), kind="grid")
    with pytest.raises(FileNotFoundError):
        hct.encode_image(str(tmp_path / "none.png"), kind="grid")


def _corrupt_jpeg(path):
    import cv2

    data = bytearray(cv2.imencode(".jpg", noise(32, 32))[1].tobytes())
    i = data.find(b"\xff\xda")
    data[i:i] = b"\x00\x11\x22"  # libjpeg: "Corrupt JPEG data: 3 extraneous bytes before marker 0xda"
    path.write_bytes(bytes(data))
    return path


def test_libjpeg_warnings_do_not_reach_stderr(tmp_path, capfd):
    import cv2

    path = _corrupt_jpeg(tmp_path / "c.jpg")
    cv2.imdecode(np.frombuffer(path.read_bytes(), np.uint8), 1)
    assert "Corrupt JPEG data" in capfd.readouterr().err     # what OpenCV alone prints
    frames = list(hct.read_sequence([path]))
    hct.encode_image(str(path), kind="grid")
    print("python stderr still works", file=__import__("sys").stderr)
    err = capfd.readouterr().err
    assert len(frames) == 1 and "Corrupt JPEG" not in err and "python stderr still works" in err


def test_the_panorama_structure_statistic_needs_no_per_pixel_buffer():
    # It held a gray copy of 8 bytes per pixel: 128 MB for this 16 MB image.
    r = _python(
        "import resource, numpy as np, hct\n"
        "img = np.random.default_rng(0).integers(0, 255, (2048, 8192), np.uint8)\n"
        "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "hct.encode_image(img, kind='panorama', rows=(0, 1))\n"
        "print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base) // 1024)\n")
    assert r.returncode == 0, r.stderr
    assert int(r.stdout) < 40, f"{r.stdout.strip()} MB added"


def test_a_fifo_as_a_query_or_an_image_to_encode_is_refused(tmp_path, capsys):
    fifo = _fifo(tmp_path / "q.jpg")
    rc, _, err = run(capsys, "encode", "--code", "grid", fifo)
    assert rc == 2 and "named pipe" in err, err


def test_an_archive_run_where_folder_locks_fail_still_works(tmp_path, monkeypatch):
    pytest.importorskip("hct.dask")
    import hct.dask
    from hct.dask import runlock

    import fcntl
    from types import SimpleNamespace

    def refuse(fd, op):
        raise OSError(37, "No locks available")

    # Only the folder lock fails (the atomic writer's own flock on its temporaries stays).
    monkeypatch.setattr(runlock, "fcntl", SimpleNamespace(flock=refuse, LOCK_SH=fcntl.LOCK_SH,
                                                          LOCK_EX=fcntl.LOCK_EX, LOCK_NB=fcntl.LOCK_NB))
    src = _frames_folder(tmp_path / "src", n=3)
    s = hct.dask.encode_archive([src], tmp_path / "a", settings=hct.Settings(code="grid"), progress=False)
    assert s.frames == 3
    with pytest.raises(hct.dask.ArchiveMismatchError):
        hct.dask.encode_archive([src], tmp_path / "a", settings=hct.Settings(code="panorama"), progress=False)


def test_a_crafted_partition_of_empty_codes_is_refused_not_aborted(archive):
    import pyarrow as pa
    import pyarrow.parquet as pq

    import hct.dask

    out, src = archive
    part = sorted(out.glob("*.parquet"))[0]
    t = pq.read_table(part)
    codes = pa.array([t.column("code")[0].as_py(), b""], pa.binary())
    _rewrite_partition(part, t.set_column(0, "code", codes), t.schema.metadata)
    with pytest.raises(hct.dask.ArchiveError, match=f"{part.name}: corrupt code column .*code 1"):
        hct.dask.search(out, [_query(src)], 2)
    # Millions of rows unfold from a few kB of Parquet: refused from the footer.
    many = pa.table({n: pa.repeat(t.column(n)[0], 1_000_000) for n in t.column_names}, schema=t.schema)
    _rewrite_partition(part, many, t.schema.metadata)
    assert part.stat().st_size < 1_000_000
    with pytest.raises(hct.dask.ArchiveError, match="1000000 rows, more than the 2 frames"):
        hct.dask.search(out, [_query(src)], 2)


def test_folder_check_sees_a_manifest_created_while_it_lists(tmp_path, monkeypatch):
    # The race of two runs into one new folder: the other run links its manifest in
    # between this run's look for it and its listing. Listing first, then looking,
    # cannot refuse that folder as "not an hct archive".
    pytest.importorskip("hct.dask")
    from hct.dask import archive
    from hct.dask.manifest import MANIFEST

    out = tmp_path / "arch"
    out.mkdir()
    real = os.listdir

    def listdir_while_another_run_starts(path):
        (out / MANIFEST).write_text("{}")
        return real(path)

    monkeypatch.setattr(archive.os, "listdir", listdir_while_another_run_starts)
    archive._check_folder(str(out))  # no ArchiveError
    monkeypatch.setattr(archive.os, "listdir", real)
    (out / MANIFEST).unlink()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(archive.ArchiveError, match="not an hct archive"):
        archive._check_folder(str(out))
