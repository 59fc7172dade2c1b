"""``search``: exact top-k over a whole archive, one partition index at a time.

Each partition's codes become one :class:`hct.Index` (built from the Parquet column,
no Python object per row) that answers all queries with its own top-k. A partition's
top-k by (distance, row) are its best candidates by (distance, global id) too, since
global ids grow with the row; so the global top-k is among the union of the
partitions' top-k, and sorting that union by (distance, partition, row) gives exactly
what one :class:`hct.Index` over all codes in archive order gives, ties included.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

import hct

from .manifest import load_manifest
from .partition import CODE_COLUMN, ArchiveError, index_from_column, read_partition
from .reader import partition_files, rows

__all__ = ["Hit", "SearchResult", "search"]


@dataclass(frozen=True)
class Hit:
    """One result row: the archive row ``id`` at ``distance`` from the query."""

    id: int
    distance: int
    source: str
    frame: int
    timestamp: float | None
    pose: tuple[float, float, float] | None
    label: str | None
    path: str | None


@dataclass(frozen=True, eq=False)
class SearchResult:
    """Result of :func:`search`.

    Attributes
    ----------
    ids : numpy.ndarray of int64, shape (queries, min(k, rows))
        Global row numbers in archive order, per query best first, ordered by
        (distance, id) as :meth:`hct.Index.search_batch`.
    distances : numpy.ndarray of int64, same shape
    archive : str
        The archive folder (for :meth:`hits` and :meth:`table`).
    """

    ids: np.ndarray
    distances: np.ndarray
    archive: str
    _files: tuple[str, ...]
    _starts: np.ndarray  # first global id of each partition, and the total

    def __len__(self) -> int:
        return len(self.ids)

    def __getitem__(self, query: int) -> list[Hit]:
        """``result[q]``: the hits of query ``q``, as :meth:`hits`."""
        if not isinstance(query, (int, np.integer)) or isinstance(query, bool):
            raise TypeError(f"SearchResult indices are query numbers (int), got {type(query).__name__}")
        return self.hits(int(query))

    def __iter__(self):
        """The hits of each query in turn: ``for hits in result: ...``."""
        return (self.hits(q) for q in range(len(self)))

    def table(self) -> pa.Table:
        """Every hit as a row: query, rank, id, distance and the archive row's columns."""
        nq, k = self.ids.shape
        meta = rows(self.archive, self.ids, list(_META), _files=list(self._files), _starts=self._starts)
        head = pa.table({
            "query": np.repeat(np.arange(nq, dtype=np.int64), k),
            "rank": np.tile(np.arange(k, dtype=np.int64), nq),
            "id": self.ids.ravel(),
            "distance": self.distances.ravel(),
        })
        for name in meta.column_names:
            head = head.append_column(name, meta[name])
        return head

    def hits(self, query: int) -> list[Hit]:
        """The hits of query number ``query``, best first, with their frames' metadata."""
        if not -len(self) <= query < len(self):
            raise IndexError(f"query {query} out of range for {len(self)} queries")
        ids, dists = self.ids[query], self.distances[query]
        meta = rows(self.archive, ids, list(_META), _files=list(self._files), _starts=self._starts).to_pylist()
        out = []
        for i, d, m in zip(ids, dists, meta):
            pose = None if m["pose_x"] is None else (m["pose_x"], m["pose_y"], m["pose_theta"])
            out.append(Hit(int(i), int(d), m["source"], m["frame"], m["timestamp"], pose, m["label"], m["path"]))
        return out


_META = ("source", "frame", "timestamp", "pose_x", "pose_y", "pose_theta", "label", "path")


def search_partition(path: str, queries: list, k: int, max_rows: int | None = None,
                     ) -> tuple[int, np.ndarray, np.ndarray]:
    """One partition's top-k of every query (a worker's task): (rows, ids, distances).
    ``queries`` are codes (pickled to a worker with their query weights, which bytes
    would drop), so every partition ranks as ``Index.search_batch`` does."""
    table = read_partition(path, [CODE_COLUMN], max_rows=max_rows)
    n = table.num_rows
    if n == 0:
        return 0, np.zeros((len(queries), 0), np.int64), np.zeros((len(queries), 0), np.int64)
    try:
        index = index_from_column(table[CODE_COLUMN])
    except ValueError as exc:
        raise ArchiveError(f"{path}: corrupt code column ({exc})") from None
    try:
        ids, dists = index.search_batch(list(queries), k)
    except hct.IncompatibleCodesError as exc:
        raise ArchiveError(f"{path}: holds codes of other parameters than the archive's ({exc})") from None
    return n, np.asarray(ids, np.int64), np.asarray(dists, np.int64)


def _merge(best, part: int, ids: np.ndarray, dists: np.ndarray, k: int):
    """Keep the k best of (distance, partition, row) per query."""
    parts = np.full(ids.shape, part, np.int64)
    if best is not None:
        dists = np.concatenate([best[0], dists], axis=1)
        parts = np.concatenate([best[1], parts], axis=1)
        ids = np.concatenate([best[2], ids], axis=1)
    order = np.lexsort((ids, parts, dists), axis=-1)[:, :k]
    take = lambda a: np.take_along_axis(a, order, axis=1)  # noqa: E731
    return take(dists), take(parts), take(ids)


def _check_queries(queries, kind: str) -> list:
    if isinstance(queries, hct.Code) or not hasattr(queries, "__iter__"):
        raise TypeError("queries must be a list of hct.Code (wrap a single code in a list: [code])")
    out = []
    for i, q in enumerate(queries):
        if not isinstance(q, hct.Code):
            raise TypeError(f"query {i}: expected an hct.Code, got {type(q).__name__}")
        if q.kind != kind:
            raise hct.IncompatibleCodesError(f"query {i} is a {q.kind} code, but the archive holds {kind} codes")
        out.append(q)
    return out


def search(archive, queries, k: int, *, client=None) -> SearchResult:
    """Exact top-``k`` of every query over the whole archive.

    Parameters
    ----------
    archive : path
        A folder written by :func:`hct.dask.encode_archive` (finished).
    queries : list of hct.Code
        Codes of the archive's kind and parameters (encode images with the archive's
        settings: ``hct.dask.load_manifest(archive).settings``).
    k : int
        Hits per query (fewer when the archive has fewer rows).
    client : distributed.Client, optional
        Scan the partitions as tasks on this cluster (the archive at the same path
        on every worker); without it, one after the other here.

    Returns
    -------
    SearchResult
        ``ids`` (global rows in archive order) and ``distances``, equal to
        ``hct.dask.archive_index(archive).search_batch(queries, k)``, ties included;
        ``.hits(q)`` / ``.table()`` add each hit's source, frame, timestamp, pose, label.

    Raises
    ------
    ArchiveError
        An unfinished archive, or a corrupt partition (truncated file, wrong columns,
        undecodable code): the message names the file.
    hct.IncompatibleCodesError
        A query of another kind or other parameters than the archive's codes.

    Example
    -------
    >>> from hct.dask import search, load_manifest                          # doctest: +SKIP
    >>> settings = load_manifest("archive/").settings                       # doctest: +SKIP
    >>> q = hct.encode_frames(["query.jpg"], settings).__next__().code      # doctest: +SKIP
    >>> result = search("archive/", [q], k=5)                               # doctest: +SKIP
    >>> [(h.source, h.frame, h.distance) for h in result.hits(0)]           # doctest: +SKIP
    """
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
        raise ValueError(f"k must be an int >= 0, got {k!r}")
    k = int(k)
    archive = os.path.abspath(os.fspath(archive))
    manifest = load_manifest(archive)
    files = partition_files(archive, manifest=manifest)
    qcodes = _check_queries(queries, manifest.settings.code)
    counts = [0] * len(files)
    best = None
    empty = np.zeros((len(qcodes), 0), np.int64)
    caps = [manifest.capacity(p) for p in manifest.partitions]
    if client is None:
        results = ((p, search_partition(f, qcodes, k, caps[p])) for p, f in enumerate(files))
    else:
        results = _client_results(client, files, qcodes, k, caps)
    for p, (n, ids, dists) in results:
        counts[p] = n
        best = _merge(best, p, ids, dists, k)
    starts = np.concatenate([[0], np.cumsum(counts, dtype=np.int64)])
    if best is None:
        return SearchResult(empty, empty, archive, tuple(files), starts)
    dists, parts, ids = best
    return SearchResult(starts[parts] + ids, dists, archive, tuple(files), starts)


def _client_results(client, files, queries, k, caps):
    from distributed import as_completed

    # The queries are small (a few hundred bytes each, with a grid query's weights): sent with every task.
    futures = {client.submit(search_partition, f, queries, k, caps[p], pure=False): p for p, f in enumerate(files)}
    try:
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
    except BaseException:
        client.cancel(list(futures))
        raise
