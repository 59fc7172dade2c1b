"""Archives of codes on a cluster: ``encode_archive`` (frames -> Parquet) and ``search``.

Needs the optional extra ``pip install 'hull-census[dask]'`` (dask, distributed,
pyarrow); ``import hct`` never imports it.

- :func:`encode_archive` encodes videos, image folders, COLD sequences and bags into a
  Parquet dataset folder, partition by partition, locally or on a
  ``distributed.Client``; killed runs resume where they stopped.
- :func:`search` gives the exact top-k over the whole archive, partition by
  partition, equal to one :class:`hct.Index` over all codes in archive order.
- :func:`read_archive`, :func:`archive_index`, :func:`rows` read it back;
  :func:`index_from_column` builds an index from a Parquet/Arrow column of code bytes.

Example
-------
>>> from hct.dask import encode_archive, search, load_manifest        # doctest: +SKIP
>>> encode_archive(["run1/", "run2/"], "archive/")                    # doctest: +SKIP
>>> settings = load_manifest("archive/").settings                     # doctest: +SKIP
>>> q = next(hct.encode_frames(["query.jpg"], settings)).code         # doctest: +SKIP
>>> search("archive/", [q], k=5).hits(0)                              # doctest: +SKIP
"""

from .._extras import require

require("pyarrow", "dask", "hct.dask (Parquet archives of codes)")
require("dask", "dask", "hct.dask (Parquet archives of codes)")
require("distributed", "dask", "hct.dask (Parquet archives of codes)")

from .archive import DEFAULT_PARTITION_FRAMES, ArchiveMismatchError, ArchiveSummary, encode_archive  # noqa: E402
from .manifest import MANIFEST, Manifest, load_manifest  # noqa: E402
from .partition import SCHEMA, ArchiveError, Partition, index_from_column, read_partition  # noqa: E402
from .reader import archive_index, partition_files, read_archive, rows  # noqa: E402
from .search import Hit, SearchResult, search  # noqa: E402

__all__ = [
    "DEFAULT_PARTITION_FRAMES",
    "MANIFEST",
    "SCHEMA",
    "ArchiveError",
    "ArchiveMismatchError",
    "ArchiveSummary",
    "Hit",
    "Manifest",
    "Partition",
    "SearchResult",
    "archive_index",
    "encode_archive",
    "index_from_column",
    "load_manifest",
    "partition_files",
    "read_archive",
    "read_partition",
    "rows",
    "search",
]
