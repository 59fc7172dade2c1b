"""hct.mapfile: binary and JSON map files, atomic saves, and every kind of bad file."""

from __future__ import annotations

import json
import os
import struct
import zlib

import cv2
import numpy as np
import pytest

import hct
from hct import mapfile
from hct.mapfile import MapFileError
from hct.mask import RingMask
from hct.pipeline import FrameCode, Settings
from hct.topomap import Map, build_map


def random_code(rng, layers=2, lo=8, hi=30):
    return hct.Code.from_bits(["".join(rng.choice(["0", "1"], size=rng.integers(lo, hi + 1))) for _ in range(layers)])


def twelve_node_map(frames_per_node=10, seed=0) -> Map:
    """12 nodes, 2 layers, with timestamps, COLD-like poses and labels on every frame."""
    rng = np.random.default_rng(seed)
    codes = []
    while len(codes) < 12:  # well separated, so the distance criterion splits exactly here
        c = random_code(rng)
        if all(hct.similarity(c, d) < 0.75 for d in codes):
            codes.append(c)
    fcs = []
    for i in range(12 * frames_per_node):
        node = i // frames_per_node
        fcs.append(FrameCode(i, codes[node], timestamp=1152886489.631946 + 0.2 * i,
                             pose=(0.01 * i, -0.002 * i, 0.001 * i), label=f"room-{node % 5}"))
    m = build_map(fcs, settings=Settings(code="hull", mask=RingMask((256.0, 192.0), 30.0, 180.0), image_size=(512, 384)),
                  criterion="distance", min_similarity=0.8, min_gap=1)
    assert len(m) == 12
    return m


@pytest.fixture(scope="module")
def m12():
    return twelve_node_map()


def test_round_trip_binary(tmp_path, m12):
    path = tmp_path / "m.hctmap"
    size = mapfile.save(m12, path)
    assert size.total == os.path.getsize(path)
    loaded = Map.load(path)
    assert loaded == m12
    assert loaded.settings.mask == m12.settings.mask
    assert [n.timestamp for n in loaded.nodes] == [n.timestamp for n in m12.nodes]  # exact floats
    assert Map.from_bytes(m12.to_bytes()) == m12
    assert mapfile.sizes(m12) == size


def test_round_trip_without_frames(tmp_path, m12):
    path = tmp_path / "m.hctmap"
    size = m12.save(path, frames=False)
    assert size.frames == 0 and size.total == os.path.getsize(path)
    loaded = Map.load(path)
    assert loaded == m12.without_frames()
    assert loaded.frames_read == m12.frames_read


def test_twelve_node_map_is_a_few_hundred_bytes(m12):
    # The paper needed 1 kB for its 12 nodes (Table I).
    rng = np.random.default_rng(5)
    bare = build_map([random_code(rng) for _ in range(12)], settings=Settings(code="hull"),
                     criterion="distance", min_similarity=1.1, min_gap=1)
    assert len(bare) == 12
    # About 250 bytes of settings JSON (25 of them the loop-closure parameters), ~14 bytes
    # per node, 2 per edge.
    assert mapfile.sizes(bare).map < 500, mapfile.sizes(bare)
    # With a timestamp, a pose and a label per node, a mask and an image size.
    size = mapfile.sizes(m12)
    assert size.map < 1024, size
    assert size.frames > 12 * 10 * 30  # poses + timestamps of 120 frames, ~37 bytes each
    assert size.total == size.map + size.frames
    assert mapfile.sizes(m12, frames=False).total == size.map


def test_unicode_labels_none_fields_and_empty_codes(tmp_path):
    fcs = [FrameCode(0, hct.Code.from_bits([])), FrameCode(3, hct.Code.from_bits(["", "1"]), label="Küche ☕"),
           FrameCode(4, hct.Code.from_bits(["0101"]), pose=(1.0, 2.0), timestamp=-3.25)]
    m = build_map(fcs, settings=Settings(code="hull"), criterion="distance", min_similarity=0.9, min_gap=1)
    assert len(m) == 3
    path = tmp_path / "u.hctmap"
    m.save(path)
    assert Map.load(path) == m
    m.save_json(tmp_path / "u.json")
    assert Map.load_json(tmp_path / "u.json") == m


def test_round_trip_json(tmp_path, m12):
    text = m12.to_json()
    doc = json.loads(text)
    assert doc["format"] == "hct-map" and doc["version"] == mapfile.FORMAT_VERSION
    assert doc["nodes"][0]["code"] == list(m12.nodes[0].code.bits)
    assert len(doc["frames"]) == len(m12.frames)
    assert Map.from_json(text) == m12
    n = m12.save_json(tmp_path / "m.json")
    assert n == os.path.getsize(tmp_path / "m.json")
    assert Map.load_json(tmp_path / "m.json") == m12
    assert Map.from_json(m12.to_json(frames=False)) == m12.without_frames()


def test_layout_magic_version_crc(m12):
    data = m12.to_bytes()
    assert data[:7] == b"HCTMAP\0" and data[7] == mapfile.FORMAT_VERSION == 2
    assert struct.unpack("<I", data[-4:])[0] == zlib.crc32(data[:-4])
    assert data[8:9] == b"S"


# --------------------------------------------------------------------------- bad files
def write(tmp_path, name, data: bytes):
    p = tmp_path / name
    p.write_bytes(data)
    return p


def expect_error(path, *words):
    with pytest.raises(MapFileError) as err:
        Map.load(path)
    msg = str(err.value)
    assert str(path) in msg
    for w in words:
        assert w in msg, msg
    return msg


def small_map():
    return build_map([hct.Code.from_bits(["0110", "10"]), hct.Code.from_bits(["0001", "11"])],
                     settings=Settings(code="hull", version="0.1.0"), criterion="distance", min_similarity=0.9, min_gap=1)


def test_error_type():
    assert issubclass(MapFileError, ValueError)


def test_empty_file(tmp_path):
    expect_error(write(tmp_path, "e.hctmap", b""), "empty")


def test_every_truncation_is_detected(tmp_path):
    data = small_map().to_bytes()
    for n in range(1, len(data)):
        msg = expect_error(write(tmp_path, "t.hctmap", data[:n]))
        assert "truncated" in msg or "checksum" in msg, (n, msg)
    # Cut inside the sections (not the CRC): the message says so.
    expect_error(write(tmp_path, "t.hctmap", data[: len(data) // 2]), "truncated")


def test_every_bit_flip_is_detected(tmp_path):
    data = small_map().to_bytes()
    for i in range(len(data)):
        for bit in (0, 3, 7):
            bad = bytearray(data)
            bad[i] ^= 1 << bit
            expect_error(write(tmp_path, "f.hctmap", bytes(bad)))
    bad = bytearray(data)
    bad[12] ^= 0x10
    expect_error(write(tmp_path, "f.hctmap", bytes(bad)), "corrupt")


def test_foreign_files(tmp_path):
    ok, png = cv2.imencode(".png", np.zeros((4, 4), np.uint8))
    expect_error(write(tmp_path, "x.hctmap", png.tobytes()), "not an HCT map file", "PNG")
    ok, jpg = cv2.imencode(".jpg", np.zeros((8, 8), np.uint8))
    expect_error(write(tmp_path, "x.hctmap", jpg.tobytes()), "JPEG")
    expect_error(write(tmp_path, "x.hctmap", small_map().to_json().encode()), "JSON", "load_json")
    expect_error(write(tmp_path, "x.hctmap", b"hello world, this is text"), "not an HCT map file")
    expect_error(write(tmp_path, "x.hctmap", b"HCT"), "truncated")


def with_crc(body: bytes) -> bytes:
    return body + struct.pack("<I", zlib.crc32(body))


def test_future_and_unknown_versions(tmp_path):
    data = bytearray(small_map().to_bytes())
    data[7] = 3
    expect_error(write(tmp_path, "v.hctmap", with_crc(bytes(data[:-4]))), "format version 3", "newer", "upgrade")
    data[7] = 0
    expect_error(write(tmp_path, "v.hctmap", with_crc(bytes(data[:-4]))), "unknown format version 0")


def test_unknown_sections_are_skipped_but_duplicates_refused(tmp_path):
    m = small_map()
    body = m.to_bytes()[:-4]
    extra = b"Z" + bytes([3]) + b"abc"
    assert Map.from_bytes(with_crc(body + extra)) == m
    dup = body + body[8:]  # every section twice
    expect_error(write(tmp_path, "d.hctmap", with_crc(dup)), "twice")


def test_valid_checksum_but_bad_content(tmp_path):
    m = small_map()
    data = m.to_bytes()
    # Re-checksummed garbage in the settings JSON must still be reported, not crash.
    i = data.index(b'"detector"')
    bad = data[:i] + b'"detectox"' + data[i + 10 : -4]
    expect_error(write(tmp_path, "c.hctmap", with_crc(bad)), "settings")
    # A file without its nodes section.
    pos, shift, n = 9, 0, 0
    while True:  # the settings section's varint length
        b = data[pos]
        n |= (b & 0x7F) << shift
        pos, shift = pos + 1, shift + 7
        if not b & 0x80:
            break
    only_settings = data[: pos + n]
    expect_error(write(tmp_path, "c.hctmap", with_crc(only_settings)), "missing section b'N'")


def test_folder_and_missing_file(tmp_path):
    with pytest.raises(MapFileError, match="folder"):
        Map.load(tmp_path)
    with pytest.raises(FileNotFoundError):
        Map.load(tmp_path / "absent.hctmap")


def test_bad_json(tmp_path):
    for name, text, word in [
        ("a.json", "{not json", "not valid JSON"),
        ("b.json", '{"format": "other"}', "not an HCT map"),
        ("c.json", '{"format": "hct-map", "version": 99}', "version 99"),
        ("d.json", '{"format": "hct-map", "version": 1, "nodes": [{"id": 0}]}', "bad map JSON"),
    ]:
        p = tmp_path / name
        p.write_text(text)
        with pytest.raises(MapFileError, match=word) as err:
            Map.load_json(p)
        assert str(p) in str(err.value)
    p = tmp_path / "bin.json"
    small_map().save(p)
    with pytest.raises(MapFileError, match="binary HCT map"):
        Map.load_json(p)
    (tmp_path / "e.json").write_bytes(b"")
    with pytest.raises(MapFileError, match="empty"):
        Map.load_json(tmp_path / "e.json")


# --------------------------------------------------------------------------- atomic saves
def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_failed_fsync_keeps_the_old_file(tmp_path, monkeypatch, m12):
    path = tmp_path / "m.hctmap"
    old = small_map()
    old.save(path)
    before = path.read_bytes()

    def broken_fsync(fd):
        raise OSError(5, "simulated I/O error")

    monkeypatch.setattr(mapfile.os, "fsync", broken_fsync)
    with pytest.raises(OSError, match="simulated"):
        m12.save(path)
    assert path.read_bytes() == before
    assert leftovers(tmp_path) == []
    monkeypatch.undo()
    assert Map.load(path) == old


def test_failure_mid_write_keeps_the_old_file(tmp_path, monkeypatch, m12):
    path = tmp_path / "m.hctmap"
    old = small_map()
    old.save(path)
    before = path.read_bytes()
    real = mapfile._encode_chunks

    def dying(m, frames):
        for i, item in enumerate(real(m, frames)):
            if i == 3:
                raise RuntimeError("power cut")
            yield item

    monkeypatch.setattr(mapfile, "_encode_chunks", dying)
    with pytest.raises(RuntimeError, match="power cut"):
        m12.save(path)
    with pytest.raises(RuntimeError, match="power cut"):
        m12.save(tmp_path / "new.hctmap")
    assert path.read_bytes() == before
    assert not (tmp_path / "new.hctmap").exists()
    assert leftovers(tmp_path) == []


def test_failed_json_save_keeps_the_old_file(tmp_path, monkeypatch, m12):
    path = tmp_path / "m.json"
    small_map().save_json(path)
    before = path.read_bytes()
    monkeypatch.setattr(mapfile.os, "replace", lambda a, b: (_ for _ in ()).throw(OSError("disk full")))
    with pytest.raises(OSError, match="disk full"):
        m12.save_json(path)
    assert path.read_bytes() == before and leftovers(tmp_path) == []


def test_save_replaces_and_respects_umask(tmp_path, m12):
    path = tmp_path / "m.hctmap"
    small_map().save(path)
    m12.save(path)
    assert Map.load(path) == m12
    mode = os.stat(path).st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask


def test_save_into_missing_folder(tmp_path, m12):
    with pytest.raises(FileNotFoundError):
        m12.save(tmp_path / "nope" / "m.hctmap")
