"""Maps keep every mapping frame's code and session (map format version 2); older maps still load."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import hct
from hct import mapfile
from hct.mapfile import MapFileError
from hct.pipeline import FrameCode, Settings
from hct.topomap import FrameInfo, Map, build_map

FIXTURES = Path(__file__).parent / "fixtures"


def grid_map() -> Map:
    rng = np.random.default_rng(3)
    base = [rng.integers(0, 255, (48, 64), dtype=np.uint8) for _ in range(3)]
    imgs = [np.clip(base[i // 3].astype(int) + rng.integers(-8, 8, (48, 64)), 0, 255).astype(np.uint8) for i in range(9)]
    return build_map(imgs, code="grid", min_similarity=0.95, min_gap=1)


def test_build_map_keeps_each_frame_code():
    m = grid_map()
    assert m.has_frame_codes and len(m.frame_codes) == 9
    # a node's code is the code of the frame that started it
    for node in m.nodes:
        assert m.frames[node.frame].code == node.code
    assert len(set(bytes(c) for c in m.frame_codes)) == 9  # the other frames keep their own codes
    assert all(f.session == 0 for f in m.frames)


@pytest.mark.parametrize("fmt", ["binary", "json"])
def test_frame_codes_and_sessions_round_trip(fmt):
    m = grid_map()
    frames = tuple(dataclasses.replace(f, session=i % 3) for i, f in enumerate(m.frames))
    m = dataclasses.replace(m, frames=frames)
    back = Map.from_bytes(m.to_bytes()) if fmt == "binary" else Map.from_json(m.to_json())
    assert back == m
    assert [f.session for f in back.frames] == [0, 1, 2] * 3
    assert back.frame_codes == m.frame_codes


def test_frame_codes_cost_their_size_and_without_frames_drops_them():
    m = grid_map()
    with_codes = mapfile.sizes(m).frames
    bare = dataclasses.replace(m, frames=tuple(dataclasses.replace(f, code=None) for f in m.frames))
    per_frame = (with_codes - mapfile.sizes(bare).frames) / len(m.frames)
    # the code and its length (2 varint bytes from 128 B on: the grid default is 213 B), and a little framing
    assert len(bytes(m.nodes[0].code)) <= per_frame <= len(bytes(m.nodes[0].code)) + 3
    w = m.without_frames()
    assert w.frames == () and not w.has_frame_codes and mapfile.sizes(w).frames == 0
    with pytest.raises(ValueError, match="keeps no code"):
        w.frame_codes


def test_version_1_maps_load_without_frame_codes():
    # written by the code before format version 2 (tests/fixtures, see test_frame_codes history)
    m = Map.load(FIXTURES / "v1-grid-frames.hctmap")
    assert mapfile.FORMAT_VERSION == 2 and (FIXTURES / "v1-grid-frames.hctmap").read_bytes()[7] == 1
    assert m.settings.code == "grid" and len(m) == 3 and m.assignment == (0, 0, 0, 1, 1, 1, 2, 2, 2)
    assert all(f.code is None and f.session == 0 for f in m.frames)
    assert [f.label for f in m.frames] == ["r0"] * 3 + ["r1"] * 3 + ["r2"] * 3
    assert not m.has_frame_codes
    j = Map.load_json(FIXTURES / "v1-grid-frames.json")
    assert j == m
    # re-saved, it is a version-2 file with the same content
    assert Map.from_bytes(m.to_bytes()) == m and m.to_bytes()[7] == 2


def test_version_1_files_cannot_carry_frame_codes():
    m = grid_map()
    data = bytearray(m.to_bytes())
    data[7] = 1
    body = bytes(data[:-4])
    import struct
    import zlib

    with pytest.raises(MapFileError, match="unknown flags"):
        Map.from_bytes(body + struct.pack("<I", zlib.crc32(body)))


def test_bad_frame_fields_are_refused():
    code = hct.Code.from_bits(["0101"])
    with pytest.raises(TypeError, match="code must be a hct.Code"):
        FrameInfo(0, code=b"0101")
    with pytest.raises(ValueError, match="session"):
        FrameInfo(0, session=-1)
    m = build_map([FrameCode(0, code)], settings=Settings(code="hull"))
    doc = m.to_json().replace('"session": 0', '"session": -2')
    with pytest.raises(MapFileError, match="session"):
        Map.from_json(doc)
    doc = m.to_json().replace(f'"code_bytes": "{bytes(code).hex()}", "session"', '"code_bytes": "zz", "session"')
    with pytest.raises(MapFileError, match="frame 0"):
        Map.from_json(doc)
