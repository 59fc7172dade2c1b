"""Issue 12's reproducers, one test each (and the class of bug around each): huge
sizes, long codes, device and symlinked outputs, crafted map and results files, bad
numbers on the command line, unbounded reads, non-UTF-8 file names, interrupted
writes. Guarantees: docs/reliability.md."""

from __future__ import annotations

import fcntl
import json
import os
import signal
import struct
import subprocess
import sys
import threading
import time
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

import hct
from hct import mapfile
from hct._atomic import STALE_SECONDS, resolve_target, write_atomic
from hct.cli import main
from hct.cli.results import format_records, read_records_text, read_results
from hct.limits import MAX_FEATURES, MAX_LAYER_BITS
from hct.pipeline import Settings
from sigint import feel_ctrl_c
from hct.topomap import Map, build_map

PY = [sys.executable, "-c"]


def bits(seed: int, n: int) -> str:
    return "".join(np.random.default_rng(seed).choice(["0", "1"], n))


def small_map(codes=None):
    codes = codes or [hct.Code.from_bits(["0110", "101"])] * 3
    return build_map(codes, settings=Settings(code="hull", version="0.1.0"))


def with_sections(**replace: bytes) -> bytes:
    """A map file with a valid CRC whose sections named in ``replace`` are swapped."""
    out = mapfile.MAGIC + bytes([mapfile.FORMAT_VERSION])
    for tag, payload in mapfile._split_sections(mapfile.dumps(small_map())):
        out += mapfile._section(tag, replace.get(tag.decode(), payload))
    return out + struct.pack("<I", zlib.crc32(out))


def crafted(head: bytes) -> bytes:
    return with_sections(S=head)


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    d = tmp_path_factory.mktemp("imgs")
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur((rng.uniform(size=(160, 160)) * 255).astype(np.uint8), (5, 5), 2)
    for i in range(3):
        cv2.imwrite(str(d / f"{i}.png"), np.roll(img, 15 * i, axis=1))
    return d


@pytest.fixture(scope="module")
def map_file(images, tmp_path_factory):
    out = tmp_path_factory.mktemp("map") / "m.hctmap"
    assert main(["map", str(images), "-o", str(out), "-q", "--code", "hull"]) == 0
    return out


# --------------------------------------------------------------------------- 1. huge k


@pytest.mark.parametrize("k", [2, 2**40, 2**62, 2**63 - 1])
def test_huge_k_returns_every_code(k):
    c = hct.Code.from_bits(["01"])
    index = hct.Index([c, hct.Code.from_bits(["1"])])
    ids, dists = index.search(c, k=k)
    assert ids.tolist() == [0, 1] and dists.tolist() == [0, 1]
    ids, dists = index.search_batch([c, c, c], k=k)
    assert ids.shape == dists.shape == (3, 2)


# --------------------------------------------------------------------------- 2. long codes


def test_layer_limit_is_enforced_where_codes_enter():
    at = hct.Code.from_bits(["1" * MAX_LAYER_BITS])
    assert hct.Code.from_bytes(bytes(at)) == at
    with pytest.raises(ValueError, match=str(MAX_LAYER_BITS)):
        hct.Code.from_bits(["0", "1" * (MAX_LAYER_BITS + 1)])
    with pytest.raises(ValueError, match=str(MAX_LAYER_BITS)):
        hct.Code.from_bits(["0" * 100_000])  # distance on these took a minute
    over = bytearray(bytes(at))
    over[2:5] = bytes([1, 0x81, 0x20])  # one layer of 4097 bits
    with pytest.raises(hct.CodeDecodeError, match="limit"):
        hct.Code.from_bytes(bytes(over) + b"\0")


def test_encode_refuses_a_layer_over_the_limit():
    n = MAX_LAYER_BITS + 1
    a = np.arange(n) * 2 * np.pi / n
    pts = np.c_[np.cos(a), np.sin(a)] * 1e6
    with pytest.raises(ValueError, match="limit"):
        hct.encode(pts, strength=np.arange(n, dtype=float), layers=1)


def test_long_codes_are_compared_in_bounded_time():
    # Issue 12: psi on two random 1,600-bit codes took 41 s.
    a = hct.Code.from_bits([bits(1, 1600)])
    b = hct.Code.from_bits([bits(2, 1600)])
    t = time.perf_counter()
    hct.psi(a, b), hct.phi(a, b), hct.distance(a, b)
    assert time.perf_counter() - t < 10
    # At the limit, two layers: well under a minute even on a loaded machine.
    a = hct.Code.from_bits([bits(3, MAX_LAYER_BITS), bits(4, MAX_LAYER_BITS - 9)])
    b = hct.Code.from_bits([bits(5, MAX_LAYER_BITS - 1), bits(6, MAX_LAYER_BITS)])
    t = time.perf_counter()
    assert hct.psi(a, b) > 0 and hct.distance(a, b) > 0
    assert time.perf_counter() - t < 30


def test_a_map_with_an_over_long_node_code_is_refused(tmp_path, images):
    # Issue 12: a 25 KB map with one 100,000-bit node made `localize --rule paper` run
    # for minutes. Now the node's code is refused when the map is read.
    code = b"H\x01\x01" + bytes([0xA0, 0x8D, 0x06]) + b"\0" * 12_500  # 100,000 zero bits
    nodes = mapfile._uvarint(1) + b"\0" + mapfile._uvarint(len(code)) + code + mapfile._uvarint(0)
    path = tmp_path / "long.hctmap"
    path.write_bytes(with_sections(N=nodes, F=mapfile._uvarint(0)))
    with pytest.raises(mapfile.MapFileError, match="limit"):
        Map.load(path)
    assert main(["localize", str(path), str(images), "--rule", "paper", "-q"]) == 2
    doc = json.loads(mapfile.to_json(small_map()))
    doc["nodes"][0]["code"] = ["0" * 100_000]
    with pytest.raises(mapfile.MapFileError, match="limit"):
        Map.from_json(json.dumps(doc))


# --------------------------------------------------------------------------- 3. outputs


def test_symlinked_output_is_written_through(tmp_path):
    real = tmp_path / "real.bin"
    real.write_bytes(b"old")
    link = tmp_path / "link.bin"
    link.symlink_to(real)
    assert write_atomic(link, b"new") == 3
    assert link.is_symlink() and real.read_bytes() == b"new"
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "later.bin")
    write_atomic(dangling, b"x")
    assert dangling.is_symlink() and (tmp_path / "later.bin").read_bytes() == b"x"


def test_non_regular_outputs_are_refused_before_any_work(tmp_path, images, capsys):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for target in (fifo, Path(os.devnull), tmp_path):
        with pytest.raises(OSError, match="not a regular file"):
            resolve_target(target)
        with pytest.raises(OSError, match="not a regular file"):
            write_atomic(target, b"x")
    assert Path(os.devnull).is_char_device() and fifo.is_fifo()
    t = time.perf_counter()
    assert main(["map", str(images), "-o", str(fifo), "-q", "--code", "hull"]) == 2
    assert main(["localize", str(images), str(images), "-o", os.devnull, "-q"]) == 2
    assert time.perf_counter() - t < 5
    assert "not a regular file" in capsys.readouterr().err
    assert not list(tmp_path.glob(".*.tmp"))


def test_map_with_a_bad_json_path_leaves_the_old_map(tmp_path, images):
    out = tmp_path / "out.hctmap"
    out.write_bytes(b"old map")
    assert main(["map", str(images), "-o", str(out), "--json", str(images), "-q", "--code", "hull"]) == 2
    assert main(["map", str(images), "-o", str(out), "--json", str(out), "-q", "--code", "hull"]) == 2
    assert out.read_bytes() == b"old map"


def test_stale_temporaries_of_killed_writers_are_removed(tmp_path):
    target = tmp_path / "out.hctmap"
    stale = tmp_path / ".out.hctmap.0badf00d.tmp"
    fresh = tmp_path / ".out.hctmap.12345678.tmp"
    locked = tmp_path / ".out.hctmap.aaaabbbb.tmp"
    other = tmp_path / ".other.hctmap.0badf00d.tmp"
    old = time.time() - 2 * STALE_SECONDS
    for p in (stale, fresh, locked, other):
        p.write_bytes(b"partial")
    for p in (stale, locked, other):
        os.utime(p, (old, old))
    with open(locked, "rb") as holder:  # a live writer holds its lock
        fcntl.flock(holder.fileno(), fcntl.LOCK_EX)
        write_atomic(target, b"new")
    assert target.read_bytes() == b"new"
    assert not stale.exists() and fresh.exists() and locked.exists() and other.exists()


def test_sigkilled_writer_leaves_a_temporary_that_the_next_write_removes(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    code = (
        "import sys, time; from hct._atomic import write_atomic\n"
        "def chunks():\n    yield b'partial'\n    print('writing', flush=True); time.sleep(60)\n"
        f"write_atomic({str(target)!r}, chunks())\n"
    )
    proc = subprocess.Popen(PY + [code], stdout=subprocess.PIPE, env={**os.environ})
    assert proc.stdout.readline().strip() == b"writing"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    temps = list(tmp_path.glob(".out.bin.*.tmp"))
    assert len(temps) == 1 and target.read_bytes() == b"old"
    old = time.time() - 2 * STALE_SECONDS
    os.utime(temps[0], (old, old))
    write_atomic(target, b"new")
    assert target.read_bytes() == b"new" and not list(tmp_path.glob(".out.bin.*.tmp"))


# --------------------------------------------------------------------------- 4. crafted maps

BAD_HEADS = {
    "frames_read 1e400": b'{"settings":{},"frames_read":1e400}',
    "frames_read string": b'{"settings":{},"frames_read":"7"}',
    "frames_skipped negative": b'{"settings":{},"frames_skipped":-1}',
    "deep nesting": b'{"settings":{},"detection":' + b"[" * 100_000 + b"]" * 100_000 + b"}",
    "layers float": b'{"settings":{"layers":1e23}}',
    "image_size huge": b'{"settings":{"image_size":[100000000000000000000,1]}}',
    "image_size float": b'{"settings":{"image_size":[1e20,1]}}',
    "max_features huge": b'{"settings":{"max_features":100000000000000000000000}}',
    "detection list": b'{"settings":{},"detection":[[1,2]]}',
    "detection nested": b'{"settings":{},"detection":{"eta1":[1]}}',
    "mask infinite": b'{"settings":{"mask":{"center":[1e400,0],"inner":1,"outer":2}}}',
    "settings list": b'{"settings":[]}',
    "top list": b"[]",
    "no settings": b"{}",
}


@pytest.mark.parametrize("name", BAD_HEADS)
def test_crafted_settings_are_map_file_errors(name, tmp_path, images):
    data = crafted(BAD_HEADS[name])
    with pytest.raises(mapfile.MapFileError):
        Map.from_bytes(data)
    path = tmp_path / "bad.hctmap"
    path.write_bytes(data)
    assert main(["localize", str(path), str(images), "-q"]) == 2
    assert main(["plot", str(path), "-o", str(tmp_path / "p.png"), "-q"]) == 2


def test_huge_layer_count_in_settings_means_all_layers():
    m = Map.from_bytes(crafted(b'{"settings":{"layers":100000000000000000000000}}'))
    pts = np.random.default_rng(0).uniform(size=(200, 2))
    s = np.arange(200.0)
    assert hct.encode(pts, strength=s, layers=m.settings.layers) == hct.encode(pts, strength=s, layers="all")


JSON_EDITS = {
    "id float": lambda d: d["nodes"][0].update(id=0.5),
    "frame infinite": lambda d: d["nodes"][0].update(frame=float("inf")),
    "code string": lambda d: d["nodes"][0].update(code="0101"),
    "pose huge int": lambda d: d["nodes"][0].update(pose=[10**400, 0]),
    "label number": lambda d: d["nodes"][0].update(label=3),
    "edge short": lambda d: d.update(edges=[[0]]),
    "edges dict": lambda d: d.update(edges={}),
    "frame node bool": lambda d: d["frames"][0].update(node=True),
    "nodes missing": lambda d: d.pop("nodes"),
    "frames_read inf": lambda d: d.update(frames_read=float("inf")),
}


@pytest.mark.parametrize("name", JSON_EDITS)
def test_crafted_json_maps_are_map_file_errors(name):
    doc = json.loads(mapfile.to_json(small_map()))
    JSON_EDITS[name](doc)
    with pytest.raises(mapfile.MapFileError):
        Map.from_json(json.dumps(doc))


def test_deeply_nested_json_map_is_a_map_file_error():
    with pytest.raises(mapfile.MapFileError):
        Map.from_json("[" * 100_000 + "]" * 100_000)


def test_loads_refuses_a_number_instead_of_bytes():
    with pytest.raises(TypeError):
        Map.from_bytes(10**12)  # bytes(n) would allocate n bytes


# --------------------------------------------------------------------------- 5. bad numbers


def test_bad_numbers_exit_2(images, tmp_path, capsys):
    img = str(images / "0.png")
    for argv in (
        ["encode", img, "--max-features", str(MAX_FEATURES + 1), "--code", "hull"],
        ["encode", img, "--max-features", "99999999999999999999999", "--detector", "orb", "--code", "hull"],
        ["map", str(images), "-o", str(tmp_path / "m.hctmap"), "--image-size", "99999999999x1", "--code", "hull"],
        ["show", img, "--scale", "1000", "-o", str(tmp_path / "s.png")],
        ["demo", "--frames", "99999999999999999999999", "-o", str(tmp_path / "d")],
    ):
        assert main(argv + ["-q"]) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("hct: error:") and err.count("\n") == 1, err


def test_huge_layer_count_on_the_command_line_is_all_layers(images, capsys):
    img = str(images / "0.png")
    assert main(["encode", img, "--layers", "99999999999999999999999", "--code", "hull"]) == 0
    huge = capsys.readouterr().out
    assert main(["encode", img, "--layers", "all", "--code", "hull"]) == 0
    assert capsys.readouterr().out == huge


def test_library_bounds_match_the_cli():
    with pytest.raises(ValueError):
        Settings(max_features=MAX_FEATURES + 1)
    with pytest.raises(ValueError):
        Settings(image_size=(10**20, 1))
    with pytest.raises(ValueError):
        hct.extract(np.zeros((32, 32), np.uint8), max_features=2**31)
    with pytest.raises(ValueError, match="on a side"):
        hct.draw.draw_hull(np.zeros((64, 64), np.uint8), np.zeros((0, 2)), scale=1000)
    assert hct.encode(np.array([[0, 0], [1, 0], [0, 1.0]]), strength=[1.0, 2, 3], layers=10**30).num_layers == 1


BAD_RESULTS = {
    "frame infinite": '[{"frame": Infinity, "node": 0}]',
    "frame fraction": '[{"frame": 1.5, "node": 0}]',
    "node huge": '[{"frame": 0, "node": 100000000000000000000000000}]',
    "empty top_k entry": '[{"frame": 0, "node": 0, "top_k": [[]]}]',
    "score huge int": '[{"frame": 0, "node": 0, "score": ' + "9" * 400 + "}]",
    "deep nesting": "[" * 100_000 + "]" * 100_000,
}


@pytest.mark.parametrize("name", BAD_RESULTS)
def test_bad_results_files_exit_2(name, map_file, tmp_path):
    with pytest.raises(ValueError):
        read_records_text(BAD_RESULTS[name], "json")
    path = tmp_path / "r.json"
    path.write_text(BAD_RESULTS[name])
    assert main(["plot", str(map_file), str(path), "-o", str(tmp_path / "p.png"), "-q"]) == 2


def test_long_csv_fields_read_back(tmp_path):
    # A top-k list of 20,000 nodes is one CSV field over csv's default 128 KiB limit.
    rec = {"frame": 0, "node": 1, "score": 0.5, "top_k": [(i, 0.5) for i in range(20_000)]}
    text = format_records([rec], "csv")
    assert len(text) > 131_072
    assert len(read_records_text(text, "csv")[0]["top_k"]) == 20_000
    bad = "frame,node\n0," + "1" * 200_000 + "\n"
    with pytest.raises(ValueError):
        read_records_text(bad, "csv")


# --------------------------------------------------------------------------- 6. unbounded reads


def test_device_map_and_results_files_are_refused_quickly(tmp_path, images, map_file):
    t = time.perf_counter()
    assert main(["localize", "/dev/zero", str(images / "0.png"), "-q"]) == 2
    assert main(["plot", "/dev/zero", "-o", str(tmp_path / "x.png"), "-q"]) == 2
    assert main(["plot", str(map_file), "/dev/zero", "-o", str(tmp_path / "x.png"), "-q"]) == 2
    for load in (Map.load, Map.load_json, read_results):
        with pytest.raises(ValueError, match="not a regular file"):
            load("/dev/zero")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(mapfile.MapFileError):
        Map.load(fifo)  # would block on open
    assert time.perf_counter() - t < 10


def test_a_big_foreign_file_is_refused_from_its_header(tmp_path, monkeypatch):
    big = tmp_path / "big.bin"
    with open(big, "wb") as fh:
        fh.write(b"\x89PNG" + b"\0" * 100)
        fh.truncate(2**30 - 1)  # sparse: no disk used
    reads = []
    real_open = open

    class Spy:
        def __init__(self, fh):
            self.fh = fh

        def read(self, n=-1):
            reads.append(n)
            return self.fh.read(n)

        def fileno(self):
            return self.fh.fileno()

        def __enter__(self):
            return self

        def __exit__(self, *a):
            self.fh.close()

    monkeypatch.setattr("hct._read.open", lambda *a, **k: Spy(real_open(*a, **k)), raising=False)
    with pytest.raises(mapfile.MapFileError, match="PNG"):
        Map.load(big)
    assert reads == [len(mapfile.MAGIC) + 1]


# --------------------------------------------------------------------------- 7. file names


def test_non_utf8_file_names_are_written_losslessly(tmp_path, map_file, images):
    # Issue 12: one such name made `localize -o out.csv` do all the work, then fail.
    d = tmp_path / "frames"
    d.mkdir()
    raw_name = b"x\xfe.png"
    (d / os.fsdecode(raw_name)).write_bytes((images / "1.png").read_bytes())
    for suffix in ("csv", "json"):
        out = tmp_path / f"out.{suffix}"
        assert main(["localize", str(map_file), str(d), "-o", str(out), "-q"]) == 0
        recs = read_results(out)
        assert len(recs) == 1 and os.fsencode(recs[0]["path"]).endswith(raw_name)
    assert raw_name in (tmp_path / "out.csv").read_bytes()


# --------------------------------------------------------------------------- smaller ones


def test_non_canonical_code_bytes_are_refused():
    with pytest.raises(hct.CodeDecodeError, match="shortest"):
        hct.Code.from_bytes(b"H\x01\x81\x00\x81\x00\x80")
    assert bytes(hct.Code.from_bits(["1"])) == b"H\x01\x01\x01\x80"


def test_demo_writes_through_the_atomic_writer():
    import hct.demo

    src = Path(hct.demo.__file__).read_text()
    assert "write_text(" not in src and 'open(out' not in src and src.count("write_atomic(") >= 2


def _long_index_script(n: int) -> str:
    return (
        "import numpy as np, hct\n"
        f"rng = np.random.default_rng(0); L = {MAX_LAYER_BITS}\n"
        "b = lambda: ''.join(rng.choice(['0', '1'], L))\n"
        f"index = hct.Index([hct.Code.from_bits([b(), b()]) for _ in range({n})])\n"
        "q = hct.Code.from_bits([b(), b()])\n"
    )


def test_index_add_during_a_search_in_another_thread():
    ns = {}
    exec(_long_index_script(20), ns)  # a search of about 2 s: the add comes 0.3 s into it
    index, q = ns["index"], ns["q"]
    done = []
    t = threading.Thread(target=lambda: done.append(index.search(q, k=3)))
    t.start()
    time.sleep(0.3)
    try:
        index.add(q)
    finally:
        t.join()
    assert len(index) == 21 and len(done[0][0]) == 3


def _interrupt_after(code: str, wait: float = 1.0, grace: float = 3.0) -> float:
    """Seconds from SIGINT to the exit of ``code`` run in a child, or inf when it is
    still running ``grace`` seconds later. ``code`` prints 'go' when its long call starts."""
    proc = subprocess.Popen(PY + [code], stdout=subprocess.PIPE, preexec_fn=feel_ctrl_c)
    assert proc.stdout.readline().strip() == b"go"
    time.sleep(wait)
    t = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(grace)
        return time.perf_counter() - t
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return float("inf")


@pytest.mark.parametrize("work", ["search", "peel"])
def test_ctrl_c_interrupts_long_rust_work(work):
    if work == "search":
        code = _long_index_script(500) + "print('go', flush=True)\nindex.search(q, k=1)\n"
    else:
        code = (
            "import numpy as np, hct\n"
            "i = np.arange(40000)[:, None]; a = np.array([0, 2.0944, 4.18879])\n"
            "p = np.stack([(1 + i) * np.cos(a), (1 + i) * np.sin(a)], -1).reshape(-1, 2)\n"
            "print('go', flush=True)\nhct.encode(p, strength=np.arange(len(p), dtype=float), layers='all')\n"
        )
    assert _interrupt_after(code) < 2.0
