"""The COLD (CoSy Localization Database) layout and its ``places.lst`` labels.

A COLD sequence folder looks like::

    <seq>/omni_cam/t<unix_time>_x<m>_y<m>_a<rad>.jpeg   omnidirectional camera
    <seq>/std_cam/<same names>                          perspective camera
    <seq>/localization/places.lst                       "<file name> <room label>" per line

Reference: A. Pronobis and B. Caputo, "COLD: The CoSy Localization Database",
IJRR 28(5):588-594, 2009.
"""

from __future__ import annotations

import os
import re

from .._read import open_regular

__all__ = [
    "CAMERAS",
    "PLACES_FILE",
    "is_cold_sequence",
    "parse_cold_name",
    "read_places",
]

#: Camera folders of a COLD sequence, in order of preference.
CAMERAS = ("omni_cam", "std_cam")
#: Label file, relative to the sequence folder.
PLACES_FILE = os.path.join("localization", "places.lst")

# Real files have plain decimals, some negative and some without a fraction
# (``_x22_``); exponents are accepted too so that names written by other tools
# with repr() of small floats still parse.
_NUM = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_NAME_RE = re.compile(
    rf"^t(?P<t>{_NUM})_x(?P<x>{_NUM})_y(?P<y>{_NUM})_a(?P<a>{_NUM})\.(?:jpe?g|png)$",
    re.IGNORECASE,
)


def parse_cold_name(name: str | os.PathLike) -> tuple[float, float, float, float]:
    """Timestamp and odometry pose encoded in a COLD image file name.

    Parameters
    ----------
    name : str or path-like
        ``t<unix_time>_x<metres>_y<metres>_a<radians>.jpeg``; a leading
        directory is ignored.

    Returns
    -------
    (timestamp, x, y, a) : tuple of float
        Unix time in seconds, position in metres, heading in radians.

    Raises
    ------
    ValueError
        If the name does not follow the pattern.

    Examples
    --------
    >>> parse_cold_name("t1152886491.268246_x0.526275_y-0.002074_a-0.032673.jpeg")
    (1152886491.268246, 0.526275, -0.002074, -0.032673)
    """
    base = os.path.basename(os.fspath(name))
    m = _NAME_RE.match(base)
    if m is None:
        raise ValueError(
            f"not a COLD image name: {base!r} (expected "
            "'t<unix_time>_x<metres>_y<metres>_a<radians>.jpeg')"
        )
    return (float(m["t"]), float(m["x"]), float(m["y"]), float(m["a"]))


def read_places(path: str | os.PathLike) -> list[tuple[str, str]]:
    """Read a COLD ``localization/places.lst`` label file.

    Parameters
    ----------
    path : str or path-like
        The ``places.lst`` file, or a sequence folder containing
        ``localization/places.lst``.

    Returns
    -------
    list of (str, str)
        ``(file name, room label)`` per line, in file order (time order).
        Blank lines are ignored.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        On a line that is not ``<COLD image name> <label>``, naming the file and
        the 1-based line number.

    Examples
    --------
    >>> rows = read_places("seq1_cloudy1/localization/places.lst")  # doctest: +SKIP
    >>> rows[0]                                                      # doctest: +SKIP
    ('t1152886489.631946_x0.200554_y0.000158_a0.000639.jpeg', 'CR-A')
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        path = os.path.join(path, PLACES_FILE)
    if not os.path.lexists(path):
        raise FileNotFoundError(f"{path}: no such file (expected a COLD places.lst label file)")
    rows: list[tuple[str, str]] = []
    fh, _ = open_regular(path, ValueError)  # a FIFO would block, /dev/zero never end
    with fh:
        raw_lines = fh.read().splitlines()
    for lineno, raw in enumerate(raw_lines, start=1):
        try:
            line = raw.decode("ascii")
        except UnicodeDecodeError:
            raise ValueError(
                f"{path}, line {lineno}: not ASCII text (is this a places.lst file?)"
            ) from None
        fields = line.split()
        if not fields:
            continue
        if len(fields) != 2:
            raise ValueError(
                f"{path}, line {lineno}: expected 2 fields '<file name> <label>', "
                f"got {len(fields)}: {line.rstrip()!r}"
            )
        name, label = fields
        if not label.isprintable():
            # A control character would end up in every export (XML cannot hold it at all).
            raise ValueError(f"{path}, line {lineno}: label {label!r} holds a control character")
        try:
            parse_cold_name(name)
        except ValueError as exc:
            raise ValueError(f"{path}, line {lineno}: {exc}") from None
        rows.append((name, label))
    return rows


def is_cold_sequence(path: str | os.PathLike) -> bool:
    """True if ``path`` is a folder with an ``omni_cam`` or ``std_cam`` subfolder.

    Examples
    --------
    >>> is_cold_sequence("/nonexistent")
    False
    """
    path = os.fspath(path)
    return os.path.isdir(path) and any(
        os.path.isdir(os.path.join(path, cam)) for cam in CAMERAS
    )
