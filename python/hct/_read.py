"""Opening an input file that is read whole: a regular file of bounded size only.

``/dev/zero``, a FIFO or a folder given as a map or results file must be refused at
once, not read until memory runs out (or block forever on open).
"""

from __future__ import annotations

import os
import stat
from typing import BinaryIO

from .limits import MAX_FILE_BYTES


def open_regular(path, error: type[Exception], *, limit: int = MAX_FILE_BYTES) -> tuple[BinaryIO, int]:
    """Open ``path`` for reading in binary; returns the file and its size.

    Raises ``error(message)`` when ``path`` is not a regular file or is larger than
    ``limit`` bytes, and ``FileNotFoundError`` when it does not exist.
    """
    shown = os.fspath(path)
    # stat before open: opening a FIFO would block until someone writes to it.
    _check_regular(shown, os.stat(shown).st_mode, error)
    fh = open(shown, "rb")
    st = os.fstat(fh.fileno())
    try:
        _check_regular(shown, st.st_mode, error)  # it may have been swapped meanwhile
        if st.st_size > limit:
            raise error(f"{shown}: {st.st_size} bytes, more than the limit of {limit} bytes (hct.limits.MAX_FILE_BYTES)")
    except BaseException:
        fh.close()
        raise
    return fh, st.st_size


def _check_regular(shown: str, mode: int, error: type[Exception]) -> None:
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "a device, pipe or socket"
        raise error(f"{shown}: is {kind}, not a regular file")
