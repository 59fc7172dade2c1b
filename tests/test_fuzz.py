"""Bounded-time fuzzing of everything hct parses: code bytes, binary and JSON map
files, results files. A seeded mutation loop (reproducible: the seed and the case
number are in every failure message) that runs ``HCT_FUZZ_SECONDS`` per target
(default 2; CI runs the default, set it higher for a longer local run).

Each input must either parse, to a value that round-trips, or raise the one
documented error of its reader; anything else (another exception, a crash, a hang
past the budget) is a bug."""

from __future__ import annotations

import json
import os
import random
import time

import pytest

import hct
from hct import mapfile
from hct.cli.results import format_records, read_records_text
from hct.pipeline import Settings
from hct.topomap import Map, build_map

SECONDS = float(os.environ.get("HCT_FUZZ_SECONDS", "2"))
SEED = int(os.environ.get("HCT_FUZZ_SEED", "12"))
INTERESTING = [0x00, 0x01, 0x7F, 0x80, 0x81, 0xFF, ord("H"), ord("["), ord("{"), ord("9"), ord('"')]


def mutate(rng: random.Random, data: bytes) -> bytes:
    b = bytearray(data)
    for _ in range(rng.choice([1, 1, 2, 3, 8])):
        op = rng.randrange(6)
        i = rng.randrange(len(b) + 1)
        if op == 0 and b:
            b[i % len(b)] ^= 1 << rng.randrange(8)
        elif op == 1 and b:
            b[i % len(b)] = rng.choice(INTERESTING)
        elif op == 2:
            b[i:i] = bytes(rng.choice(INTERESTING) for _ in range(rng.randrange(1, 4)))
        elif op == 3 and b:
            del b[i : i + rng.randrange(1, 5)]
        elif op == 4:
            del b[i:]
        elif op == 5 and b:
            j = rng.randrange(len(b))
            b[i:i] = b[j : j + rng.randrange(1, 16)]  # duplicate a chunk
    return bytes(b)


def fuzz(seeds: list[bytes], check, *, seconds: float = SECONDS) -> int:
    rng = random.Random(SEED)
    deadline = time.perf_counter() + seconds
    n = 0
    while time.perf_counter() < deadline:
        data = mutate(rng, rng.choice(seeds))
        try:
            check(data)
        except AssertionError:
            raise
        except Exception as exc:  # noqa: BLE001 - the point of a fuzzer
            raise AssertionError(f"seed {SEED}, case {n}: {type(exc).__name__}: {exc} for input {data[:200]!r}") from exc
        n += 1
    return n


def sample_codes() -> list[hct.Code]:
    rng = random.Random(1)
    return [
        hct.Code.from_bits(["".join(rng.choice("01") for _ in range(n)) for n in lens])
        for lens in ([], [0], [3], [22, 13], [64, 65], [130, 7, 1], [300])
    ]


def sample_map(with_frames: bool = True):
    codes = sample_codes()[1:]
    m = build_map(codes * 2, settings=Settings(code="hull", layers=2, max_features=500, image_size=(64, 48), version="0.1.0"),
                  min_gap=1)
    return m if with_frames else m.without_frames()


def test_fuzz_code_bytes():
    def check(data):
        try:
            code = hct.Code.from_bytes(data)
        except hct.CodeDecodeError:
            return
        assert bytes(code) == data, "decoding is not canonical"
        assert hct.distance(code, code) == 0

    assert fuzz([bytes(c) for c in sample_codes()], check) > 100


def test_fuzz_binary_map_files():
    seeds = [mapfile.dumps(sample_map()), mapfile.dumps(sample_map(False))]

    def check(data):
        try:
            m = Map.from_bytes(data)
        except mapfile.MapFileError:
            return
        assert Map.from_bytes(mapfile.dumps(m)) == m

    assert fuzz(seeds, check) > 100


def test_fuzz_binary_map_files_with_a_valid_checksum():
    # Random damage is nearly always caught by the CRC; fix the CRC up so that the
    # section and field parsers see the mutations too.
    import struct
    import zlib

    seeds = [mapfile.dumps(sample_map())[:-4]]

    def check(body):
        data = body + struct.pack("<I", zlib.crc32(body))
        try:
            m = Map.from_bytes(data)
        except mapfile.MapFileError:
            return
        assert Map.from_bytes(mapfile.dumps(m)) == m

    assert fuzz(seeds, check) > 100


def test_fuzz_json_map_files():
    seeds = [mapfile.to_json(sample_map()).encode(), mapfile.to_json(sample_map(), indent=1).encode()]

    def check(data):
        try:
            m = Map.from_json(data.decode("utf-8", "replace"))
        except mapfile.MapFileError:
            return
        assert Map.from_json(mapfile.to_json(m)) == m

    assert fuzz(seeds, check) > 50


@pytest.mark.parametrize("fmt", ["csv", "json"])
def test_fuzz_results_files(fmt):
    recs = [{"frame": i, "node": i % 3, "score": 0.5, "label": "a", "true_label": "b", "timestamp": 1.5,
             "pose": [1.0, 2.0, 0.5], "top_k": [(0, 0.5), (1, 0.25)], "path": f"f{i}.png"} for i in range(3)]
    seeds = [format_records(recs, fmt).encode()]

    def check(data):
        try:
            read_records_text(data.decode("utf-8", "surrogateescape"), fmt)
        except ValueError:
            pass

    assert fuzz(seeds, check) > 50


def test_fuzz_settings_documents():
    base = json.loads(mapfile._header_json(sample_map()))
    values = [None, True, -1, 0, 1, 2**63, 10**30, 1.5, float("inf"), "", "sift", [], [1, 2], {}, {"a": 1}]
    rng = random.Random(SEED)
    deadline = time.perf_counter() + SECONDS / 2
    while time.perf_counter() < deadline:
        doc = json.loads(json.dumps(base))
        where = rng.choice([doc, doc["settings"], doc["detection"]])
        where[rng.choice(sorted(where) + ["extra"])] = rng.choice(values)
        try:
            settings, *_ = mapfile._head_fields(doc)
        except mapfile._Corrupt:
            continue
        assert Settings.from_dict(settings.to_dict()) == settings
