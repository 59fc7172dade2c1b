"""Runs sharing one archive folder: a shared ``flock`` on the folder for as long as a run
lasts, so that a failed run can tell whether it is alone before it undoes its manifest.

The manifest itself is created exclusively (:func:`hct._atomic.create_atomic`): of two
runs starting together, one writes it and the other compares against it. The lock is
on the folder's own descriptor, so no lock file is ever left behind; the kernel drops
it when a run dies, even by SIGKILL.

Example
-------
>>> import tempfile
>>> with RunLock(tempfile.mkdtemp()) as run:
...     run.alone()
True
"""

from __future__ import annotations

import os

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: runs are not coordinated
    fcntl = None

__all__ = ["RunLock"]


class RunLock:
    """A shared lock on the folder ``out`` (created if missing) for one run."""

    def __init__(self, out: str) -> None:
        self.out = out
        self.created = False
        self._fd = None
        self._locks = fcntl is not None  # False where the file system refuses locks on folders

    def __enter__(self) -> "RunLock":
        # The folder may be removed by a failed run between our open and our lock:
        # then lock the folder that is there now.
        for _ in range(10):
            if not os.path.isdir(self.out):
                try:
                    os.mkdir(self.out)
                    self.created = True
                except FileExistsError:
                    pass
            fd = os.open(self.out, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
            if self._locks:
                try:
                    fcntl.flock(fd, fcntl.LOCK_SH)  # blocks only while a failed run cleans up
                except OSError:  # e.g. NFS without folder locks: runs are then not coordinated
                    self._locks = False
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.out))
            except FileNotFoundError:
                same = False
            if same:
                self._fd = fd
                return self
            os.close(fd)
        raise OSError(f"{self.out}: the folder keeps being replaced while this run starts")

    def alone(self) -> bool:
        """True when no other run holds the folder (this one then holds it exclusively)."""
        if not self._locks:
            return False  # unknown, so never assumed
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # BlockingIOError: another run holds it
            return False
        return True

    def share(self) -> None:
        """Back to the shared lock, after :meth:`alone`."""
        if self._locks:
            fcntl.flock(self._fd, fcntl.LOCK_SH)

    def __exit__(self, *exc) -> None:
        os.close(self._fd)
