"""hct.dask: Parquet archives of codes on a Dask cluster (encode_archive, search, the CLI),
on a real LocalCluster of two worker processes and on rendered demo frames."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import pytest

pytest.importorskip("pyarrow", reason="hct.dask needs pyarrow: pip install 'hull-census[dask]'")
pytest.importorskip("distributed", reason="hct.dask needs dask.distributed: pip install 'hull-census[dask]'")

import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
import pyarrow.dataset as pads  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402
from distributed.diagnostics.plugin import WorkerPlugin  # noqa: E402

import hct  # noqa: E402
import hct.dask as hd  # noqa: E402
from cli_run import run  # noqa: E402
from hct.pipeline import Settings, encode_frames  # noqa: E402
from hct.synth import FloorPlan, Lighting, Tour, render_tour, write_sequence  # noqa: E402

PYTHON_DIR = str(Path(hct.__file__).resolve().parent.parent)

# --------------------------------------------------------------------------- inputs


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    """A COLD sequence (timestamps, poses, labels) and a plain folder that repeats some of
    its frames (so that searches have exact ties, inside and across partitions and
    sources) and holds one undecodable file."""
    root = tmp_path_factory.mktemp("dask-inputs")
    plan = FloorPlan.generate(seed=3)
    cold = root / "cold"
    paths = write_sequence(render_tour(plan, Tour.mapping(plan, frames=24), size=(128, 96),
                                       lighting=Lighting.day(), seed=1), cold)
    dups = root / "dups"
    dups.mkdir()
    for i, j in enumerate([0, 1, 0, 2, 1, 0, 3, 0, 2, 5, 0, 1]):
        shutil.copy(paths[j], dups / f"img{i:02d}.jpg")
    (dups / "img12.jpg").write_bytes(b"not a jpeg at all")
    return [str(cold), str(dups)]


def frame_set(table: pa.Table) -> list[tuple[str, int]]:
    return sorted(zip(table["source"].to_pylist(), table["frame"].to_pylist()))


def expected_frames(sources) -> list[tuple[str, int]]:
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hct.FrameSkippedWarning)
        for s in sources:
            out += [(os.path.abspath(s), f.index) for f in hct.read_sequence(s)]
    return sorted(out)


@pytest.fixture(scope="module")
def client():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def serial_archive(sources, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "arch"
    summary = hd.encode_archive(sources, out, partition_frames=5, progress=False)
    return out, summary


def no_temporaries(folder) -> list[str]:
    return sorted(p.name for p in Path(folder).iterdir() if p.name.endswith(".tmp"))


# --------------------------------------------------------------------------- import


def test_import_hct_stays_light():
    code = "import sys, hct; print(sorted(m for m in ('dask', 'distributed', 'pyarrow') if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": PYTHON_DIR})
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


@pytest.mark.parametrize("missing", ["pyarrow", "distributed"])
def test_missing_extra_names_pip_install(missing):
    code = textwrap.dedent(f"""
        import sys
        sys.modules[{missing!r}] = None   # as if not installed
        try:
            import hct.dask
        except ImportError as e:
            print(type(e).__name__, e)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": PYTHON_DIR})
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("MissingExtraError"), r.stdout
    assert "pip install 'hull-census[dask]'" in r.stdout and repr(missing) in r.stdout


# --------------------------------------------------------------------------- archive


def test_archive_rows_partitions_and_manifest(sources, serial_archive):
    out, summary = serial_archive
    want = expected_frames(sources)
    table = hd.read_archive(out)
    assert table.schema.equals(hd.SCHEMA, check_metadata=False)
    assert frame_set(table) == want and table.num_rows == len(want) == summary.frames
    assert summary.frames_skipped == 1  # the undecodable file of the second source
    manifest = hd.load_manifest(out)
    # 24 frames in 5s and 13 files in 5s: 5 + 3 partitions, named by source and range.
    assert [p.file for p in manifest.partitions] == [
        "s0000-0000000000-0000000005.parquet", "s0000-0000000005-0000000010.parquet",
        "s0000-0000000010-0000000015.parquet", "s0000-0000000015-0000000020.parquet",
        "s0000-0000000020-end.parquet",
        "s0001-0000000000-0000000005.parquet", "s0001-0000000005-0000000010.parquet",
        "s0001-0000000010-end.parquet"]
    assert summary.partitions == summary.written == 8 and summary.skipped == 0
    assert manifest.sources == tuple(os.path.abspath(s) for s in sources)
    # The ring the polar codes used is recorded, with the image size it belongs to.
    assert manifest.settings.mask is not None and manifest.settings.image_size == (128, 96)
    # Archive order = file name order, so pyarrow's own reading of the folder agrees.
    assert pads.dataset(out, format="parquet").to_table().equals(table.replace_schema_metadata(None))
    # Metadata of the COLD source, nulls for the plain folder.
    first = table.slice(0, 1).to_pylist()[0]
    assert first["label"] == "corridor" and first["timestamp"] == 0.0 and first["pose_x"] == pytest.approx(0.8)
    last = table.slice(table.num_rows - 1, 1).to_pylist()[0]
    assert last["label"] is None and last["timestamp"] is None and last["pose_x"] is None
    assert last["path"].endswith("img11.jpg") and last["frame"] == 11


@pytest.mark.parametrize("kind", ["polar", "grid", "panorama", "hull"])
def test_every_kind_archives_the_pipelines_codes(sources, tmp_path, kind):
    settings = Settings(code=kind)
    summary = hd.encode_archive(sources[0], tmp_path / kind, settings=settings, partition_frames=7,
                                stride=2, start=1, progress=False)
    table = hd.read_archive(tmp_path / kind)
    manifest = hd.load_manifest(tmp_path / kind)
    assert manifest.settings.code == kind
    # The same codes as one pass of the pipeline over the same frames with the archive's settings.
    ref = list(encode_frames(hct.read_sequence(sources[0], stride=2, start=1), manifest.settings))
    assert table["frame"].to_pylist() == [fc.index for fc in ref] == list(range(1, 24, 2))
    assert table["code"].to_pylist() == [bytes(fc.code) for fc in ref]
    assert table["label"].to_pylist() == [fc.label for fc in ref]
    assert all(hct.Code.from_bytes(b).kind == kind for b in table["code"].to_pylist())
    assert summary.partitions == 2 and summary.frames == 12


def test_cluster_archive_equals_serial(sources, serial_archive, client, tmp_path):
    out, _ = serial_archive
    summary = hd.encode_archive(sources, tmp_path / "c", client=client, partition_frames=5, progress=False)
    assert summary.written == 8 and summary.frames == hd.read_archive(out).num_rows
    assert sorted(os.listdir(tmp_path / "c")) == sorted(os.listdir(out))
    for name in os.listdir(out):
        if name.endswith(".parquet"):
            assert pq.read_table(tmp_path / "c" / name).equals(pq.read_table(out / name)), name
    assert hd.load_manifest(tmp_path / "c").to_dict()["settings"] == hd.load_manifest(out).to_dict()["settings"]


def test_cluster_hull_archive_equals_serial(sources, client, tmp_path):
    settings = Settings(code="hull", detector="orb", layers=3)
    a = hd.encode_archive(sources[1], tmp_path / "a", settings=settings, partition_frames=4, progress=False)
    b = hd.encode_archive(sources[1], tmp_path / "b", settings=settings, partition_frames=4, client=client,
                          progress=False)
    assert a.frames == b.frames == 12 and a.partitions == b.partitions == 4
    assert hd.read_archive(tmp_path / "a").equals(hd.read_archive(tmp_path / "b"))


def test_rerun_skips_finished_partitions(sources, serial_archive, tmp_path):
    out, _ = serial_archive
    copy = tmp_path / "arch"
    shutil.copytree(out, copy)
    before = {n: (copy / n).stat().st_mtime_ns for n in os.listdir(copy)}
    (copy / "s0001-0000000005-0000000010.parquet").unlink()
    summary = hd.encode_archive(sources, copy, partition_frames=5, progress=False)
    assert (summary.written, summary.skipped, summary.frames_written) == (1, 7, 5)
    assert hd.read_archive(copy).equals(hd.read_archive(out))
    after = {n: (copy / n).stat().st_mtime_ns for n in os.listdir(copy)}
    # The manifest and the other partitions are left alone.
    assert {n for n in before if before[n] != after.get(n)} == {"s0001-0000000005-0000000010.parquet"}
    again = hd.encode_archive(sources, copy, partition_frames=5, progress=False)
    assert (again.written, again.skipped, again.frames) == (0, 8, summary.frames)


def test_other_arguments_are_refused(sources, serial_archive, tmp_path):
    out, _ = serial_archive
    listing = sorted(os.listdir(out))
    # The archive was asked for code='auto' (which chose polar): the request is what is compared.
    with pytest.raises(hd.ArchiveMismatchError, match="code: archive 'auto', now 'grid'"):
        hd.encode_archive(sources, out, settings=Settings(code="grid"), partition_frames=5, progress=False)
    with pytest.raises(hd.ArchiveMismatchError, match="partition frames"):
        hd.encode_archive(sources, out, partition_frames=6, progress=False)
    with pytest.raises(hd.ArchiveMismatchError, match="sources"):
        hd.encode_archive(sources[:1], out, partition_frames=5, progress=False)
    with pytest.raises(hd.ArchiveMismatchError, match="read options"):
        hd.encode_archive(sources, out, partition_frames=5, stride=2, progress=False)
    assert sorted(os.listdir(out)) == listing
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(hd.ArchiveError, match="not an hct archive; refusing"):
        hd.encode_archive(sources, other, progress=False)
    assert os.listdir(other) == ["notes.txt"]
    with pytest.raises(TypeError, match="arrays cannot be archived"):
        hd.encode_archive([np.zeros((8, 8), np.uint8)], tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="t_start= is not supported"):
        hd.encode_archive(sources, tmp_path / "x", t_start=1.0, progress=False)
    with pytest.raises(ValueError, match="given twice"):
        hd.encode_archive([sources[0], sources[0]], tmp_path / "x", progress=False)
    with pytest.raises(FileNotFoundError, match="no/such"):
        hd.encode_archive(str(tmp_path / "no/such"), tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="partition_frames"):
        hd.encode_archive(sources, tmp_path / "x", partition_frames=0, progress=False)
    assert not (tmp_path / "x").exists()


# --------------------------------------------------------------------------- search


def brute_force(table: pa.Table, queries, k):
    """(distance, id) sorted, from hct.distance over every row: independent of any Index."""
    codes = [hct.Code.from_bytes(b) for b in table["code"].to_pylist()]
    ids, dists = [], []
    for q in queries:
        pairs = sorted((hct.distance(q, c), i) for i, c in enumerate(codes))[:k]
        ids.append([i for _, i in pairs])
        dists.append([d for d, _ in pairs])
    return np.array(ids, np.int64), np.array(dists, np.int64)


@pytest.fixture(scope="module")
def queries(serial_archive):
    out, _ = serial_archive
    index = hd.archive_index(out)
    # Frame 0 is in the archive 6 times (1 + 5 copies), frame 1 4 times: exact ties.
    return [index[0], index[1], index[17], index[30]]


@pytest.mark.parametrize("k", [0, 1, 7, 12, 100])
def test_search_equals_one_index_ties_included(serial_archive, queries, k):
    out, _ = serial_archive
    table = hd.read_archive(out)
    result = hd.search(out, queries, k)
    one = hct.Index([hct.Code.from_bytes(b) for b in table["code"].to_pylist()])
    ids, dists = one.search_batch(queries, k)
    np.testing.assert_array_equal(result.ids, ids)
    np.testing.assert_array_equal(result.distances, dists)
    bf_ids, bf_dists = brute_force(table, queries, k)
    np.testing.assert_array_equal(result.ids, bf_ids)
    np.testing.assert_array_equal(result.distances, bf_dists)
    assert result.ids.shape == (len(queries), min(k, table.num_rows))
    if k >= 7:
        # The ties are real: six rows at distance 0 from the first query, spread over
        # partitions of both sources, in id order.
        assert list(result.distances[0][:6]) == [0] * 6 and result.distances[0][6] > 0
        zero = result.ids[0][:6]
        assert list(zero) == sorted(zero)
        assert len({table["source"][int(i)].as_py() for i in zero}) == 2


def test_search_on_the_cluster_equals_local(serial_archive, queries, client):
    out, _ = serial_archive
    local = hd.search(out, queries, 9)
    remote = hd.search(out, queries, 9, client=client)
    np.testing.assert_array_equal(local.ids, remote.ids)
    np.testing.assert_array_equal(local.distances, remote.distances)


def test_a_weighted_query_ranks_as_the_index_ranks_it(sources, client, tmp_path):
    # A grid code made from an image carries query weights; bytes do not. The archive
    # search must weigh it as Index.search_batch does, here and on the workers.
    out = tmp_path / "grid"
    hd.encode_archive(sources[0], out, settings=Settings(code="grid"), partition_frames=7, progress=False)
    settings = hd.load_manifest(out).settings
    img = next(iter(hct.read_sequence(sources[0], stop=1))).image
    noisy = np.clip(img + np.random.default_rng(0).normal(0, 25, img.shape), 0, 255).astype(np.uint8)
    q = next(iter(encode_frames([noisy], settings))).code
    assert q.weighted
    index = hd.archive_index(out)
    ids, dists = index.search_batch([q], 5)
    assert list(dists[0]) == sorted(hct.query_distance(q, index[int(i)]) for i in ids[0])
    for result in (hd.search(out, [q], 5), hd.search(out, [q], 5, client=client)):
        np.testing.assert_array_equal(result.ids, ids)
        np.testing.assert_array_equal(result.distances, dists)
    plain = hd.search(out, [q.without_weights()], 5)
    assert plain.distances[0][0] == hct.distance(q, index[int(plain.ids[0][0])]) < dists[0][0]


def test_hits_carry_the_rows_metadata(serial_archive, queries):
    out, _ = serial_archive
    table = hd.read_archive(out).to_pylist()
    result = hd.search(out, queries, 8)
    for q in range(len(queries)):
        hits = result.hits(q)
        assert [h.id for h in hits] == list(result.ids[q])
        assert [h.distance for h in hits] == list(result.distances[q])
        for h in hits:
            row = table[h.id]
            assert (h.source, h.frame, h.timestamp, h.label, h.path) == (
                row["source"], row["frame"], row["timestamp"], row["label"], row["path"])
            assert h.pose == (None if row["pose_x"] is None else (row["pose_x"], row["pose_y"], row["pose_theta"]))
    t = result.table()
    assert t.num_rows == result.ids.size and t["id"].to_pylist() == list(result.ids.ravel())
    assert t["frame"].to_pylist() == [table[i]["frame"] for i in result.ids.ravel()]


def test_search_result_is_a_sequence_of_each_querys_hits(serial_archive, queries):
    out, _ = serial_archive
    result = hd.search(out, queries, 3)
    as_list = list(result)
    assert len(as_list) == len(result) == len(queries)
    assert [[h.id for h in hits] for hits in as_list] == [list(r) for r in result.ids]
    assert [h.id for h in result[-1]] == [h.id for h in result.hits(len(queries) - 1)]
    with pytest.raises(IndexError):
        result[len(queries)]
    with pytest.raises(TypeError):
        result["0"]


def test_search_refuses_bad_queries(serial_archive):
    out, _ = serial_archive
    grid = hct.encode_image(np.zeros((48, 64), np.uint8), kind="grid")
    with pytest.raises(hct.IncompatibleCodesError, match="grid code"):
        hd.search(out, [grid], 3)
    with pytest.raises(TypeError, match="wrap a single code"):
        hd.search(out, grid, 3)
    with pytest.raises(ValueError, match="k must be"):
        hd.search(out, [], -1)


# --------------------------------------------------------------------------- corruption


def damaged_copy(out, tmp_path, name="s0000-0000000005-0000000010.parquet"):
    copy = tmp_path / "arch"
    shutil.copytree(out, copy)
    return copy, copy / name


def test_truncated_partition_is_refused_naming_the_file(sources, serial_archive, queries, tmp_path, client):
    out, _ = serial_archive
    copy, bad = damaged_copy(out, tmp_path)
    data = bad.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    for c in (None, client):
        with pytest.raises(hd.ArchiveError, match=str(bad)):
            hd.search(copy, queries, 3, client=c)
    with pytest.raises(hd.ArchiveError, match=str(bad)):
        hd.encode_archive(sources, copy, partition_frames=5, progress=False)
    with pytest.raises(hd.ArchiveError, match=str(bad)):
        hd.read_archive(copy)


def test_wrong_schema_is_refused_naming_the_file(serial_archive, queries, tmp_path):
    out, _ = serial_archive
    copy, bad = damaged_copy(out, tmp_path)
    pq.write_table(pa.table({"code": pa.array([b"x"], pa.binary()), "frame": [0]}), bad)
    with pytest.raises(hd.ArchiveError, match=f"{bad}: not an hct archive partition"):
        hd.search(copy, queries, 3)


def test_undecodable_code_is_refused_naming_file_and_row(serial_archive, queries, tmp_path, client):
    out, _ = serial_archive
    copy, bad = damaged_copy(out, tmp_path)
    table = pq.read_table(bad)
    codes = table["code"].to_pylist()
    codes[3] = codes[3][:-5]  # a code cut short
    pq.write_table(table.set_column(0, hd.SCHEMA.field("code"), pa.array(codes, pa.binary())), bad)
    for c in (None, client):
        with pytest.raises(hd.ArchiveError, match=f"{bad}: corrupt code column.*code 3 of the packed buffer"):
            hd.search(copy, queries, 3, client=c)


def test_unfinished_and_foreign_archives_are_refused(serial_archive, queries, tmp_path):
    out, _ = serial_archive
    copy, bad = damaged_copy(out, tmp_path)
    bad.unlink()
    with pytest.raises(hd.ArchiveError, match="unfinished archive, 1 of 8 partitions missing"):
        hd.search(copy, queries, 3)
    with pytest.raises(hd.ArchiveError, match="not an hct archive"):
        hd.search(tmp_path, queries, 3)
    (copy / hd.MANIFEST).write_text("{not json")
    with pytest.raises(hd.ArchiveError, match="not valid JSON"):
        hd.search(copy, queries, 3)


# --------------------------------------------------------------------------- kills


class KillOnFirstEncode(WorkerPlugin):
    """Kills the worker process running the first partition task (once: a marker file)."""

    def __init__(self, marker: str):
        self.marker = marker

    def transition(self, key, start, finish, **kwargs):
        if finish == "executing" and str(key).startswith("hct-encode") and not os.path.exists(self.marker):
            with open(self.marker, "w") as fh:
                fh.write(str(os.getpid()))
            os._exit(1)


def test_killed_worker_loses_and_duplicates_nothing(sources, client, tmp_path):
    import cloudpickle

    # The plugin travels by value, so that the workers need not import this test module.
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    marker = tmp_path / "killed"
    out = tmp_path / "arch"
    client.register_plugin(KillOnFirstEncode(str(marker)), name="kill-once")
    try:
        try:
            first = hd.encode_archive(sources, out, client=client, partition_frames=3, progress=False)
        except Exception as exc:  # the scheduler may give up on the task (KilledWorker)
            first = exc
        assert marker.exists(), "the plugin never killed a worker"
        summary = hd.encode_archive(sources, out, client=client, partition_frames=3, progress=False)
    finally:
        client.unregister_worker_plugin("kill-once")
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    want = expected_frames(sources)
    table = hd.read_archive(out)
    assert frame_set(table) == want and table.num_rows == len(want)   # every frame exactly once
    assert summary.frames == len(want) and summary.partitions == 8 + 5
    if not isinstance(first, Exception):  # the scheduler re-ran the lost task on the other worker
        assert first.frames == len(want) and summary.written == 0
    assert no_temporaries(out) == []
    client.wait_for_workers(2, timeout=60)


KILL_SCRIPT = """
import sys, hct.dask
hct.dask.encode_archive(sys.argv[2:], sys.argv[1], settings=hct.Settings(code="hull"), partition_frames=1,
                        progress=False)
"""


def test_sigkilled_local_run_resumes(sources, tmp_path):
    out = tmp_path / "arch"
    env = {**os.environ, "PYTHONPATH": PYTHON_DIR}
    proc = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT, str(out), *sources], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    done = []
    while time.monotonic() < deadline and proc.poll() is None:
        done = sorted(out.glob("*.parquet")) if out.exists() else []
        if len(done) >= 3:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    total = len(hd.load_manifest(out).partitions)
    finished = len(list(out.glob("*.parquet")))
    assert 3 <= finished < total, (finished, total)
    summary = hd.encode_archive(sources, out, settings=Settings(code="hull"), partition_frames=1, progress=False)
    assert summary.skipped == finished and summary.written == total - finished
    want = expected_frames(sources)
    table = hd.read_archive(out)
    assert frame_set(table) == want and summary.frames == len(want)
    assert no_temporaries(out) == []
    assert pads.dataset(out, format="parquet").count_rows() == len(want)


# --------------------------------------------------------------------------- index_from_column


def test_index_from_column_slices_chunks_and_bad_rows(serial_archive):
    out, _ = serial_archive
    table = hd.read_archive(out)
    codes = table["code"].to_pylist()
    q = hct.Code.from_bytes(codes[0])
    ref = hct.Index([hct.Code.from_bytes(b) for b in codes])
    arr = table["code"].combine_chunks()
    large = arr.cast(pa.large_binary())
    for col in (arr, large, pa.chunked_array([arr.slice(0, 7), arr.slice(7)]),
                pa.chunked_array([large.slice(0, 0), large.slice(0, 11), large.slice(11)])):
        index = hd.index_from_column(col)
        assert len(index) == len(codes)
        for got, want in zip(index.search(q, 10), ref.search(q, 10)):
            np.testing.assert_array_equal(got, want)
    sliced = hd.index_from_column(arr.slice(5, 9))
    assert len(sliced) == 9 and all(sliced[i] == hct.Code.from_bytes(codes[5 + i]) for i in range(9))
    assert len(hd.index_from_column(pa.array([], pa.binary()))) == 0
    with pytest.raises(ValueError, match="row 2"):
        hd.index_from_column(pa.array(codes[:2] + [None] + codes[3:5], pa.binary()))
    with pytest.raises(hct.CodeDecodeError, match="code 1 of the packed buffer"):
        hd.index_from_column(pa.array([codes[0], codes[1], b"\x00\x01junk", codes[2]], pa.binary()).slice(1))
    with pytest.raises(TypeError, match="binary column"):
        hd.index_from_column(pa.array([1, 2, 3]))


# --------------------------------------------------------------------------- CLI


def assert_one_line_error(rc, err, *words):
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("hct: error: "), err
    for w in words:
        assert w in lines[0], (w, err)


@pytest.mark.parametrize("cmd", ["archive", "search"])
def test_cli_help_has_examples(capsys, cmd):
    rc, out, _ = run(capsys, cmd, "--help")
    assert rc == 0 and "example:" in out and f"hct {cmd}" in out and "hull-census[dask]" in out
    assert "--scheduler" in out


def test_cli_round_trip(sources, client, tmp_path, capsys):
    out = tmp_path / "arch"
    rc, _, err = run(capsys, "-q", "archive", *sources, "-o", out, "--partition-frames", "6", "--code", "grid",
                     "--scheduler", client.scheduler.address)
    assert rc == 0, err
    manifest = hd.load_manifest(out)
    assert manifest.settings.code == "grid" and manifest.partition_frames == 6
    assert frame_set(hd.read_archive(out)) == expected_frames(sources)
    rc, _, err = run(capsys, "archive", *sources, "-o", out, "--partition-frames", "6", "--code", "grid")
    assert rc == 0 and "0 written, 7 already done" in err, err
    query = sorted(Path(sources[0], "omni_cam").iterdir())[0]
    rc, text, err = run(capsys, "search", out, query, sources[1] + "/img03.jpg", "-k", "7",
                        "--json", tmp_path / "hits.json")
    assert rc == 0, err
    records = json.loads((tmp_path / "hits.json").read_text())
    codes = [next(iter(encode_frames([str(p)], manifest.settings))).code for p in (query, sources[1] + "/img03.jpg")]
    result = hd.search(out, codes, 7)
    assert [[h["id"] for h in r["hits"]] for r in records] == result.ids.tolist()
    assert [[h["distance"] for h in r["hits"]] for r in records] == result.distances.tolist()
    assert records[0]["hits"][0]["label"] == "corridor" and records[0]["hits"][0]["frame"] == 0
    # The text table: one block per query, a line per hit with source and frame.
    blocks = text.split("query ")[1:]
    assert len(blocks) == 2
    for block, rec in zip(blocks, records):
        lines = block.splitlines()[2:]
        assert len(lines) == 7
        for line, h in zip(lines, rec["hits"]):
            rank, dist, source, frame = line.split()[:4]
            assert (int(dist), source, int(frame)) == (h["distance"], h["source"], h["frame"])
    rc, text, _ = run(capsys, "search", out, query, "-k", "2", "--json", "-", "--scheduler", client.scheduler.address)
    assert rc == 0 and json.loads(text)[0]["hits"] == records[0]["hits"][:2]


def test_cli_bad_input_exits_2(sources, serial_archive, tmp_path, capsys):
    out, _ = serial_archive
    rc, _, err = run(capsys, "archive", tmp_path / "nope", "-o", tmp_path / "a")
    assert_one_line_error(rc, err, "nope", "no such file")
    rc, _, err = run(capsys, "archive", sources[0], "-o", tmp_path / "a", "--partition-frames", "0")
    assert_one_line_error(rc, err, "--partition-frames")
    rc, _, err = run(capsys, "archive", *sources, "-o", out, "--code", "grid", "--partition-frames", "5")
    assert_one_line_error(rc, err, "other settings")
    rc, _, err = run(capsys, "search", tmp_path, sources[1] + "/img00.jpg")
    assert_one_line_error(rc, err, "not an hct archive")
    rc, _, err = run(capsys, "search", out, tmp_path / "none.jpg")
    assert_one_line_error(rc, err, "none.jpg")
    rc, _, err = run(capsys, "search", out, sources[1] + "/img12.jpg")
    assert_one_line_error(rc, err, "img12.jpg", "not a readable image")
    rc, _, err = run(capsys, "search", out, sources[1] + "/img00.jpg", "-k", "-3")
    assert_one_line_error(rc, err, "-k")


# --------------------------------------------------------------------------- docstrings


@pytest.mark.parametrize("name", ["hct.dask.partition", "hct.dask.manifest", "hct.dask.archive",
                                  "hct.dask.reader", "hct.dask.search", "hct.dask"])
def test_docstring_examples(name, tmp_path, monkeypatch):
    import doctest
    import importlib

    monkeypatch.chdir(tmp_path)
    module = importlib.import_module(name)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = doctest.DocTestFinder(exclude_empty=True).find(module, name, extraglobs={"hct": hct, "np": np})
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} docstring examples failed in {name}"
    assert sum(len(t.examples) for t in tests) > 0
