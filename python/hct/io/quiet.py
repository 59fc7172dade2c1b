"""Silencing libjpeg's own messages ("Corrupt JPEG data: 3 extraneous bytes before
marker 0xda"), which it prints with C ``fprintf(stderr, ...)``, past OpenCV's log level.

While any decode is running, the C library's ``stderr`` stream points at
``/dev/null``. File descriptor 2 is left alone, so Python's own ``sys.stderr`` (the
warnings naming skipped frames, progress bars) is never affected. Where the C
library has no ``stderr`` symbol to swap (not glibc), this does nothing.

>>> with c_stderr_silenced():
...     pass
"""

from __future__ import annotations

import ctypes
import threading
from contextlib import contextmanager

__all__ = ["c_stderr_silenced"]

_lock = threading.Lock()
_users = 0
_state: dict = {}


def _streams():
    """(the C ``stderr`` variable, a FILE* on /dev/null), or None when unavailable."""
    if "streams" not in _state:
        try:
            libc = ctypes.CDLL(None)
            var = ctypes.c_void_p.in_dll(libc, "stderr")
            libc.fopen.restype = ctypes.c_void_p
            libc.fopen.argtypes = [ctypes.c_char_p, ctypes.c_char_p]
            null = libc.fopen(b"/dev/null", b"w")
            _state["streams"] = (var, null) if null else None
        except (OSError, ValueError, AttributeError):
            _state["streams"] = None
    return _state["streams"]


@contextmanager
def c_stderr_silenced():
    """C-level ``stderr`` to /dev/null for the duration (reference-counted across threads)."""
    global _users
    with _lock:
        streams = _streams()
        if streams is not None:
            if _users == 0:
                _state["saved"] = streams[0].value
                streams[0].value = streams[1]
            _users += 1
    try:
        yield
    finally:
        if streams is not None:
            with _lock:
                _users -= 1
                if _users == 0:
                    streams[0].value = _state.pop("saved")
