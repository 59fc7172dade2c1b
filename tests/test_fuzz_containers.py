"""Bounded-time fuzzing of the containers hct reads frames and codes from: ROS 1 bags,
ROS 2 sqlite3 storage files, MCAP files, a ROS 2 bag's metadata.yaml, archive Parquet
partitions and archive manifests. The seeded mutation loop of ``test_fuzz.py``
(``HCT_FUZZ_SECONDS`` per target, default 2; ``HCT_FUZZ_SEED``).

Each mutated input must either be read, keeping the reader's promises (every frame
is an image; ``len(frames) + len(skipped) == len(seq)``; every row of a partition
decodes; a manifest round-trips), or raise the reader's one documented error
(:class:`hct.io.ros.BagError`, :class:`hct.dask.ArchiveError`, a ``ValueError`` for
undecodable codes)."""

from __future__ import annotations

import json
import random
import shutil
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

import hct
from test_fuzz import SEED, SECONDS, fuzz

pytest.importorskip("rosbags")

from hct.io.ros import BagError  # noqa: E402
from hct.synth.bag import write_bag  # noqa: E402


def _frames(n=3):
    rng = np.random.default_rng(0)
    return [SimpleNamespace(image=rng.integers(0, 255, (12, 16, 3), np.uint8), timestamp=0.1 * i,
                            pose=(0.1 * i, 0.0, 0.01 * i)) for i in range(n)]


def _check_bag(path):
    """Read every frame; only a BagError may stop the read."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # skipped frames and lost odometry are expected here
        try:
            seq = hct.read_sequence(path, odometry="/odom")
            frames = list(seq)
        except BagError:
            return
    for f in frames:
        assert isinstance(f.image, np.ndarray) and f.image.dtype == np.uint8 and f.image.ndim == 3
    assert len(frames) + len(seq.skipped) == len(seq), "a frame was lost without being counted"


@pytest.mark.parametrize("storage, name, inner", [
    ("ros1", "run.bag", None),
    ("mcap-file", "run.mcap", None),
    ("sqlite3", "run_db", ".db3"),
])
def test_fuzz_bags(tmp_path, storage, name, inner):
    seed_path = tmp_path / "seed" / name
    seed_path.parent.mkdir()
    write_bag(_frames(), seed_path, storage=storage, odometry="/odom")
    if inner is not None:  # a ROS 2 sqlite3 storage file is read alone as well
        seed_path = next(seed_path.glob(f"*{inner}"))
    target = tmp_path / f"case{seed_path.suffix}"

    def check(data):
        target.write_bytes(data)
        _check_bag(target)

    assert fuzz([seed_path.read_bytes()], check) > 5


def test_fuzz_ros2_metadata(tmp_path):
    seed = tmp_path / "seed"
    write_bag(_frames(), seed, storage="mcap", odometry="/odom")
    bag = tmp_path / "bag"
    shutil.copytree(seed, bag)
    meta = bag / "metadata.yaml"
    text = (seed / "metadata.yaml").read_bytes()
    rng = random.Random(SEED)
    values = [b"5", b"[x]", b"-1", b"null", b"''", b"{}", b"99999999999999999999", b"/odom", b"/none"]

    def check(data):
        # Besides byte damage, swap a field's value for one of another type.
        lines = data.split(b"\n")
        i = rng.randrange(len(lines))
        if b": " in lines[i] and rng.random() < 0.5:
            lines[i] = lines[i].split(b": ")[0] + b": " + rng.choice(values)
        meta.write_bytes(b"\n".join(lines))
        _check_bag(bag)

    assert fuzz([text], check) > 5


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    pytest.importorskip("hct.dask")
    import cv2

    import hct.dask

    root = tmp_path_factory.mktemp("fuzz_archive")
    (root / "src").mkdir()
    for i, f in enumerate(_frames(4)):
        cv2.imwrite(str(root / "src" / f"f{i}.png"), cv2.resize(f.image, (80, 60)))
    hct.dask.encode_archive([root / "src"], root / "a", settings=hct.Settings(code="grid"), partition_frames=2,
                            progress=False)
    return root / "a"


def test_fuzz_partitions(archive, tmp_path):
    from hct.dask import ArchiveError, index_from_column, read_partition

    seed = sorted(archive.glob("*.parquet"))[0]
    target = tmp_path / seed.name

    def check(data):
        target.write_bytes(data)
        try:
            table = read_partition(str(target), max_rows=2)
            index = index_from_column(table["code"])
        except (ArchiveError, ValueError):  # CodeDecodeError and IncompatibleCodesError are ValueErrors
            return
        assert len(index) == table.num_rows <= 2
        for i in range(len(index)):
            assert hct.Code.from_bytes(bytes(index[i])) == index[i]

    assert fuzz([seed.read_bytes()], check) > 20


def test_fuzz_manifests(archive, tmp_path):
    from hct.dask import ArchiveError, load_manifest
    from hct.dask.manifest import MANIFEST, Manifest

    folder = tmp_path / "a"
    shutil.copytree(archive, folder)
    seed = (archive / MANIFEST).read_bytes()

    def check(data):
        (folder / MANIFEST).write_bytes(data)
        try:
            m = load_manifest(folder)
        except ArchiveError:
            return
        again = Manifest.from_dict(json.loads(json.dumps(m.to_dict())), "again")
        assert again.to_dict() == m.to_dict()
        assert all(m.capacity(p) >= 1 for p in m.partitions)

    assert fuzz([seed], check) > 20
