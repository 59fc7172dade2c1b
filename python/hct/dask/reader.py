"""Reading a finished archive in archive order: its rows, its codes, the rows of given ids.

Archive order: partitions in manifest order (which is also file name order), rows in
file order. Row ``i`` of :func:`read_archive` is id ``i`` of :func:`hct.dask.search`.

Example
-------
>>> table = read_archive("archive/", columns=["source", "frame"])   # doctest: +SKIP
>>> index = archive_index("archive/")                                # doctest: +SKIP
>>> index.search(query, 5)          # the same hits as hct.dask.search("archive/", [query], 5)  # doctest: +SKIP
"""

from __future__ import annotations

import os

import numpy as np
import pyarrow as pa

import hct

from .manifest import load_manifest
from .partition import CODE_COLUMN, SCHEMA, ArchiveError, _metadata, index_from_column, read_partition

__all__ = ["archive_index", "partition_files", "read_archive", "rows"]


def partition_files(archive, *, manifest=None) -> list[str]:
    """Paths of the archive's partition files in archive order; refuses an unfinished archive.

    ``manifest``: the archive's manifest, when the caller has read it already.
    """
    archive = os.fspath(archive)
    manifest = manifest if manifest is not None else load_manifest(archive)
    files = [os.path.join(archive, p.file) for p in manifest.partitions]
    missing = [f for f in files if not os.path.lexists(f)]  # a FIFO is refused when read, by name
    if missing:
        raise ArchiveError(f"{archive}: unfinished archive, {len(missing)} of {len(files)} partitions missing "
                           f"(first: {missing[0]}); re-run encode_archive with the same arguments")
    return files


def read_archive(archive, columns: list[str] | None = None) -> pa.Table:
    """All rows of an archive (or some ``columns``), in archive order, every file checked."""
    manifest = load_manifest(archive)
    tables = [read_partition(f, columns, max_rows=manifest.capacity(p))
              for f, p in zip(partition_files(archive, manifest=manifest), manifest.partitions)]
    schema = SCHEMA if columns is None else pa.schema([SCHEMA.field(c) for c in columns])
    return pa.concat_tables([t.cast(schema) for t in tables]) if tables else schema.empty_table()


def archive_index(archive) -> hct.Index:
    """One :class:`hct.Index` over every code of the archive, ids in archive order.

    Holds all codes in memory; :func:`hct.dask.search` scans partition by partition instead.
    """
    table = read_archive(archive, [CODE_COLUMN])
    try:
        return index_from_column(table[CODE_COLUMN])
    except ValueError as exc:  # a bad code or codes of other parameters: name the partition
        first = None
        for f in partition_files(archive):
            try:
                ix = index_from_column(read_partition(f, [CODE_COLUMN])[CODE_COLUMN])
            except ValueError as inner:
                raise ArchiveError(f"{f}: {inner}") from None
            if len(ix):
                code = ix[0]
                if first is None:
                    first = (code.kind, code.params)
                elif (code.kind, code.params) != first:
                    raise ArchiveError(f"{f}: holds {code.kind} codes with parameters {code.params}, the archive's "
                                       f"first partition {first[0]} codes with {first[1]}") from None
        raise ArchiveError(f"{os.fspath(archive)}: {exc}") from None


def rows(archive, ids, columns: list[str] | None = None, *, _files: list[str] | None = None,
         _starts: np.ndarray | None = None) -> pa.Table:
    """The rows with global ``ids`` (archive order), in the order of ``ids``.

    Only the partitions holding them are read (and every partition's footer, for the
    row counts, unless a search already knows them).
    """
    files = _files if _files is not None else partition_files(archive)
    ids = np.asarray(ids, dtype=np.int64).ravel()
    if _starts is None:
        counts = np.array([_metadata(f).num_rows for f in files], dtype=np.int64)
        _starts = np.concatenate([[0], np.cumsum(counts)])
    starts = _starts
    total = int(starts[-1])
    if ids.size and (ids.min() < 0 or ids.max() >= total):
        bad = ids[(ids < 0) | (ids >= total)][0]
        raise IndexError(f"id {bad} outside the archive's {total} rows")
    schema = SCHEMA if columns is None else pa.schema([SCHEMA.field(c) for c in columns])
    part = np.searchsorted(starts, ids, side="right") - 1
    pieces, order = [], []
    for p in np.unique(part):
        which = np.flatnonzero(part == p)
        table = read_partition(files[p], columns).cast(schema)
        pieces.append(table.take(pa.array(ids[which] - starts[p])))
        order.append(which)
    if not pieces:
        return schema.empty_table()
    joined = pa.concat_tables(pieces)
    back = np.empty(ids.size, dtype=np.int64)
    back[np.concatenate(order)] = np.arange(ids.size)
    return joined.take(pa.array(back))
