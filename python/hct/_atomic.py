"""Atomic file writes: readers see the old file or the new one, never half of one."""

from __future__ import annotations

import os
import re
import secrets
import stat
import time
from collections.abc import Iterable
from contextlib import suppress

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

#: A temporary file left this long by a writer that died is removed by the next write.
STALE_SECONDS = 60.0

_KINDS = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a named pipe"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISDIR, "a folder"),
)


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def resolve_target(path) -> str:
    """The file a write to ``path`` must replace: symlinks followed, checked.

    Raises ``FileNotFoundError`` when the folder does not exist and ``OSError`` when
    the target exists but is not a regular file (a device, pipe, socket or folder):
    replacing ``/dev/null`` or a FIFO with a regular file would break whoever else
    uses it. Call it before long work, so that a bad output path fails first.

    >>> import tempfile, os
    >>> resolve_target(os.path.join(tempfile.mkdtemp(), "new.bin")).endswith("new.bin")
    True
    """
    shown = os.fspath(path)
    real = os.path.realpath(shown)
    folder = os.path.dirname(real)
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"{shown}: folder {folder} does not exist")
    try:
        mode = os.stat(real).st_mode
    except FileNotFoundError:
        return real
    if not stat.S_ISREG(mode):
        raise OSError(f"{shown}: is {_kind(mode)}, not a regular file; refusing to replace it")
    return real


def _clean_stale(folder: str, name: str, older_than: float = STALE_SECONDS) -> None:
    """Remove our own temporary files for ``name`` whose writer is gone (killed).

    A temporary file is stale when it is older than ``older_than`` seconds (default
    :data:`STALE_SECONDS`) and, where ``flock`` exists, nobody holds its lock (a live
    writer does; the kernel drops the lock when a process dies, even by SIGKILL)."""
    pattern = re.compile(rf"\.{re.escape(name)}\.[0-9a-f]{{8}}\.tmp")
    try:
        entries = [e for e in os.scandir(folder) if pattern.fullmatch(e.name)]
    except OSError:
        return
    for entry in entries:
        with suppress(OSError):
            if time.time() - entry.stat(follow_symlinks=False).st_mtime < older_than:
                continue
            fd = os.open(entry.path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
            try:
                if fcntl is not None:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                os.unlink(entry.path)
            finally:
                os.close(fd)


def remove_stale_temporaries(path, *, older_than: float = 0.0) -> None:
    """Remove temporaries of ``path`` left by dead writers, sooner than the next write would.

    For a caller that knows ``path`` is written already, so that no writer of it is
    needed any more (an archive whose partitions are all written): a temporary whose
    ``flock`` is free (and older than ``older_than`` seconds) belonged to a killed
    writer. A live writer holds its lock from just after creating the file; one caught
    in between loses its temporary and fails at the rename, leaving ``path`` as it was.

    >>> import tempfile, os
    >>> remove_stale_temporaries(os.path.join(tempfile.mkdtemp(), "x.bin"))
    """
    folder, name = os.path.split(os.path.realpath(os.fspath(path)))
    _clean_stale(folder, name, older_than)


def write_atomic(path, data: bytes | Iterable[bytes]) -> int:
    """Write ``data`` (bytes or an iterable of byte chunks) to ``path`` atomically.

    The bytes go to a temporary file beside the target, are flushed and fsynced, and
    the file is renamed over the target; on any failure the temporary file is removed
    and an existing file is left as it was. A symlinked ``path`` is written through
    (the file it points to is replaced, the link stays); a target that exists but is
    not a regular file is refused (:func:`resolve_target`). Temporary files left by a
    killed writer are removed. Returns the number of bytes written.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "x.bin")
    >>> write_atomic(p, b"abc")
    3
    """
    real = resolve_target(path)
    folder, name = os.path.split(real)
    _clean_stale(folder, name)
    tmp, written = _write_temporary(folder, name, data)
    try:
        os.replace(tmp, real)
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise
    _sync_folder(folder)
    return written


def create_atomic(path, data: bytes | Iterable[bytes]) -> int:
    """Create ``path`` with ``data`` atomically, only if it does not exist yet.

    As :func:`write_atomic`, but a file already at ``path`` is left alone and
    ``FileExistsError`` raised: of two processes creating one file at once, exactly one
    succeeds, and nobody ever sees the file half written (the finished temporary is
    hard-linked to its name, which fails when the name exists).

    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "x.bin")
    >>> create_atomic(p, b"abc")
    3
    >>> try:
    ...     create_atomic(p, b"other")
    ... except FileExistsError:
    ...     print(open(p, "rb").read())
    b'abc'
    """
    real = resolve_target(path)
    folder, name = os.path.split(real)
    _clean_stale(folder, name)
    tmp, written = _write_temporary(folder, name, data)
    try:
        os.link(tmp, real)
    finally:
        with suppress(OSError):
            os.unlink(tmp)
    _sync_folder(folder)
    return written


def _write_temporary(folder: str, name: str, data) -> tuple[str, int]:
    """A finished, fsynced temporary ``.NAME.<8 hex>.tmp`` in ``folder``, and its size."""
    chunks = [data] if isinstance(data, (bytes, bytearray, memoryview)) else data
    tmp = os.path.join(folder, f".{name}.{secrets.token_hex(4)}.tmp")
    # os.open with 0o666 lets the umask decide the mode, as for a plain open().
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
    written = 0
    try:
        with os.fdopen(fd, "wb") as fh:
            if fcntl is not None:
                # Held until closed: tells _clean_stale that this writer is alive.
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
            for chunk in chunks:
                fh.write(chunk)
                written += len(chunk)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise
    return tmp, written


def _sync_folder(folder: str) -> None:
    # Make the rename itself durable; not possible on every platform / filesystem.
    with suppress(OSError, AttributeError):
        dfd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
